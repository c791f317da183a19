"""Coverage (exact stratified region test), fold pairs, numeric inverse and χ²: folds fail, correct samplers pass."""
import dataclasses
import glob
import math
import os

import numpy as np
import pytest
import sympy as sp

from isval_sym import chi2, fd, isolate, numeric
from isval_sym import domains as domain
from isval_sym.compiled import compiled, vectorise
from isval_sym.coverage import check_coverage, check_coverage_fns, find_fold_pairs
from isval_sym.derive import derive
from isval_sym.inverse import check_inverse_numeric
from isval_sym.spec import load_spec, load_spec_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPECS = os.path.join(ROOT, "specs")
FOLDS = os.path.join(ROOT, "tests", "impls", "folds")
FOLD_SPECS = sorted(glob.glob(os.path.join(SPECS, "broken", "fold_*.yaml")))
CORRECT_SPECS = sorted(glob.glob(os.path.join(SPECS, "*.yaml")))
# fold implementation -> the correct bundled spec it claims to implement
FOLD_IMPLS = {"concentric_swapped_branch": "concentric_disk", "quadrant_sign": "uniform_disk_polar",
              "abs_sphere": "uniform_sphere", "atan_for_atan2": "uniform_sphere_angles"}


def spec(name: str):
    path = os.path.join(SPECS, f"{name}.yaml")
    return load_spec(path if os.path.exists(path) else os.path.join(SPECS, "broken", f"{name}.yaml"))


def cell_centre(s, cell: int, k: int = 4) -> np.ndarray:
    """Centre of a box cell (first output most significant) in output coordinates, finite boxes."""
    bounds = {sym: (float(lo), float(hi)) for sym, lo, hi in s.support.box}
    idx = []
    for _ in range(s.m):
        idx.append(cell % k)
        cell //= k
    idx = idx[::-1]
    return np.array([bounds[o][0] + (bounds[o][1] - bounds[o][0]) * (i + 0.5) / k
                     for o, i in zip(s.outputs, idx)])


def assert_fold(res, s, over_pred, under_pred, sample_fn=None):
    """FAILED, over/under-covered cells named and in the right regions, ratio ≈ 2, fold pairs."""
    assert res.status == "FAILED" and res.check == "coverage"
    w = res.where
    over, under = w["over_covered"], w["under_covered"]
    assert len(over) >= 2 and len(under) >= 2
    for row in over:
        assert over_pred(row["cell"]), row["name"]
        assert row["name"] and row["sample"] > row["pdf"]
    for row in under:
        assert under_pred(row["cell"]), row["name"]
        assert row["sample"] < row["pdf"]
    # a 2-to-1 fold: every cell fully inside the folded region is hit twice as often
    assert any(abs(row["ratio"] - 2.0) < 0.1 for row in over)
    assert any(row["ratio"] == 0.0 for row in under)
    assert "over-covered" in res.message and "under-covered" in res.message
    # injectivity counter-examples: far apart in u, same x
    pairs = w["fold_pairs"]
    assert pairs, "no fold pair found"
    sf = sample_fn or compiled(s).T
    for pair in pairs:
        u = np.array([list(pair["u"].values())])
        v = np.array([list(pair["u_prime"].values())])
        assert np.max(np.abs(u - v)) >= 0.1
        P = np.zeros((1, len(s.params)))
        assert np.linalg.norm(sf(u, P) - sf(v, P)) < 1e-4
    assert "both map to x=(" in res.message
    ev = res.evidence
    for key in ("points", "seed", "alpha", "tail_bound", "pdf_side", "regions", "param_vectors",
                "generator", "precision"):
        assert key in ev
    assert ev["pdf_side"]["replicates"] == 32 and ev["pdf_side"]["z"] > 6


def sphere_band(cell, k=4):
    return cell // k      # bands upward from z = -1


FOLD_EXPECT = {
    # |x| > |y| covered twice, |y| > |x| never (diagonal cells are mixed and may go either way)
    "concentric": (lambda c: abs(cell_centre(spec("concentric_disk"), c)[0])
                   >= abs(cell_centre(spec("concentric_disk"), c)[1]),
                   lambda c: abs(cell_centre(spec("concentric_disk"), c)[1])
                   >= abs(cell_centre(spec("concentric_disk"), c)[0])),
    # first quadrant twice, fourth never
    "quadrant": (lambda c: np.all(cell_centre(spec("uniform_disk_polar"), c) > 0),
                 lambda c: cell_centre(spec("uniform_disk_polar"), c)[0] > 0
                 and cell_centre(spec("uniform_disk_polar"), c)[1] < 0),
    # upper hemisphere twice, lower never
    "sphere": (lambda c: sphere_band(c) >= 2, lambda c: sphere_band(c) < 2),
    # phi in (pi/2, 3pi/2) never; (0, pi/2) and (3pi/2, 2pi) twice; cell = i_theta*4 + i_phi
    "atan": (lambda c: c % 4 in (0, 3), lambda c: c % 4 in (1, 2)),
}
SPEC_KIND = {"fold_concentric_swapped_branch": "concentric", "fold_quadrant_sign": "quadrant",
             "fold_abs_sphere": "sphere", "fold_atan_for_atan2": "atan"}
IMPL_KIND = {"concentric_swapped_branch": "concentric", "quadrant_sign": "quadrant",
             "abs_sphere": "sphere", "atan_for_atan2": "atan"}


def test_four_fold_specs_exist():
    assert sorted(os.path.basename(p)[:-5] for p in FOLD_SPECS) == sorted(SPEC_KIND)


@pytest.mark.parametrize("path", FOLD_SPECS, ids=lambda p: os.path.basename(p))
def test_fold_spec_fails_coverage_only(path):
    s = load_spec(path)
    assert s.expect.verdict == "FAILED" and s.expect.check == "coverage" and s.expect.diagnosis == "fold"
    # the local identity holds: exact ratio at QMC points, and the numeric identity check
    ratio = vectorise(derive(s).ratio, tuple(s.inputs))
    u = np.random.default_rng(3).uniform(0.001, 0.999, (20000, s.n))
    q = ratio(u)
    assert np.all(np.abs(q - 1.0) < 1e-4), np.max(np.abs(q - 1))
    assert np.median(np.abs(q - 1.0)) < 1e-12
    assert numeric.check_identity(s, derive(s)).status == "VERIFIED"
    # the pdf integrates to 1 over the support (so normalisation cannot catch it either)
    tot = [float(np.sum((S.weight * compiled(s).pdf(S.x, np.zeros((len(S.x), 0))))[S.inside]))
           for S in (domain.sample_support(s, np.zeros(0), 2 ** 16, sd) for sd in range(4))]
    assert abs(np.mean(tot) - 1.0) < 2e-3, tot
    # ... yet coverage fails and says where
    res = check_coverage(s)
    assert_fold(res, s, *FOLD_EXPECT[SPEC_KIND[s.name]])


def _open(bug: str, lang: str, s):
    if lang == "c":
        name = FOLD_IMPLS[bug]
        return isolate.open_c(os.path.join(FOLDS, f"{bug}.c"), m=s.m, n=s.n,
                              symbols={"sample": f"{name}_sample", "pdf": f"{name}_pdf"})
    return isolate.open_py(os.path.join(FOLDS, f"{bug}.py"), m=s.m, n=s.n,
                           symbols={"sample": "sample", "pdf": "pdf"})


@pytest.mark.parametrize("lang", ["c", "py"])
@pytest.mark.parametrize("bug", sorted(FOLD_IMPLS))
def test_fold_impl_fails_coverage_not_identity(bug, lang):
    s = spec(FOLD_IMPLS[bug])
    with _open(bug, lang, s) as iso:
        sample = lambda u, P: iso.sample(u, P)[0]  # noqa: E731
        ident = fd.check_fd(s, sample, iso.pdf, points=2 ** 10)
        assert ident.status == "VERIFIED", ident.message
        res = check_coverage_fns(s, sample, iso.pdf)
        assert_fold(res, s, *FOLD_EXPECT[IMPL_KIND[bug]], sample_fn=sample)


def test_fold_localised_back_to_u():
    """Quadrant-sign fold: the u points landing in over-covered cells are u2 < 1/4 or u2 > 3/4
    (at 2^14 points even the corner cell x, y ∈ [0.5, 1), 2.4 % of the disk, is flagged)."""
    res = check_coverage(spec("fold_quadrant_sign"), points=2 ** 14)
    cells = res.where["u_cells"]
    assert cells and res.where["failing"] == res.where["total"] // 2
    for c in cells:
        lo, hi = c["cell"]["u2"]
        assert hi <= 0.25 or lo >= 0.75
        assert c["fail_fraction"] == 1.0
    # abs sphere: every u lands in the upper hemisphere, pairs are (u1, u2) ~ (1 - u1, u2)
    s = spec("fold_abs_sphere")
    res = check_coverage(s)
    for pair in res.where["fold_pairs"]:
        assert abs(pair["u"]["u1"] + pair["u_prime"]["u1"] - 1) < 1e-4
        assert abs(pair["u"]["u2"] - pair["u_prime"]["u2"]) < 1e-4


def test_find_fold_pairs_standalone_and_injective():
    s = spec("fold_atan_for_atan2")
    pairs = find_fold_pairs(s, over_cells=[0, 3, 4, 7, 8, 11, 12, 15], points=2048, seed=1)
    assert pairs and all(p["distance"] < 1e-5 for p in pairs)
    for p in pairs:   # atan folds u2 onto u2 ± 1/2
        assert abs(abs(p["u"]["u2"] - p["u_prime"]["u2"]) - 0.5) < 1e-4
    # an injective sampler has no fold pairs anywhere
    good = spec("uniform_sphere_angles")
    assert find_fold_pairs(good, over_cells=range(16), points=2048, seed=1) == []


@pytest.mark.parametrize("path", CORRECT_SPECS, ids=lambda p: os.path.basename(p))
def test_correct_spec_passes_coverage(path):
    s = load_spec(path)
    res = check_coverage(s)
    assert res.status == "VERIFIED", res.message
    assert res.where is None
    ev = res.evidence
    assert ev["points"] == 2 ** 12 and ev["alpha"] == 1e-7 and ev["regions"] >= 100
    # far from failing: every row's tail bound is >= 1000 x the failing threshold
    assert min(p["min_log10_p"] for p in ev["per_param"]) > math.log10(ev["tail_bound"]) + 3


def _float32_sample_fn(s):
    """The spec's T evaluated in float32 arithmetic (u and params cast on the way in)."""
    f = sp.lambdify(tuple(s.inputs) + s.param_symbols, list(s.transform), modules="numpy")

    def sample(u, P):
        u32, P32 = np.asarray(u, np.float32), np.asarray(P, np.float32)
        with np.errstate(all="ignore"):
            cols = f(*u32.T, *P32.T)
        return np.column_stack([np.broadcast_to(np.asarray(c, np.float32), (len(u),)) for c in cols])

    return sample


@pytest.mark.parametrize("name", ["concentric_disk", "uniform_sphere", "cosine_hemisphere",
                                  "ggx_isotropic", "box_muller"])
def test_float32_samplers_pass_coverage(name):
    s = spec(name)
    sf = _float32_sample_fn(s)
    assert sf(np.full((2, s.n), 0.3), np.zeros((2, len(s.params))) + 0.5).dtype == np.float32
    res = check_coverage_fns(s, sf, compiled(s).pdf)
    assert res.status == "VERIFIED", res.message
    assert res.evidence["precision"] == "float32"


def _square_spec(box_hi: str, pdf: str):
    return load_spec_text(f"""
name: sq
description: identity map on the unit square
inputs: [u1, u2]
output:
  - x: u1
  - y: u2
measure: lebesgue
pdf: {pdf}
support:
  domain: box
  box: {{x: [0, {box_hi}], y: [0, 1]}}
""")


def test_zero_variance_cells_do_not_fail():
    # cells aligned with the Sobol strata: every replicate gives identical counts on both sides
    res = check_coverage(_square_spec("1", "1"))
    assert res.status == "VERIFIED", res.message
    # half the cells lie outside the image: both sides exactly 0 there
    res = check_coverage(_square_spec("2", "where(x < 1, 1, 0)"))
    assert res.status == "VERIFIED", res.message
    # ... but a sampler that misses them while the pdf claims mass there fails, naming them
    res = check_coverage(_square_spec("2", "1/2"))
    assert res.status == "FAILED"
    assert {r["name"].split(", ")[0] for r in res.where["under_covered"]} == {"x∈[1,1.5)", "x∈[1.5,2)"}
    assert all(abs(r["ratio"] - 2) < 1e-6 for r in res.where["over_covered"])


def test_outside_support_fails():
    s = spec("uniform_disk_polar")
    sf = compiled(s).T
    res = check_coverage_fns(s, lambda u, P: 1.2 * sf(u, P), compiled(s).pdf, param_sets=1)
    assert res.status == "FAILED"
    assert res.where["outside"]["sample"] > 0.2
    assert "outside the support" in res.message


def test_coverage_deterministic():
    s = spec("fold_abs_sphere")
    a, b = check_coverage(s, seed=5), check_coverage(s, seed=5)
    assert a.message == b.message and a.where == b.where


@pytest.mark.parametrize("path", [p for p in CORRECT_SPECS if load_spec(p).inverse is not None],
                         ids=lambda p: os.path.basename(p))
def test_bundled_inverse_passes(path):
    s = load_spec(path)
    res = check_inverse_numeric(s)
    assert res.status == "VERIFIED", res.message
    assert res.evidence["max_error"] < 1e-10
    assert res.evidence["tolerance"] == pytest.approx(math.sqrt(np.finfo(float).eps))


def test_wrong_inverse_fails_and_is_localised():
    s = spec("uniform_sphere")
    x, y, z = s.outputs
    bad = dataclasses.replace(s, inverse=((1 - z) / 2, sp.atan2(y, x) / (2 * sp.pi)))  # no "mod 1"
    res = check_inverse_numeric(bad)
    assert res.status == "FAILED"
    assert res.where["bbox"]["u2"][0] >= 0.5 - 1e-6    # only where atan2 < 0, i.e. u2 > 1/2
    assert 0.4 < res.where["failing"] / res.where["total"] < 0.6
    assert "T^-1(T(u)) != u" in res.message
    # a user inverse function (numpy), swapped coordinates
    good_inv = compiled(s).inverse
    res = check_inverse_numeric(s, inverse_fn=lambda X, P: good_inv(X, P)[:, ::-1])
    assert res.status == "FAILED"


def test_inverse_float32_sampler_and_skip():
    s = spec("concentric_disk")
    res = check_inverse_numeric(s, sample_fn=_float32_sample_fn(s))
    assert res.status == "VERIFIED" and res.evidence["precision"] == "float32"
    assert res.evidence["tolerance"] == pytest.approx(math.sqrt(np.finfo(np.float32).eps))
    assert check_inverse_numeric(spec("fold_abs_sphere")).status == "SKIPPED"


def test_chi2_sane_for_correct_and_tiny_for_fold():
    for name in ("uniform_sphere", "concentric_disk"):
        res = chi2.chi2_test(spec(name), samples=2 ** 14)
        assert res["p_value"] > 1e-3, res
        assert res["dof"] == res["cells"] - 1 and res["cells"] > 30
    res = chi2.chi2_test(spec("fold_abs_sphere"), samples=2 ** 12)
    assert res["p_value"] < 1e-12
    with _open("quadrant_sign", "py", spec("uniform_disk_polar")) as iso:
        res = chi2.chi2_test(spec("uniform_disk_polar"), lambda u, P: iso.sample(u, P)[0], iso.pdf,
                             samples=2 ** 12)
    assert res["p_value"] < 1e-12


def test_chi2_pooling():
    E, O = chi2.pool(np.array([0.0, 1.0, 2.0, 3.0, 50.0, 60.0]), np.array([0, 1, 2, 3, 50, 60]), 5.0)
    assert E.sum() == pytest.approx(116.0) and O.sum() == 116
    assert np.all(E >= 5.0) and len(E) == 3
