"""QMC identity check (float64 screening + mpmath confirmation) and RQMC normalisation."""
import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from isval_sym.derive import derive
from isval_sym.model import Param
from isval_sym.spec import load_spec
from isval_sym.numeric import (FAIL, NO_MASS, OK, ROUNDOFF, SINGULAR, check_identity, check_normalisation,
                               identity_at)
from isval_sym.compiled import compiled

from specbuild import mk

U1, U2 = sp.symbols("u1 u2", positive=True)
X, Y, Z = sp.symbols("x y z", real=True)
HALF = sp.Rational(1, 2)


def cosine(pdf=Z / sp.pi, where=(Z > 0,)):
    r, phi = sp.sqrt(U1), 2 * sp.pi * U2
    return mk((U1, U2), (X, Y, Z), (r * sp.cos(phi), r * sp.sin(phi), sp.sqrt(1 - U1)), pdf, where=where)


def unit_box(*axes):
    return tuple((a, sp.Integer(0), sp.Integer(1)) for a in axes)


def identity(spec, **kw):
    return check_identity(spec, derive(spec), **kw)


# -- identity -----------------------------------------------------------------------------

def test_correct_samplers_verified():
    r = identity(cosine())
    assert r.status == "VERIFIED" and r.check == "identity" and r.method == "qmc"
    ev = r.evidence
    assert ev["points"] == 4096 and ev["seed"] == 0 and "Sobol" in ev["generator"]
    assert ev["float_tolerance"] == 1e-9 and ev["mp_tolerance"] == 1e-30
    assert "mpmath at 50" in ev["precision"] and ev["max_abs_residual"] < 1e-12
    sig, mu = sp.Symbol("sigma", positive=True), sp.Symbol("mu", real=True)
    gauss = mk((U1,), (X,), (mu + sig * sp.sqrt(2) * sp.erfinv(2 * U1 - 1),),
               sp.exp(-(X - mu) ** 2 / (2 * sig ** 2)) / (sig * sp.sqrt(2 * sp.pi)),
               measure="lebesgue", domain="box", box=((X, -sp.oo, sp.oo),),
               params=(Param("mu", mu, sp.Integer(-1), sp.Integer(1)),
                       Param("sigma", sig, sp.Rational(1, 10), sp.Integer(3))))
    r = identity(gauss, points=1024)
    assert r.status == "VERIFIED", r.message
    # float64 round-off in erfinv tails exceeds 1e-9 at some points: mpmath settles them
    assert r.evidence["roundoff_only"] == r.evidence["float_candidates"]


def test_missing_one_over_pi_named_pi():
    r = identity(cosine(pdf=Z))
    assert r.status == "FAILED"
    assert r.where["constant_ratio"]["named"] == "pi"
    assert abs(r.where["constant_ratio"]["ratio"] - np.pi) < 1e-8
    assert r.where["failing"] == r.where["total"] == 512   # prefix of 512 points, all decided
    assert all(c["fail_fraction"] == 1.0 for c in r.where["u_cells"])


def test_two_to_one_hemisphere_ratio_two():
    phi, z = 4 * sp.pi * U2, U1
    s = sp.sqrt(1 - z ** 2)
    spec = mk((U1, U2), (X, Y, Z), (s * sp.cos(phi), s * sp.sin(phi), z), 1 / (2 * sp.pi), where=(Z > 0,))
    r = identity(spec, points=1024)
    assert r.status == "FAILED" and r.where["constant_ratio"]["named"] == "2"
    assert r.where["constant_ratio"]["ratio"] == 2.0


def test_piecewise_bug_localised_to_its_branch():
    y = sp.Piecewise((U2, U1 < HALF), (U2 ** 2, U1 < sp.Rational(3, 4)), (sp.sqrt(U2), True))
    good = sp.Piecewise((1, X < HALF), (1 / (2 * sp.sqrt(Y)), X < sp.Rational(3, 4)), (2 * Y, True))
    spec = mk((U1, U2), (X, Y), (U1, y), good, measure="lebesgue", domain="box", box=unit_box(X, Y))
    assert identity(spec).status == "VERIFIED"
    bad = sp.Piecewise((1, X < HALF), (1 / (3 * sp.sqrt(Y)), X < sp.Rational(3, 4)), (2 * Y, True))
    r = identity(mk((U1, U2), (X, Y), (U1, y), bad, measure="lebesgue", domain="box", box=unit_box(X, Y)))
    assert r.status == "FAILED"
    w = r.where
    assert "constant_ratio" not in w
    lo, hi = w["bbox"]["u1"]
    assert 0.5 <= lo and hi < 0.75
    # 1024 of 4096 points fail, over the mpmath cap (512): localised over a balanced prefix
    assert w["total"] == 2048 and w["failing"] == 512 and "first 2048" in w["localised_over"]
    assert {tuple(c["cell"]["u1"]) for c in w["u_cells"]} == {(0.5, 0.75)}
    assert all(c["fail_fraction"] == 1.0 for c in w["u_cells"])
    assert abs(w["worst"][0]["ratio"] - 2 / 3) < 1e-7        # reported to 8 digits


def test_pdf_zero_at_samples_fails():
    pdf = sp.Piecewise((0, X < sp.Rational(1, 10)), (2 * X, True))
    spec = mk((U1,), (X,), (sp.sqrt(U1),), pdf, measure="lebesgue", domain="box", box=unit_box(X))
    r = identity(spec, points=1024)
    assert r.status == "FAILED" and r.where["pdf_zero"] == r.where["failing"] > 0
    assert r.where["bbox"]["u1"][1] < 0.01


def test_isolated_singular_point_is_not_a_failure():
    # ratio sin(2a) / (2 sin a cos a), a = x - 1/2: 0/0 at x = 1/2 only
    a = X - HALF
    spec = mk((U1,), (X,), (U1,), sp.sin(2 * a) / (2 * sp.sin(a) * sp.cos(a)),
              measure="lebesgue", domain="box", box=unit_box(X))
    u = np.array([[0.5], [0.25], [0.75]])
    res = identity_at(spec, derive(spec), u, np.zeros((3, 0)))
    assert not np.isfinite(res.float_ratio[0])
    assert res.status.tolist() == [SINGULAR, OK, OK]
    r = identity(spec, points=1024)
    assert r.status == "VERIFIED"


def test_nonfinite_on_a_region_fails():
    spec = mk((U1,), (X,), (U1,), sp.Piecewise((1, X > sp.Rational(1, 4)), (sp.nan, True)),
              measure="lebesgue", domain="box", box=unit_box(X))
    r = identity(spec, points=1024)
    assert r.status == "FAILED" and r.evidence["nonfinite"] > 0
    assert r.where["bbox"]["u1"][1] < 0.25


def _reflected_ramp(pdf):
    """T(u) = 1 - u with input density 8·Max(0, u - 1/2) (0 on half the cube); pdf in x."""
    from dataclasses import replace
    spec = mk((U1,), (X,), (1 - U1,), pdf, measure="lebesgue", domain="box", box=unit_box(X))
    return replace(spec, input_pdf=8 * sp.Max(0, U1 - HALF))


@pytest.mark.parametrize("zero", [sp.Integer(0), (sp.cos(X) ** 2 + sp.sin(X) ** 2 - 1) ** 2],
                         ids=["exact", "rounded"])
def test_vanishing_input_density_with_vanishing_pdf_holds(zero):
    """Where p_in = 0 the ratio is 0/0 and the identity is its residual form: the correct pdf
    4·Max(0, 1 - 2x) (sympy does not cancel the two Max) holds at every point, half of them
    with no input mass (it was FAILED at all of those); also with a term that is 0 but rounds
    to about 1e-32 in float64 and 1e-100 in mpmath."""
    spec = _reflected_ramp(4 * sp.Max(0, 1 - 2 * X) + zero)
    res = identity_at(spec, derive(spec), np.array([[0.25], [0.75]]), np.zeros((2, 0)))
    assert res.status.tolist() == [NO_MASS, OK] and res.mp_checked[0]
    r = identity(spec, points=1024)
    assert r.status == "VERIFIED", r.message
    assert r.evidence["no_input_mass"] == r.evidence["nonfinite"] > 400
    assert "no input mass" in r.message and "mpmath" in r.evidence["no_input_mass_rule"]


@pytest.mark.parametrize("pdf, where", [(4 * sp.Max(0, 1 - 2 * X) + 1, "everywhere"),
                                        (3 * sp.Max(0, 1 - 2 * X), "where p_in > 0")])
def test_vanishing_input_density_still_fails_a_wrong_pdf(pdf, where):
    """A pdf with mass where the sampler puts none (p_in = 0, left side 1) fails there; a wrong
    constant fails where p_in > 0 and the zero-mass half stays vacuous."""
    spec = _reflected_ramp(pdf)
    r = identity(spec, points=1024)
    assert r.status == "FAILED"
    lo, hi = r.where["bbox"]["u1"]
    assert (lo < 0.01 and hi > 0.99) if where == "everywhere" else (lo >= 0.5 and r.evidence["no_input_mass"] > 400)


def test_float_roundoff_is_not_a_failure():
    # ratio = (cos(t)^2 + sin(t)^2 + t - 1) / t, t = 1e-12 * u: float64 loses ~4 digits to the
    # cancellation, the exact value is 1 (sympy does not fold cos^2 + sin^2, and lambdify's
    # common subexpressions rebuild a tree evaluated, so an unevaluated (1 + t) - 1 would be t)
    t = U1 * sp.Rational(1, 10 ** 12)
    spec = mk((U1,), (X,), (U1,), sp.Integer(1), measure="lebesgue", domain="box", box=unit_box(X))
    d = derive(spec)
    ratio = (sp.cos(t) ** 2 + sp.sin(t) ** 2 + t - 1) / t
    res = identity_at(spec, type(d)(**{**d.__dict__, "ratio": ratio}), np.array([[0.3], [0.7]]), np.zeros((2, 0)))
    assert np.all(np.abs(res.float_ratio - 1) > 1e-9)
    assert res.status.tolist() == [ROUNDOFF, ROUNDOFF]
    # a real relative error of 1e-12 is below the float screen but found by mpmath on the worst points
    off = mk((U1,), (X,), (U1,), 1 + sp.Rational(1, 10 ** 12) * X, measure="lebesgue", domain="box",
             box=unit_box(X))
    res = identity_at(off, derive(off), np.array([[0.9]]), np.zeros((1, 0)))
    assert res.status.tolist() == [FAIL]


def test_identity_deterministic_json():
    spec = cosine(pdf=Z)
    a = identity(spec, points=512, seed=3).to_json()
    b = identity(spec, points=512, seed=3).to_json()
    a.pop("seconds"), b.pop("seconds")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    c = identity(spec, points=512, seed=4).to_json()
    assert c["where"]["worst"] != a["where"]["worst"]


# -- normalisation ------------------------------------------------------------------------

def test_normalisation_cosine_verified_and_whole_sphere_fails():
    r = check_normalisation(cosine())
    assert r.status == "VERIFIED" and r.method == "rqmc"
    ev = r.evidence
    assert ev["points"] == 2 ** 13 and ev["replicates"] == 16 and ev["z"] == 5.0
    assert ev["t_quantile"] == pytest.approx(8.27, abs=0.01) and ev["bound"] < 1e-3
    assert abs(ev["param_sets"][0]["integral"] - 1) < 1e-9
    r = check_normalisation(cosine(pdf=sp.Abs(Z) / sp.pi, where=()))
    assert r.status == "FAILED"
    row = r.where["param_sets"][0]
    assert abs(row["integral"] - 2) < 1e-9 and row["named"] == "2"


def test_normalisation_params_and_user_pdf():
    a = sp.Symbol("a", positive=True)
    spec = mk((U1,), (X,), (a * U1,), 1 / a, measure="lebesgue", domain="box",
              box=((X, sp.Integer(0), a),), params=(Param("a", a, sp.Rational(1, 2), sp.Integer(3)),))
    r = check_normalisation(spec, points=1024, replicates=4)
    assert r.status == "VERIFIED" and len(r.evidence["param_sets"]) == 4
    # a user pdf normalised for a = 1 only fails away from a = 1, and names the param vector
    r = check_normalisation(spec, pdf_fn=lambda x, P: np.ones(len(x)), points=1024, replicates=4)
    assert r.status == "FAILED"
    for row in r.where["param_sets"]:
        assert abs(row["integral"] - row["params"]["a"]) < 1e-7   # params reported to 8 digits


def test_normalisation_gaussian_narrow_and_wide():
    sig = sp.Symbol("sigma", positive=True)
    spec = mk((U1,), (X,), (sig * sp.sqrt(2) * sp.erfinv(2 * U1 - 1),),
              sp.exp(-X ** 2 / (2 * sig ** 2)) / (sig * sp.sqrt(2 * sp.pi)),
              measure="lebesgue", domain="box", box=((X, -sp.oo, sp.oo),),
              params=(Param("sigma", sig, sp.Rational(1, 1000), sp.Integer(100)),))
    r = check_normalisation(spec)
    assert r.status == "VERIFIED", r.message
    assert r.evidence["max_se"] < 1e-5
    wrong = mk((U1,), (X,), spec.transform, sp.exp(-X ** 2 / (2 * sig ** 2)) / sp.sqrt(2 * sp.pi),
               measure="lebesgue", domain="box", box=((X, -sp.oo, sp.oo),), params=spec.params)
    assert check_normalisation(wrong).status == "FAILED"


def test_normalisation_nonfinite_pdf_on_support_fails():
    spec = cosine(pdf=sp.sqrt(Z) * 3 / (4 * sp.pi), where=())     # nan for z < 0
    r = check_normalisation(spec, points=1024, replicates=4)
    assert r.status == "FAILED" and r.where["param_sets"][0]["nonfinite_pdf"] > 0
    assert r.where["nonfinite_examples"][0]["x"][2] < 0


def test_lambdify_helpers():
    spec = cosine()
    u = np.array([[0.25, 0.125]])
    x = compiled(spec).T(u, np.zeros((1, 0)))
    assert np.allclose(x, [[0.5 * np.cos(np.pi / 4), 0.5 * np.sin(np.pi / 4), np.sqrt(0.75)]])
    assert np.allclose(compiled(spec).pdf(x, np.zeros((1, 0))), np.sqrt(0.75) / np.pi)


def test_normalisation_deterministic_json():
    a = check_normalisation(cosine(), points=1024, replicates=4).to_json()
    b = check_normalisation(cosine(), points=1024, replicates=4).to_json()
    a.pop("seconds"), b.pop("seconds")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


# -- bundled specs ------------------------------------------------------------------------

SPECS = Path(__file__).resolve().parent.parent / "specs"


def _load(name):
    return load_spec(str(SPECS / name))


def test_bundled_specs_identity_and_normalisation():
    for name in ("cosine_hemisphere.yaml", "box_muller.yaml", "uniform_spherical_cap.yaml",
                 "truncated_exponential.yaml", "uniform_triangle.yaml"):
        s = _load(name)
        assert check_identity(s, derive(s), points=1024).status == "VERIFIED", name
        assert check_normalisation(s).status == "VERIFIED", name
    s = _load("broken/hemisphere_two_to_one.yaml")
    r = check_identity(s, derive(s), points=1024)
    assert r.status == "FAILED" and r.where["constant_ratio"]["ratio"] == s.expect.ratio
    s = _load("broken/cosine_hemisphere_pdf_lower_hemisphere.yaml")
    assert check_identity(s, derive(s), points=1024).status == "VERIFIED"
    r = check_normalisation(s, points=4096)
    assert r.status == "FAILED" and abs(r.where["param_sets"][0]["integral"] - s.expect.ratio) < 1e-9


def test_bundled_concentric_branch_bug_localised():
    s = _load("broken/concentric_disk_branch_bug.yaml")
    r = check_identity(s, derive(s))
    assert r.status == "FAILED" and "constant_ratio" not in r.where
    for pt in r.where["worst"]:
        assert abs(2 * pt["u"]["u1"] - 1) <= abs(2 * pt["u"]["u2"] - 1) and pt["ratio"] == 2.0
    # cells entirely inside the buggy wedges fail everywhere; cells entirely outside never appear
    full = {(tuple(c["cell"]["u1"]), tuple(c["cell"]["u2"])) for c in r.where["u_cells"]
            if c["fail_fraction"] == 1.0}
    assert full == {((0.25, 0.5), (0.0, 0.25)), ((0.5, 0.75), (0.0, 0.25)),
                    ((0.25, 0.5), (0.75, 1.0)), ((0.5, 0.75), (0.75, 1.0))}
    listed = {(tuple(c["cell"]["u1"]), tuple(c["cell"]["u2"])) for c in r.where["u_cells"]}
    assert not listed & {((0.0, 0.25), (0.25, 0.5)), ((0.0, 0.25), (0.5, 0.75)),
                         ((0.75, 1.0), (0.25, 0.5)), ((0.75, 1.0), (0.5, 0.75))}


def _numeric_identity(check: dict) -> tuple[str, dict]:
    """(status, where) of the QMC identity check inside a library report's identity check:
    the check itself when numerics decided it, else the numeric run recorded beside the
    symbolic result (``prove`` always runs ``check_identity`` with its defaults)."""
    if check["method"] == "qmc":
        return check["status"], check.get("where") or {}
    ev = check["evidence"]
    num = ev.get("numeric_confirmation") or ev.get("numeric")
    assert num is not None, check
    return num["status"], {}


def _bundled_paths() -> list[str]:
    """Every bundled single-map spec (multi-lobe specs' per-branch numerics are test_mixture's)."""
    from isval_sym.mixture_prove import is_mixture_path
    from isval_sym.spec import find_specs
    return [p for p in find_specs(str(SPECS)) if not is_mixture_path(p)]


@pytest.mark.slow
@pytest.mark.parametrize("path", _bundled_paths(), ids=lambda p: str(Path(p).relative_to(SPECS)))
def test_all_bundled_specs_match_expectations(library_reports, path):
    """Numerics alone give every bundled spec its expected identity and normalisation verdict.
    The identity's QMC run is the one the shared ``library`` run recorded (the same
    ``check_identity`` defaults); the RQMC normalisation runs here (``prove`` skips it when the
    integral is proved)."""
    s = load_spec(path)
    rel = str(Path(path).relative_to(SPECS.parent))
    check = {c["check"]: c for c in library_reports[rel]["checks"]}["identity"]
    ri_status, ri_where = _numeric_identity(check)
    rn = check_normalisation(s)
    if rn.status == "UNKNOWN" and s.inverse is not None:
        # peaky or singular pdfs (ggx_reflection, spherical_triangle): prove's change of variables
        from isval_sym import image_normalisation
        rn = image_normalisation.check(s)
    e = s.expect
    if e is None or e.verdict in ("PROVED", "VERIFIED"):
        assert (ri_status, rn.status) == ("VERIFIED", "VERIFIED"), path
    elif e.check == "identity":
        assert ri_status == "FAILED", path
        if e.ratio is not None and e.diagnosis != "region":
            assert ri_where["constant_ratio"]["ratio"] == pytest.approx(e.ratio, rel=1e-9), path
    elif e.check == "normalisation":
        assert ri_status == "VERIFIED" and rn.status == "FAILED", path
    # coverage / sign / inverse failures are other checks' business: nothing asserted here


def test_progress_callback_reaches_total():
    seen = []
    identity(cosine(pdf=Z), points=2048, progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == seen[-1][1] and all(d <= t for d, t in seen)
    seen.clear()
    check_normalisation(cosine(), points=256, replicates=2, progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (1, 1)


def test_mpmath_evaluator_shares_subexpressions_but_keeps_guarded_branches_lazy():
    """Under a Piecewise the shared (CSE) form may raise in an unselected branch; the point is
    then evaluated by the lazy form, so a guarded 1/0 is never an error and values agree."""
    import mpmath
    import sympy as sp
    from isval_sym.compiled import lambdify_mp
    x = sp.Symbol("x", real=True)
    expr = sp.Piecewise((1 / x + sp.sqrt(1 + 1 / x), x > 0), (sp.Integer(3), True))
    f = lambdify_mp(expr, [x])
    with mpmath.workdps(50):
        assert f(mpmath.mpf(0)) == 3
        want = 1 / mpmath.mpf(2) + mpmath.sqrt(1 + 1 / mpmath.mpf(2))
        assert f(mpmath.mpf(2)) == want
        g = sp.Piecewise((1 / x, x > 0), (1 / x, True))   # the selected branch itself divides by 0
        with pytest.raises(ZeroDivisionError):
            lambdify_mp(g, [x])(mpmath.mpf(0))


LOGISTIC = """name: logistic_overflowing
description: logistic by inversion, pdf in its form that overflows to inf/inf in float64 far in the tails
inputs: [u1]
output:
  - x: log(u1/(1 - u1))
measure: lebesgue
pdf: {pdf}
support:
  domain: box
  box: {{x: [-oo, oo]}}
"""


def test_pdf_overflowing_in_float64_is_reevaluated_not_failed():
    """exp(-x)/(1+exp(-x))^2 is inf/inf for x < -709: the tails are re-evaluated with mpmath
    (unbounded exponent), so a correct pdf is VERIFIED and the evidence says how many points."""
    from isval_sym.spec import load_spec_text
    s = load_spec_text(LOGISTIC.format(pdf="exp(-x)/(1 + exp(-x))**2"), "logistic.yaml")
    r = check_normalisation(s)
    assert r.status == "VERIFIED", r.message
    assert r.evidence["reevaluated"]["points"] > 0
    assert r.evidence["reevaluated"]["finite"] == r.evidence["reevaluated"]["points"]
    assert "mpmath" in r.evidence["precision"]


def test_pdf_not_finite_at_high_precision_still_fails():
    """A pdf that is not a finite real on part of the support (sqrt of a negative number) stays
    a defect after re-evaluation: FAILED, with the points named."""
    from isval_sym.spec import load_spec_text
    s = load_spec_text(LOGISTIC.format(pdf="exp(-x)/(1 + exp(-x))**2 + sqrt(x - 30)"), "bad.yaml")
    r = check_normalisation(s)
    assert r.status == "FAILED" and "not finite" in r.message
    assert r.where["nonfinite_examples"]
