"""Coverage's region family and exact tail bounds: sums/maxima agree with brute force,
jittered points are one per box, the bounds are valid and tight where they should be."""
import math

import numpy as np
import pytest
from scipy import stats

from isval_sym import coverage, qmc, regions
from isval_sym import domains as domain
from isval_sym.spec import load_spec


def _points(name: str, n: int = 2048):
    s = load_spec(f"specs/{name}.yaml")
    th = qmc.param_grid(s, 1, 0)[0]
    sup = domain.sample_support(s, th, n, 0)
    t, axes, d = domain.unit_coords(s, sup.x, th)
    return s, sup, t, regions.family(axes, d, tuple(sup.cell_names))


@pytest.mark.parametrize("name", ["uniform_sphere", "concentric_disk", "uniform_triangle_3d", "uniform_ball",
                                  "truncated_exponential"])
def test_sums_and_maxima_match_brute_force(name):
    s, sup, t, fam = _points(name)
    rng = np.random.default_rng(0)
    w = rng.random(len(t))
    rep = rng.integers(0, 3, len(t))
    pts = regions.bin_points(fam, t, sup.cell)
    S = regions.sums(fam, pts, w, rep, 3)
    Mx = regions.maxima(fam, pts, w)
    assert S.shape == (3, fam.size) and len(fam.names) == len(set(fam.names)) == fam.size
    for i in list(rng.choice(fam.size, 80, replace=False)) + [0, fam.size - 1]:
        inside = regions.contains(fam, i, t, sup.cell)
        for r in range(3):
            assert S[r, i] == pytest.approx(w[inside & (rep == r)].sum(), abs=1e-9)
        assert Mx[i] == pytest.approx(w[inside].max() if inside.any() else 0.0)


def test_region_membership_is_what_the_name_says():
    s, sup, t, fam = _points("uniform_sphere")
    z = sup.x[:, 2]
    phi = np.mod(np.arctan2(sup.x[:, 1], sup.x[:, 0]), 2 * np.pi)
    i = fam.names.index("z∈[-1,0)")
    assert np.array_equal(regions.contains(fam, i, t, sup.cell), z < 0)
    j = fam.names.index("φ∈[3π/2,2π)∪[0,π/2)")              # a wrapping interval
    assert np.array_equal(regions.contains(fam, j, t, sup.cell), np.cos(phi) > 0)
    k = fam.names.index("φ mod π∈[π/4,3π/4)")                # a pair of opposite sectors
    assert np.array_equal(regions.contains(fam, k, t, sup.cell), np.abs(sup.x[:, 1]) > np.abs(sup.x[:, 0]))
    c = fam.names.index(sup.cell_names[5])
    assert fam.kinds[c] == "cell" and fam.cells[c] == 5
    assert np.array_equal(regions.contains(fam, c, t, sup.cell), sup.cell == 5)
    # points off the domain are in no region
    t_off = np.full((3, t.shape[1]), np.nan)
    assert regions.sums(fam, regions.bin_points(fam, t_off, np.full(3, -1)), np.ones(3)).sum() == 0


def test_stratified_one_point_per_box():
    assert qmc.grid_shape(2, 96) == (12, 8) and qmc.grid_shape(3, 4096) == (16, 16, 16)
    assert np.prod(qmc.grid_shape(2, 7)) == 7
    u = qmc.stratified(2, 96, 4)
    box = np.floor(u * np.array([12, 8])).astype(int)
    assert len({tuple(b) for b in box}) == 96
    assert np.array_equal(u, qmc.stratified(2, 96, 4)) and not np.array_equal(u, qmc.stratified(2, 96, 5))
    assert np.all((u > 0) & (u < 1))


@pytest.mark.parametrize("N,p", [(40, 0.5), (96, 0.25), (500, 0.1), (1000, 0.03)])
def test_chernoff_bound_is_valid_and_close(N, p):
    """The bound is >= the exact binomial tail (i.i.d. is the worst case of Hoeffding's
    theorem) and within a factor ~sqrt(N) of it; it is exactly (1-p)^N at 0 hits."""
    for k in range(0, N + 1, max(1, N // 40)):
        lp = float(coverage.chernoff_log_p(np.array([k / N]), np.array([p]), np.array([p]), N)[0])
        log_exact = stats.binom.logcdf(k, N, p) if k / N < p else stats.binom.logsf(k - 1, N, p)
        if lp < 0 and log_exact > -300:            # scipy's log tails underflow beyond that
            assert lp >= log_exact - 1e-9
            assert lp <= log_exact + 0.5 * math.log(N) + 2
    lp0 = coverage.chernoff_log_p(np.array([0.0]), np.array([p]), np.array([p]), N)[0]
    assert lp0 == pytest.approx(N * math.log1p(-p))
    # inside the band there is no evidence at all
    assert coverage.chernoff_log_p(np.array([0.3]), np.array([0.2]), np.array([0.4]), N)[0] == 0.0


def test_bernstein_bound_covers_simulated_tails():
    rng = np.random.default_rng(1)
    N, reps = 64, 20000
    y = rng.uniform(-1, 1, (reps, N))                    # mean 0, variance 1/3
    shat = y.mean(axis=1)
    lp = coverage.bernstein_log_p(shat, np.zeros(reps), np.zeros(reps), np.full(reps, 1 / 3), N)
    for c in (-2.0, -4.0, -6.0):                          # P(bound <= e^c) <= 2 e^c (two tails)
        assert np.mean(lp <= c) <= 2 * math.exp(c) + 3 * math.sqrt(2 * math.exp(c) / reps)


def test_small_point_counts_never_fail_correct_specs():
    for name in ("uniform_sphere", "concentric_disk", "ggx_isotropic", "uniform_triangle_3d",
                 "linear_input_square", "box_muller"):
        s = load_spec(f"specs/{name}.yaml")
        for N in (4, 16, 64, 256):
            res = coverage.check_coverage(s, points=N, seed=N)
            assert res.status == "VERIFIED", (name, N, res.message)


def test_folds_detected_with_few_samples():
    """Half the sphere never hit: (1/2)^N < alpha / (2 rows) from N = 35 on; the quadrant fold
    (a quarter of the disk never hit) from N ~ 90 on."""
    fold = load_spec("specs/broken/fold_abs_sphere.yaml")
    assert coverage.check_coverage(fold, points=24).status == "VERIFIED"      # too few to tell
    for N in (48, 64, 256):
        res = coverage.check_coverage(fold, points=N)
        assert res.status == "FAILED" and res.evidence["points"] == N
        holes = res.where["under_covered"] + res.where["regions"]["under_covered"]
        assert holes and all(r["ratio"] == 0.0 for r in holes)
        assert any(r["name"] == "z∈[-1,0)" for r in holes)          # the whole lower hemisphere
    quad = load_spec("specs/broken/fold_quadrant_sign.yaml")
    res = coverage.check_coverage(quad, points=128)
    assert res.status == "FAILED"
    assert any("y∈[-1,0)" in r["name"] and r["ratio"] == 0.0 for r in res.where["regions"]["under_covered"])


def test_support_replicates_are_independent_quadratures():
    s = load_spec("specs/uniform_sphere.yaml")
    sup = domain.support_replicates(s, np.zeros(0), 256, 3, 8)
    assert sup.x.shape == (8 * 256, 3)
    per_rep = sup.weight.reshape(8, 256).sum(axis=1)
    assert np.allclose(per_rep, 4 * np.pi)                     # each replicate: the sphere's area
    z_means = (sup.weight * sup.x[:, 2]).reshape(8, 256).sum(axis=1) / (4 * np.pi)
    assert np.all(np.abs(z_means) < 0.02) and np.ptp(z_means) > 0   # unbiased, not identical
    again = domain.support_replicates(s, np.zeros(0), 256, 3, 8)
    assert np.array_equal(sup.x, again.x)
