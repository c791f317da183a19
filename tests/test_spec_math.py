"""Independent numpy check of the math in every bundled spec (specs/ and specs/broken/).

For each spec, ``derive(spec).ratio = |det J| w(T(u)) pdf(T(u)) / p_in(u)`` is
lambdified and evaluated at seeded random points of u x params:

- correct specs (specs/*.yaml): ratio == 1 to 1e-9, pdf(T(u)) > 0, the declared
  inverse satisfies inverse(T(u)) == u to 1e-9, the pdf integrates to 1 over the
  support (QMC, 5 standard errors) and samples of T fill the support's cells in
  proportion to their pdf mass;
- broken specs (specs/broken/*.yaml): the failure named by ``expect`` is real --
  a constant ratio equal to ``expect.ratio``, a non-constant failing region, a
  negative pdf with the right magnitude, a normalisation integral equal to
  ``expect.ratio``, or (``coverage``) an exact identity with mis-filled cells.

Points: numpy ``default_rng(SEED)`` uniform on [EDGE, 1 - EDGE]^n x param box for
the pointwise checks; scrambled Sobol (scipy.stats.qmc, seed SEED) for integrals
and histograms.  Everything is float64.
"""
from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import sympy as sp
from scipy.stats import qmc

from isval_sym.derive import Derivation, derive
from isval_sym.model import Spec
from isval_sym.spec import load_spec

SPECS = Path(__file__).resolve().parent.parent / "specs"
CORRECT = sorted(SPECS.glob("*.yaml"))
BROKEN = sorted(p for p in (SPECS / "broken").glob("*.yaml")
                if not p.stem.startswith("mix_"))   # multi-lobe showcases: test_mixture, test_bundled_specs

SEED = 20240611
N_POINTS = 400                 # pointwise checks
EDGE = 1e-3                    # keep u off the boundary of [0,1)^n (log/sqrt endpoints)
RTOL = 1e-9                    # ratio == 1, inverse round trip
N_QMC = 2 ** 16                # normalisation / histogram points
N_REPS = 16                    # independent scrambles for the RQMC standard error
INF_CAP = 9.0                  # +-oo box bounds are cut here for the QMC integral (N(0,1) tail < 1e-18)
CELL_TOL = 0.005               # |pdf mass - sample fraction| allowed per histogram cell
BINS = 4                       # histogram cells per output axis (sphere: z and azimuth)


@lru_cache(maxsize=None)
def spec_of(path: Path) -> Spec:
    return load_spec(str(path))


def ids(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]


def fn(args: tuple[sp.Symbol, ...], expr: sp.Basic) -> Callable[..., np.ndarray]:
    """numpy function of ``args`` returning a float array broadcast to the input length
    (sympy's lambdify with its common subexpressions: spherical_triangle's ratio, 91k
    operations, takes 4 s to print as one tree and under 1 s with them)."""
    f = sp.lambdify(args, expr, modules="numpy", cse=True)

    def call(*cols: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            out = np.asarray(f(*cols), dtype=float)
        return np.broadcast_to(out, np.shape(cols[0])).copy() if cols else out

    return call


def random_points(spec: Spec, n: int = N_POINTS, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """(u, params): u uniform on [EDGE, 1 - EDGE]^n, params uniform on their box."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(EDGE, 1 - EDGE, size=(n, spec.n))
    lo = np.array([p.lo_f for p in spec.params])
    hi = np.array([p.hi_f for p in spec.params])
    p = lo + (hi - lo) * rng.uniform(size=(n, len(spec.params)))
    return u, p


def cols(*arrays: np.ndarray) -> list[np.ndarray]:
    return [a[:, k] for a in arrays for k in range(a.shape[1])]


@lru_cache(maxsize=None)
def derived(spec: Spec) -> Derivation:
    """``derive(spec)``, once per spec (``spec_of`` gives each path one Spec)."""
    return derive(spec)


def ratio_at(spec: Spec, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    return fn(spec.inputs + spec.param_symbols, derived(spec).ratio)(*cols(u, p))


def pdf_at_T(spec: Spec, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    return fn(spec.inputs + spec.param_symbols, derived(spec).pdf_at_T)(*cols(u, p))


def outputs_at(spec: Spec, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    args = spec.inputs + spec.param_symbols
    return np.stack([fn(args, t)(*cols(u, p)) for t in spec.transform], axis=1)


# ---------------------------------------------------------------- support integrals

def mid_params(spec: Spec) -> np.ndarray:
    return np.array([[(p.lo_f + p.hi_f) / 2 for p in spec.params]])


def support_points(spec: Spec, p: np.ndarray, n: int = N_QMC,
                   seed: int = SEED) -> tuple[np.ndarray, float]:
    """Scrambled-Sobol points uniform over the support's bounding set, and its volume.

    sphere: z uniform on [-1, 1], azimuth uniform (Archimedes: uniform in area, 4 pi);
    triangle: v0 + a e1 + b e2 with (a, b) uniform on the unit square, reflected to
    (1 - a, 1 - b) when a + b > 1, volume |e1 x e2| / 2;
    box: the box at params ``p`` (one row), +-oo cut at +-INF_CAP.
    """
    dim = 2 if spec.support.domain in ("sphere", "triangle") else spec.m
    s = qmc.Sobol(dim, scramble=True, seed=seed).random(n)
    if spec.support.domain == "triangle":
        v0, e1, e2 = triangle_frame(spec, p)
        ab = np.where((s[:, 0] + s[:, 1] > 1)[:, None], 1 - s, s)
        return v0 + ab[:, :1] * e1 + ab[:, 1:] * e2, float(np.linalg.norm(np.cross(e1, e2))) / 2
    if spec.support.domain == "sphere":
        z = 2 * s[:, 0] - 1
        ph = 2 * math.pi * s[:, 1]
        r = np.sqrt(1 - z * z)
        return np.stack([r * np.cos(ph), r * np.sin(ph), z], axis=1), 4 * math.pi
    pvals = {sym: float(v) for sym, v in zip(spec.param_symbols, p[0])}
    lo, hi = [], []
    for _, a, b in spec.support.box:
        a = float(a.subs(pvals)) if a.free_symbols else float(a)
        b = float(b.subs(pvals)) if b.free_symbols else float(b)
        lo.append(max(a, -INF_CAP))
        hi.append(min(b, INF_CAP))
    lo_a, hi_a = np.array(lo), np.array(hi)
    return lo_a + (hi_a - lo_a) * s, float(np.prod(hi_a - lo_a))


def triangle_frame(spec: Spec, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """v0, e1 = v1 - v0, e2 = v2 - v0 of a triangle support at params ``p`` (one row)."""
    pvals = {sym: float(v) for sym, v in zip(spec.param_symbols, p[0])}
    V = np.array([[float(sp.sympify(c).subs(pvals)) for c in v] for v in spec.support.vertices])
    return V[0], V[1] - V[0], V[2] - V[0]


def support_density(spec: Spec, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """pdf(x) * w(x) * [x satisfies every `where` relation], params ``p`` (one row)."""
    args = spec.outputs + spec.param_symbols
    pc = [np.full(len(x), v) for v in p[0]]
    xc = [x[:, k] for k in range(x.shape[1])]
    val = fn(args, spec.pdf)(*xc, *pc)
    if spec.measure.kind == "density":
        val = val * fn(args, spec.measure.density)(*xc, *pc)
    for rel in spec.support.where:
        val = np.where(fn(args, sp.Piecewise((1, rel), (0, True)))(*xc, *pc) > 0, val, 0.0)
    return val


def integral(spec: Spec, p: np.ndarray) -> tuple[float, float]:
    """Randomised-QMC estimate of the pdf's integral over the support, and its standard error.

    N_REPS independently scrambled Sobol sets of N_QMC // N_REPS points (seeds SEED + k);
    the standard error is the spread of the replicate means over sqrt(N_REPS).
    """
    means = []
    for k in range(N_REPS):
        x, vol = support_points(spec, p, n=N_QMC // N_REPS, seed=SEED + k)
        f = vol * support_density(spec, x, p)
        assert np.all(np.isfinite(f)), f"{spec.name}: non-finite pdf on the support"
        means.append(f.mean())
    return float(np.mean(means)), float(np.std(means, ddof=1) / math.sqrt(N_REPS))


def cell_of(spec: Spec, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Flat histogram cell of each output point (sphere: z x azimuth; box: per axis)."""
    if spec.support.domain == "sphere":
        a = (x[:, 2] + 1) / 2
        b = (np.arctan2(x[:, 1], x[:, 0]) + math.pi) / (2 * math.pi)
        coords = np.stack([a, b], axis=1)
    elif spec.support.domain == "triangle":   # barycentric (b1, b2) by least squares
        v0, e1, e2 = triangle_frame(spec, p)
        coords = np.linalg.lstsq(np.stack([e1, e2], axis=1), (x - v0).T, rcond=None)[0].T
    else:
        lo, hi = [], []
        pvals = {sym: float(v) for sym, v in zip(spec.param_symbols, p[0])}
        for _, a, b in spec.support.box:
            a = float(a.subs(pvals)) if a.free_symbols else float(a)
            b = float(b.subs(pvals)) if b.free_symbols else float(b)
            lo.append(a if math.isfinite(a) else -3.0)   # infinite bounds: cells over [-3, 3],
            hi.append(b if math.isfinite(b) else 3.0)    # the tails clipped into the end cells
        coords = (x - np.array(lo)) / (np.array(hi) - np.array(lo))
    idx = np.clip((coords * BINS).astype(int), 0, BINS - 1)
    return np.ravel_multi_index(tuple(idx.T), (BINS,) * idx.shape[1])


def cell_mismatch(spec: Spec) -> tuple[np.ndarray, np.ndarray, float]:
    """(pdf mass per cell, sample fraction per cell, allowed deviation) at mid params."""
    p = mid_params(spec)
    x, vol = support_points(spec, p)
    mass = np.bincount(cell_of(spec, x, p), weights=vol * support_density(spec, x, p) / len(x),
                       minlength=BINS ** (2 if spec.support.domain in ("sphere", "triangle") else spec.m))
    u = qmc.Sobol(spec.n, scramble=True, seed=SEED + 1).random(N_QMC)
    u = np.clip(u, 1e-12, 1 - 1e-12)
    X = outputs_at(spec, u, np.repeat(p, len(u), axis=0))
    w = fn(spec.inputs, spec.input_pdf)(*cols(u))     # non-uniform inputs: weight by p_in
    freq = np.bincount(cell_of(spec, X, p), weights=w / w.sum(), minlength=len(mass))
    return mass, freq, CELL_TOL


# ---------------------------------------------------------------- correct specs

def test_library_is_complete() -> None:
    names = {p.stem for p in CORRECT}
    for want in ("uniform_disk_polar", "concentric_disk", "uniform_sphere", "uniform_hemisphere",
                 "cosine_hemisphere", "uniform_cone", "uniform_spherical_cap", "phong_lobe",
                 "ggx_isotropic", "ggx_anisotropic", "beckmann", "uniform_triangle",
                 "box_muller", "truncated_exponential", "uniform_sphere_angles"):
        assert want in names
    assert any(spec_of(p).measure.kind == "density" for p in CORRECT)
    assert any(spec_of(p).input_pdf != 1 for p in CORRECT)
    assert len([p for p in BROKEN if not p.stem.startswith("fold_")]) >= 8


@pytest.mark.parametrize("path", CORRECT, ids=ids(CORRECT))
def test_correct_spec_identity(path: Path) -> None:
    spec = spec_of(path)
    assert spec.expect is not None and spec.expect.verdict in ("PROVED", "VERIFIED")
    u, p = random_points(spec)
    q = ratio_at(spec, u, p)
    assert np.all(np.isfinite(q)), f"{spec.name}: non-finite ratio"
    assert np.max(np.abs(q - 1)) <= RTOL, f"{spec.name}: max |ratio - 1| = {np.max(np.abs(q - 1)):.3g}"
    assert np.all(pdf_at_T(spec, u, p) > 0)


@pytest.mark.parametrize("path", CORRECT, ids=ids(CORRECT))
def test_correct_spec_inverse(path: Path) -> None:
    spec = spec_of(path)
    assert spec.inverse is not None, f"{spec.name}: every bundled sampler declares its inverse"
    u, p = random_points(spec)
    x = outputs_at(spec, u, p)
    args = spec.outputs + spec.param_symbols
    back = np.stack([fn(args, e)(*cols(x, p)) for e in spec.inverse], axis=1)
    err = np.max(np.abs(back - u))
    assert err <= RTOL, f"{spec.name}: max |inverse(T(u)) - u| = {err:.3g}"


@pytest.mark.parametrize("path", CORRECT, ids=ids(CORRECT))
def test_correct_spec_normalised(path: Path) -> None:
    spec = spec_of(path)
    value, se = integral(spec, mid_params(spec))
    assert se < 0.02, f"{spec.name}: QMC standard error {se:.3g} too large to judge"
    assert abs(value - 1) <= 5 * se + 1e-3, f"{spec.name}: integral {value:.5f} +- {se:.2g}"


@pytest.mark.parametrize("path", CORRECT, ids=ids(CORRECT))
def test_correct_spec_fills_support(path: Path) -> None:
    spec = spec_of(path)
    mass, freq, tol = cell_mismatch(spec)
    assert np.max(np.abs(mass - freq)) <= tol, (
        f"{spec.name}: cell mass {np.round(mass, 4)} vs sample fraction {np.round(freq, 4)}")


# ---------------------------------------------------------------- broken specs

def region_rules() -> dict[str, Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]]:
    """The ratio each 'region' bug's description predicts, as a function of (u, params, x = T(u))."""
    def ggx_confusion(u: np.ndarray, p: np.ndarray, x: np.ndarray) -> np.ndarray:
        a, z2 = p[:, 0], x[:, 2] ** 2
        return (((a ** 2 - 1) * z2 + 1) / ((a - 1) * z2 + 1)) ** 2

    def aniso_swap(u: np.ndarray, p: np.ndarray, x: np.ndarray) -> np.ndarray:
        ax, ay = p[:, 0], p[:, 1]
        right = x[:, 0] ** 2 / ax ** 2 + x[:, 1] ** 2 / ay ** 2 + x[:, 2] ** 2
        swapped = x[:, 0] ** 2 / ay ** 2 + x[:, 1] ** 2 / ax ** 2 + x[:, 2] ** 2
        return (right / swapped) ** 2

    return {
        # only the |a| <= |b| wedges carry the pi/2 typo: ratio 2 there, 1 elsewhere
        "concentric_disk_branch_bug":
            lambda u, p, x: np.where(np.abs(2 * u[:, 0] - 1) <= np.abs(2 * u[:, 1] - 1), 2.0, 1.0),
        "missing_sin_theta": lambda u, p, x: 1 / np.sin(x[:, 0]),
        "ggx_alpha_squared_confusion": ggx_confusion,
        "beckmann_missing_cos": lambda u, p, x: 1 / x[:, 2],
        "box_muller_missing_two": lambda u, p, x: 1 / (2 * np.sqrt(u[:, 0])),
        "ggx_anisotropic_swapped_alphas": aniso_swap,
        # pdf 1/(xy-projected area) = 2 instead of 2/sqrt(1 + h^2)
        "triangle_3d_projected_area": lambda u, p, x: np.sqrt(1 + p[:, 0] ** 2),
        # the missing reflection Jacobian: ratio 4 |wo.h| = 2 |wo + wi|, wo = (sin t, 0, cos t)
        "ggx_reflection_missing_jacobian": lambda u, p, x: 2 * np.sqrt(
            (x[:, 0] + np.sin(p[:, 1])) ** 2 + x[:, 1] ** 2 + (x[:, 2] + np.cos(p[:, 1])) ** 2),
    }


def fails(q: np.ndarray) -> np.ndarray:
    return ~(np.abs(q - 1) <= 1e-6)


@pytest.mark.parametrize("path", BROKEN, ids=ids(BROKEN))
def test_broken_spec_failure_is_real(path: Path) -> None:
    spec = spec_of(path)
    ex = spec.expect
    assert ex is not None and ex.verdict == "FAILED" and ex.check is not None
    u, p = random_points(spec)
    q = ratio_at(spec, u, p)
    if ex.check == "identity" and ex.diagnosis == "constant_ratio":
        assert ex.ratio is not None
        assert np.max(np.abs(q / ex.ratio - 1)) <= 1e-9, f"{spec.name}: ratio range {q.min()}..{q.max()}"
    elif ex.check == "identity":
        assert ex.diagnosis == "region"
        bad = fails(q)
        assert bad.mean() >= 0.2, f"{spec.name}: only {bad.mean():.2%} of points fail"
        assert np.ptp(q[np.isfinite(q)]) > 1e-3, f"{spec.name}: ratio is constant, not a region"
        rule = region_rules().get(spec.name)
        if rule is not None:
            want = rule(u, p, outputs_at(spec, u, p))
            assert np.max(np.abs(q / want - 1)) <= RTOL, f"{spec.name}: ratio differs from its description"
    elif ex.check == "sign":
        assert np.all(pdf_at_T(spec, u, p) < 0), f"{spec.name}: pdf(T(u)) must be negative everywhere"
        assert np.max(np.abs(np.abs(q) - 1)) <= RTOL, f"{spec.name}: |ratio| must be 1 (sign-only bug)"
    elif ex.check == "normalisation":
        assert np.max(np.abs(q - 1)) <= RTOL, f"{spec.name}: identity must hold (normalisation-only bug)"
        assert ex.ratio is not None
        value, se = integral(spec, mid_params(spec))
        assert abs(value - ex.ratio) <= 5 * se + 1e-3, f"{spec.name}: integral {value:.5f} +- {se:.2g}"
    elif ex.check == "coverage":
        assert np.max(np.abs(q - 1)) <= RTOL, f"{spec.name}: identity must hold (coverage-only bug)"
        value, se = integral(spec, mid_params(spec))
        assert abs(value - 1) <= 5 * se + 1e-3, f"{spec.name}: integral {value:.5f}"
        mass, freq, tol = cell_mismatch(spec)
        assert np.max(np.abs(mass - freq)) > 6 * tol, (
            f"{spec.name}: samples fill the support like the pdf: {np.round(mass, 3)} vs {np.round(freq, 3)}")
    else:
        pytest.fail(f"{spec.name}: no numeric check for expect.check={ex.check!r}")


def test_region_rules_name_real_specs() -> None:
    names = {p.stem for p in BROKEN}
    assert set(region_rules()) <= names


def test_constant_ratio_specs_fail_normalisation_by_the_same_factor() -> None:
    """A constant ratio k from a mis-scaled pdf (pdf = k * true density) means it integrates to k."""
    for name in ("cosine_hemisphere_missing_inv_pi", "uniform_triangle_double_area"):
        spec = spec_of(SPECS / "broken" / f"{name}.yaml")
        assert spec.expect is not None and spec.expect.ratio is not None
        value, se = integral(spec, mid_params(spec))
        assert abs(value - spec.expect.ratio) <= 5 * se + 1e-3, f"{name}: integral {value:.5f}"
