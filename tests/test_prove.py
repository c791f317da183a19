"""Combining checks into a verdict: nothing holds unless every part holds."""
from __future__ import annotations

from isval_sym.model import CheckResult
from isval_sym.pipeline import combine, roles_of
from isval_sym.prove import ProveOptions, prove_checks


def _combine(parts: list[CheckResult]) -> str:
    return combine(parts, roles_of(prove_checks(ProveOptions())))


def cr(check: str, status: str) -> CheckResult:
    return CheckResult(check=check, status=status, method="test")


def test_all_proved_is_proved_and_numeric_parts_make_it_verified() -> None:
    parts = [cr("identity", "PROVED"), cr("sign", "PROVED"), cr("normalisation", "PROVED"), cr("inverse", "PROVED")]
    assert _combine(parts) == "PROVED"
    parts[2] = cr("normalisation", "VERIFIED")
    assert _combine(parts) == "VERIFIED"


def test_an_unknown_sign_never_holds() -> None:
    # det(JᵀJ)·pdf² = 1 is also satisfied by pdf = -1/|det J|: the sign must be shown
    parts = [cr("identity", "PROVED"), cr("sign", "UNKNOWN"), cr("normalisation", "PROVED"), cr("inverse", "PROVED")]
    assert _combine(parts) == "UNKNOWN"


def test_injectivity_needs_an_inverse_or_coverage() -> None:
    base = [cr("identity", "PROVED"), cr("sign", "PROVED"), cr("normalisation", "PROVED")]
    assert _combine(base) == "UNKNOWN"
    assert _combine(base + [cr("coverage", "VERIFIED")]) == "VERIFIED"
    assert _combine(base + [cr("inverse", "UNKNOWN"), cr("coverage", "FAILED")]) == "FAILED"


def test_any_failure_fails() -> None:
    parts = [cr("identity", "PROVED"), cr("sign", "PROVED"), cr("normalisation", "FAILED"), cr("inverse", "PROVED")]
    assert _combine(parts) == "FAILED"


# ---- the one verdict rule, as check-impl uses it (every check REQUIRED, χ² INFO)

def _impl_roles() -> dict:
    from isval_sym.impl import impl_checks
    return roles_of(impl_checks(compare_samples=False, inverse=False, chi2=True, fd_points=1,
                                normalisation_points=1, coverage_points=1, inverse_points=1,
                                chi2_samples=1, seed=0))


def test_check_impl_rule_every_check_must_hold_and_chi2_never_counts() -> None:
    roles = _impl_roles()
    names = ["self-consistency", "pdf-vs-reference", "normalisation", "sanity", "coverage"]
    ok = [cr(n, "VERIFIED") for n in names]
    assert combine(ok + [cr("chi2", "INFO")], roles) == "VERIFIED"
    assert combine(ok[:-1] + [cr("coverage", "UNKNOWN")], roles) == "UNKNOWN"
    assert combine(ok[:-1], roles) == "UNKNOWN"                  # a declared check without a result
    assert combine(ok[:-1] + [cr("coverage", "FAILED")], roles) == "FAILED"


def test_error_is_error_in_both_pipelines_unless_something_failed() -> None:
    prove_parts = [cr("identity", "PROVED"), cr("sign", "ERROR"), cr("normalisation", "PROVED"),
                   cr("inverse", "PROVED")]
    assert _combine(prove_parts) == "ERROR"
    assert _combine(prove_parts + [cr("coverage", "FAILED")]) == "FAILED"
    roles = _impl_roles()
    assert combine([cr("sanity", "ERROR"), cr("coverage", "VERIFIED")], roles) == "ERROR"
    assert combine([cr("sanity", "ERROR"), cr("coverage", "FAILED")], roles) == "FAILED"


def test_downgraded_symbolic_identity_names_its_numeric_evidence() -> None:
    """Squared form proved, sign only numeric: the identity is a numeric verdict, so its
    method and evidence name the points, generator, seed and tolerance (issue 9 bug)."""
    from isval_sym.prove import squared_form_with_numeric_sign
    sym = CheckResult(check="identity", status="PROVED", method="symbolic (sympy)",
                      evidence={"strategy": "together", "form": "squared"})
    num = CheckResult(check="identity", status="VERIFIED", method="qmc",
                      evidence={"points": 4096, "generator": "scrambled Sobol", "seed": 0,
                                "float_tolerance": 1e-9, "precision": "float64"})
    res = squared_form_with_numeric_sign(sym, num)
    assert res.status == "VERIFIED"
    assert "qmc" in res.method
    assert res.evidence["points"] == 4096 and res.evidence["generator"] == "scrambled Sobol"
    assert res.evidence["seed"] == 0 and res.evidence["precision"] == "float64"
    assert res.evidence["strategy"] == "together"
    num.status = "UNKNOWN"
    assert squared_form_with_numeric_sign(sym, num).status == "UNKNOWN"
