"""The symbolic prover: identity, sign, inverse, normalisation, and its budget."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from dataclasses import replace

import pytest
import sympy as sp

from isval_sym.budget import Budget
from isval_sym.derive import derive
from isval_sym.model import Measure, Param, Spec, Support
from isval_sym import symbolic


ROOT = Path(__file__).resolve().parents[1]
u1, u2 = sp.symbols("u1 u2", positive=True)
x, y, z, theta, phi = sp.symbols("x y z theta phi", real=True)
PI = sp.pi


def mk(name: str, outputs: list, transform: list, pdf: sp.Expr, *, inputs=(u1, u2),
       measure: Measure = Measure("lebesgue"), support: Support | None = None,
       inverse=None, params: tuple = ()) -> Spec:
    """A Spec built straight from the dataclasses (symbol conventions of the loader)."""
    return Spec(path=f"<{name}>", source_sha256="0" * 64, name=name, description=name,
                inputs=tuple(inputs), input_pdf=sp.Integer(1), params=params, lets=(),
                outputs=tuple(outputs), transform_raw=tuple(transform), transform=tuple(transform),
                measure=measure, pdf=pdf,
                support=support or Support("box", tuple((o, -sp.oo, sp.oo) for o in outputs)),
                inverse=None if inverse is None else tuple(inverse))


WRAP = sp.Piecewise((sp.atan2(y, x) / (2 * PI) + 1, sp.atan2(y, x) < 0), (sp.atan2(y, x) / (2 * PI), True))
DISK = Support("box", ((x, -1, 1), (y, -1, 1)), (x ** 2 + y ** 2 < 1,))


def polar_disk(pdf: sp.Expr = 1 / PI, inverse=(x ** 2 + y ** 2, WRAP)) -> Spec:
    r, p = sp.sqrt(u1), 2 * PI * u2
    return mk("polar_disk", [x, y], [r * sp.cos(p), r * sp.sin(p)], pdf, support=DISK, inverse=inverse)


def cosine_hemisphere(pdf: sp.Expr = z / PI, where=(z > 0,)) -> Spec:
    r, p = sp.sqrt(u1), 2 * PI * u2
    return mk("cosine_hemisphere", [x, y, z], [r * sp.cos(p), r * sp.sin(p), sp.sqrt(1 - u1)], pdf,
              measure=Measure("surface"), support=Support("sphere", (), tuple(where)),
              inverse=(x ** 2 + y ** 2, WRAP))


def exponential_1d() -> Spec:
    lam = sp.Symbol("lam", positive=True)
    return mk("exponential", [x], [-sp.log(1 - u1) / lam], lam * sp.exp(-lam * x), inputs=(u1,),
              support=Support("box", ((x, 0, sp.oo),)), inverse=(1 - sp.exp(-lam * x),),
              params=(Param("lam", lam, sp.Rational(1, 2), sp.Integer(4)),))


def concentric() -> Spec:
    a, b = 2 * u1 - 1, 2 * u2 - 1
    cond = sp.Abs(a) > sp.Abs(b)
    r = sp.Piecewise((a, cond), (b, True))
    ph = sp.Piecewise((PI / 4 * (b / a), cond), (PI / 2 - PI / 4 * (a / b), True))
    return mk("concentric", [x, y], [r * sp.cos(ph), r * sp.sin(ph)], 1 / PI, support=DISK)


def sphere_angles(measure: Measure) -> Spec:
    return mk("sphere_angles", [theta, phi], [sp.acos(1 - 2 * u1), 2 * PI * u2], 1 / (4 * PI),
              measure=measure, support=Support("box", ((theta, 0, PI), (phi, 0, 2 * PI))))


def identity(spec: Spec, total: float = 8.0):
    return symbolic.prove_identity(spec, derive(spec), Budget(total))


def _json(res) -> None:
    json.dumps(res.to_json())


# ---------------------------------------------------------------------------- identity

def _forward_only(make):
    return lambda: replace(make(), inverse=None)


@pytest.mark.parametrize("make, form", [(polar_disk, "squared"), (_forward_only(cosine_hemisphere), "squared"),
                                        (cosine_hemisphere, "inverse_side"), (exponential_1d, "squared")],
                         ids=["polar_disk", "cosine_hemisphere_forward", "cosine_hemisphere", "exponential"])
def test_correct_toy_specs_prove(make, form) -> None:
    # on the sphere, with an inverse declared, the chart route (inverse_sphere) is tried first
    res = identity(make())
    _json(res)
    assert res.check == "identity" and res.status == "PROVED", res.message
    ev = res.evidence
    assert ev["form"] == form and ev["strategy"]
    assert "0 < u1 < 1" in ev["assumptions"]
    assert all(t["outcome"] for t in ev["tried"])


def test_missing_inv_pi_fails_with_ratio_named_pi() -> None:
    res = identity(polar_disk(pdf=sp.Integer(1)))
    _json(res)
    assert res.status == "FAILED"
    assert res.evidence["named"] == "pi"
    assert res.evidence["ratio"] == pytest.approx(math.pi)


def test_missing_sin_theta_is_not_proved() -> None:
    good = identity(sphere_angles(Measure("density", sp.sin(theta))))
    bad = identity(sphere_angles(Measure("lebesgue")))
    assert good.status == "PROVED"
    assert bad.status != "PROVED"
    # ratio 1/sin(theta) is not constant: numerics must decide, no constant is claimed
    assert bad.status == "UNKNOWN" and bad.evidence.get("named") is None


def test_piecewise_concentric_proved_per_branch() -> None:
    res = identity(concentric())
    _json(res)
    assert res.status == "PROVED", res.message
    brs = res.evidence["branches"]
    assert len(brs) == 2
    assert all(b["status"] == "PROVED" for b in brs)
    assert any("Abs(2*u1 - 1)" in b["condition"] for b in brs)


def test_piecewise_branch_with_wrong_constant_fails_on_that_branch() -> None:
    spec = concentric()
    a, b = 2 * u1 - 1, 2 * u2 - 1
    cond = sp.Abs(a) > sp.Abs(b)
    # second wedge: phi range doubled -> that branch has ratio 2
    r = sp.Piecewise((a, cond), (b, True))
    ph = sp.Piecewise((PI / 4 * (b / a), cond), (PI / 2 - PI / 2 * (a / b), True))
    bad = mk("concentric_bug", [x, y], [r * sp.cos(ph), r * sp.sin(ph)], 1 / PI, support=spec.support)
    res = identity(bad)
    assert res.status == "FAILED"
    statuses = [br["status"] for br in res.evidence["branches"]]
    assert statuses == ["PROVED", "FAILED"]
    assert res.evidence["named"] == "2"


def test_stalling_spec_returns_within_budget_unknown() -> None:
    # pdf 1 + tiny*(huge power): wrong, not constant, and expensive for every strategy
    big = (x + sp.sin(x) + sp.cos(x) + sp.exp(x) + 1) ** 60
    spec = mk("stall", [x], [u1], 1 + big / 10 ** 40, inputs=(u1,), support=Support("box", ((x, 0, 1),)))
    res = symbolic.prove_identity(spec, derive(spec), Budget(1.5))
    assert res.status == "UNKNOWN"
    _assert_within_budget(res.evidence["tried"], 1.5)


def test_hard_true_identity_never_fails_and_respects_budget() -> None:
    # a true identity hidden behind sin(3x) = 3 sin x − 4 sin³x, raised to a high power
    w = (sp.sin(3 * x) - 3 * sp.sin(x) + 4 * sp.sin(x) ** 3) ** 40
    spec = mk("hard", [x], [u1], 1 + w, inputs=(u1,), support=Support("box", ((x, 0, 1),)))
    res = symbolic.prove_identity(spec, derive(spec), Budget(2.0))
    assert res.status in ("PROVED", "UNKNOWN")
    _assert_within_budget(res.evidence["tried"], 2.0)


def _assert_within_budget(tried: list[dict], total: float) -> None:
    """The CPU limits the search granted its killed children sum to at most the budget, and
    every attempt after the first was granted at most what the killed ones before it left
    (a killed child is charged its whole slice).  CPU accounting only, no wall-clock
    measurement: timing belongs in benchmarks."""
    granted = [float(t["ended_by"].split()[2]) for t in tried
               if t.get("ended_by", "").startswith("cpu time ") and t["outcome"] == "timeout"
               and "budget" not in t["ended_by"]]
    assert granted and sum(granted) <= total + 1e-9, tried
    killed = 0.0
    for t in tried:
        if "cpu_limit_s" in t:
            assert t["cpu_limit_s"] <= total - killed + 1e-3 * total, tried
            if t["outcome"] == "timeout":
                killed += t["cpu_limit_s"]
        else:
            assert t["outcome"] == "skipped" and t["seconds"] == 0.0, t


# ---------------------------------------------------------------------------- sign

def test_sign_proved_and_failed() -> None:
    ok = symbolic.prove_sign(cosine_hemisphere(), derive(cosine_hemisphere()), Budget(8))
    assert ok.status == "PROVED", ok.message
    neg = polar_disk(pdf=-1 / PI)
    bad = symbolic.prove_sign(neg, derive(neg), Budget(8))
    _json(bad)
    assert bad.status == "FAILED" and bad.where["quantity"] == "pdf"
    assert float(bad.where["value"]) == pytest.approx(-1 / math.pi)


def test_sign_of_partly_negative_pdf_fails_at_a_point() -> None:
    spec = polar_disk(pdf=x / PI)      # negative for x < 0, i.e. 1/4 < u2 < 3/4
    res = symbolic.prove_sign(spec, derive(spec), Budget(8))
    assert res.status == "FAILED"
    pt = dict(kv.split("=") for kv in res.where["point"].split(", "))
    u2v = float(sp.Rational(pt["u2"]))
    assert 0.25 < u2v < 0.75


# ---------------------------------------------------------------------------- inverse

def test_inverse_polar_disk_proved_per_cell() -> None:
    res = symbolic.prove_inverse(polar_disk(), Budget(8))
    _json(res)
    assert res is not None and res.status == "PROVED", res.message
    conds = {b["condition"] for b in res.evidence["branches"]}
    assert "0 < u2 < 1/2" in conds and "1/2 < u2 < 1" in conds


def test_inverse_without_wrap_fails_at_a_point() -> None:
    spec = polar_disk(inverse=(x ** 2 + y ** 2, sp.atan2(y, x) / (2 * PI)))
    res = symbolic.prove_inverse(spec, Budget(8))
    assert res.status == "FAILED"
    assert res.where["input"] == "u2"


def test_inverse_none_when_absent() -> None:
    assert symbolic.prove_inverse(concentric(), Budget(1)) is None


def test_inverse_exponential() -> None:
    res = symbolic.prove_inverse(exponential_1d(), Budget(8))
    assert res.status == "PROVED"


# ---------------------------------------------------------------------------- normalisation

def test_normalisation_cosine_hemisphere_proved() -> None:
    res = symbolic.prove_normalisation(cosine_hemisphere(), Budget(8))
    _json(res)
    assert res.status == "PROVED", res.message
    assert res.evidence["integral"] == "1"


def test_normalisation_abs_z_over_whole_sphere_is_two() -> None:
    res = symbolic.prove_normalisation(cosine_hemisphere(pdf=sp.Abs(z) / PI, where=()), Budget(8))
    assert res.status == "FAILED", res.message
    assert res.evidence["value"] == pytest.approx(2.0)


def test_normalisation_disk_polar_and_density_measure() -> None:
    assert symbolic.prove_normalisation(polar_disk(), Budget(8)).status == "PROVED"
    assert symbolic.prove_normalisation(sphere_angles(Measure("density", sp.sin(theta))), Budget(8)).status == "PROVED"
    bad = symbolic.prove_normalisation(sphere_angles(Measure("lebesgue")), Budget(8))
    assert bad.status == "FAILED" and bad.evidence["value"] == pytest.approx(math.pi / 2)


def test_normalisation_for_all_params() -> None:
    assert symbolic.prove_normalisation(exponential_1d(), Budget(8)).status == "PROVED"


# ---------------------------------------------------------------------------- explain

def test_explain_is_deterministic_strings() -> None:
    spec = polar_disk()
    d = derive(spec)
    res = identity(spec)
    e1, e2 = symbolic.explain(spec, d, res), symbolic.explain(spec, d, res)
    assert e1 == e2 and set(e1) >= {"J", "gram_det", "product"}
    assert all(isinstance(v, str) for v in e1.values())
    assert e1["gram_det"] == "pi**2" and e1["product"] == "1"


# ---------------------------------------------------------------------------- bundled specs

def _load_all(sub: str) -> list:
    from isval_sym.spec import load_spec
    from isval_sym.mixture_prove import is_mixture_path   # multi-lobe specs: test_mixture
    return [load_spec(str(p)) for p in sorted((ROOT / "specs" / sub).glob("*.yaml")) if not is_mixture_path(str(p))]


def _numeric_ratio(spec: Spec, n: int = 64, seed: int = 0) -> np.ndarray:
    """sqrt(det JᵀJ)·w·pdf/p_in at random interior points (independent float64 check)."""
    d = derive(spec)
    rng = np.random.default_rng(seed)
    syms = list(spec.inputs) + list(spec.param_symbols)
    f = sp.lambdify(syms, sp.sqrt(d.gram_det) * d.weight * d.pdf_at_T / d.p_in, "numpy", cse=True)
    out = []
    for _ in range(n):
        vals = list(rng.uniform(0.02, 0.98, spec.n))
        vals += [p.lo_f + (p.hi_f - p.lo_f) * rng.uniform(0.05, 0.95) for p in spec.params]
        out.append(complex(f(*vals)))
    return np.array(out)


def _identity_in_library(library_reports: dict, spec: Spec) -> dict:
    rel = str(Path(spec.path).resolve().relative_to(ROOT))
    return {c["check"]: c for c in library_reports[rel]["checks"]}["identity"]


def test_bundled_correct_specs_proved_ones_are_right(library_reports: dict) -> None:
    """Every identity the library run proves agrees with an independent float64 evaluation."""
    specs = _load_all(".")
    assert len(specs) >= 10
    proved = []
    for spec in specs:
        res = _identity_in_library(library_reports, spec)
        if res["status"] == "PROVED":
            proved.append(spec.name)
            r = _numeric_ratio(spec)
            r = r[np.isfinite(r)]
            assert len(r) > 40 and np.allclose(r, 1, rtol=1e-6), spec.name
        assert res["status"] != "FAILED", (spec.name, res["message"])
    assert proved  # the count itself is the benchmark's business


def test_bundled_broken_specs_never_proved_for_identity(library_reports: dict) -> None:
    for spec in _load_all("broken"):
        res = _identity_in_library(library_reports, spec)
        if spec.expect is not None and spec.expect.check == "identity":
            assert res["status"] == "FAILED", spec.name
            if spec.expect.ratio is not None:
                where = res.get("where") or {}
                ratio = res["evidence"].get("ratio") or (where.get("constant_ratio") or {}).get("ratio")
                assert ratio == pytest.approx(spec.expect.ratio, rel=1e-6), spec.name


# ---------------------------------------------------------------------------
# canon's shortcut: powsimp(combine="exp") is skipped where it cannot change anything
# ---------------------------------------------------------------------------
from hypothesis import given, settings, strategies as st   # noqa: E402

_SYMS = [sp.Symbol("a", positive=True), sp.Symbol("b", real=True), sp.Symbol("c")]
_LEAVES = st.sampled_from(_SYMS + [sp.Integer(2), sp.Integer(-3), sp.Rational(1, 2), sp.pi])
_EXPONENTS = st.sampled_from([sp.Rational(1, 2), sp.Rational(-1, 2), sp.Rational(3, 2), sp.Integer(2),
                              sp.Integer(-1), sp.Rational(1, 3), sp.Integer(3)])


def _exprs():
    return st.recursive(_LEAVES, lambda kids: st.one_of(
        st.builds(lambda p, q: p + q, kids, kids),
        st.builds(lambda p, q: p * q, kids, kids),
        st.builds(lambda p, q: p / q, kids, kids.filter(lambda e: e != 0)),
        st.builds(lambda p, k: p ** k, kids, _EXPONENTS),
        st.builds(sp.sqrt, kids), st.builds(sp.cos, kids), st.builds(sp.sin, kids),
        st.builds(sp.log, kids), st.builds(sp.atan, kids)), max_leaves=12)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(_exprs())
def test_powsimp_exp_is_identity_where_canon_skips_it(e) -> None:
    """Where ``_powsimp_exp_is_identity`` says so (no exp, rational exponents only),
    ``powsimp(combine="exp", deep=True)`` returns the expression unchanged, so canon may skip it."""
    from isval_sym.symbolic.core import _powsimp_exp_is_identity
    if _powsimp_exp_is_identity(e):
        assert sp.powsimp(e, combine="exp", deep=True) == e


def test_powsimp_exp_shortcut_declines_what_powsimp_changes() -> None:
    from isval_sym.symbolic.core import _powsimp_exp_is_identity
    a, b = _SYMS[0], _SYMS[1]
    for e in (sp.exp(a) * sp.exp(b), a ** b * a ** _SYMS[2], 2 ** a * 2 ** b):
        assert sp.powsimp(e, combine="exp", deep=True) != e
        assert not _powsimp_exp_is_identity(e)
