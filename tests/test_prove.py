"""Combining checks into a verdict: nothing holds unless every part holds."""
from __future__ import annotations

from isval_sym.model import CheckResult
from isval_sym.prove import _combine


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
