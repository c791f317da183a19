"""Tests of the finite-difference identity engine (isval_sym.fd).

Hand-written vectorised numpy samplers, each in double and in float32 (inputs cast
with astype(np.float32) inside, outputs returned as float64): correct samplers must
be VERIFIED with zero FAIL points; mutants must be FAILED with a localisation that
contains the bug region.  The last tests run every bundled spec's generated numpy
module through ``check_fd``.
"""
from __future__ import annotations

import glob
import importlib.util
import os

import numpy as np
import pytest
from scipy.stats import qmc

from isval_sym import fd
from isval_sym.spec import load_spec

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRECS = {"float64": np.float64, "float32": np.float32}

# ----------------------------------------------------------------------------- samplers
PI = np.pi

def _c(a, dt):
    return np.asarray(a, dtype=np.float64).astype(dt)

def cosine_hemisphere(dt=np.float64, naive_sin=False, pdf_scale=1.0):
    def sample(u, P):
        u1, u2 = _c(u[:, 0], dt), _c(u[:, 1], dt)
        z = np.sqrt(dt(1) - u1)
        r = np.sqrt(np.maximum(dt(0), dt(1) - z * z)) if naive_sin else np.sqrt(u1)
        phi = dt(2 * PI) * u2
        return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1).astype(np.float64)
    def pdf(x, P):
        z = _c(x[:, 2], dt)
        return (z / dt(PI) * dt(pdf_scale)).astype(np.float64)
    return sample, pdf

def concentric(dt=np.float64, branch_bug=False):
    def sample(u, P):
        a = dt(2) * _c(u[:, 0], dt) - dt(1)
        b = dt(2) * _c(u[:, 1], dt) - dt(1)
        m1 = np.abs(a) > np.abs(b)
        with np.errstate(all="ignore"):
            r = np.where(m1, a, b)
            phi = np.where(m1, dt(PI / 4) * (b / a), dt(PI / 2) - dt(PI / 4) * (a / b))
        if branch_bug:   # branch |b| >= |a|: radius squashed by (1 - 0.1 (1 - |r|)) -> area distortion
            r = np.where(m1, r, r * (dt(0.9) + dt(0.1) * np.abs(r)))
        return np.stack([r * np.cos(phi), r * np.sin(phi)], 1).astype(np.float64)
    def pdf(x, P):
        return np.full(len(x), 1 / PI)
    return sample, pdf

def ggx(dt=np.float64, naive=False, bug_above=None):
    def sample(u, P):
        u1, u2, al = _c(u[:, 0], dt), _c(u[:, 1], dt), _c(P[:, 0], dt)
        if naive:
            t2 = al * al * u1 / (dt(1) - u1)
            ct = dt(1) / np.sqrt(dt(1) + t2)
            st = np.sqrt(np.maximum(dt(0), dt(1) - ct * ct))
        else:
            q = dt(1) + (al * al - dt(1)) * u1
            ct = np.sqrt((dt(1) - u1) / q)
            st = al * np.sqrt(u1 / q)
        phi = dt(2 * PI) * u2
        return np.stack([st * np.cos(phi), st * np.sin(phi), ct], 1).astype(np.float64)
    def pdf(x, P):
        z, al = _c(x[:, 2], dt), _c(P[:, 0], dt)
        a2 = al * al
        d = (a2 - dt(1)) * z * z + dt(1)
        out = a2 * z / (dt(PI) * d * d)
        if bug_above is not None:
            out = np.where(al > dt(bug_above), out * dt(1.05), out)
        return out.astype(np.float64)
    return sample, pdf

def box_muller(dt=np.float64):
    def sample(u, P):
        u1, u2 = _c(u[:, 0], dt), _c(u[:, 1], dt)
        r = np.sqrt(dt(-2) * np.log(u1))
        phi = dt(2 * PI) * u2
        return np.stack([r * np.cos(phi), r * np.sin(phi)], 1).astype(np.float64)
    def pdf(x, P):
        x0, x1 = _c(x[:, 0], dt), _c(x[:, 1], dt)
        return (np.exp(-(x0 * x0 + x1 * x1) / dt(2)) / dt(2 * PI)).astype(np.float64)
    return sample, pdf

def trunc_exp(dt=np.float64, lam=1.5, b=2.0):
    c = 1 - np.exp(-lam * b)
    def sample(u, P):
        u1 = _c(u[:, 0], dt)
        return (-np.log1p(-u1 * dt(c)) / dt(lam)).astype(np.float64).reshape(-1, 1)
    def pdf(x, P):
        x0 = _c(x[:, 0], dt)
        return (dt(lam) * np.exp(-dt(lam) * x0) / dt(c)).astype(np.float64)
    return sample, pdf

def hemisphere_two_to_one(dt=np.float64):
    def sample(u, P):
        u1, u2 = _c(u[:, 0], dt), _c(u[:, 1], dt)
        z = dt(1) - u1
        r = np.sqrt(np.maximum(dt(0), dt(1) - z * z))
        phi = dt(4 * PI) * u2
        return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1).astype(np.float64)
    def pdf(x, P):
        return np.full(len(x), 1 / (2 * PI))
    return sample, pdf

def with_pdf(pair, f):
    s, p = pair
    return s, (lambda x, P: f(x, P, p(x, P)))

def with_sample(pair, f):
    s, p = pair
    return (lambda u, P: f(u, P, s(u, P))), p


# ----------------------------------------------------------------------------- helpers

def run(pair, n, m, *, prec, p_names=(), p_range=None, N=2 ** 13, seed=1, measure=None):
    """fd_identity + summarise at N scrambled Sobol points (params mapped to p_range)."""
    sf, pf = pair
    p = len(p_names)
    X = qmc.Sobol(n + p, scramble=True, seed=seed).random(N)
    u, P = X[:, :n], X[:, n:]
    if p:
        P = p_range[0] + P * (p_range[1] - p_range[0])
    res = fd.fd_identity(sf, pf, u, P, m=m, precision=prec,
                         measure=measure or ("surface" if m > n else "lebesgue"))
    out = fd.summarise(res, u_names=[f"u{i + 1}" for i in range(n)], p_names=list(p_names),
                       p_ranges=[p_range] * p, seed=seed, generator="scrambled Sobol")
    return res, out


CORRECT = {
    "cosine_hemisphere": (lambda dt: cosine_hemisphere(dt), 2, 3, (), None),
    "cosine_hemisphere_naive_sin": (lambda dt: cosine_hemisphere(dt, naive_sin=True), 2, 3, (), None),
    "concentric_disk": (lambda dt: concentric(dt), 2, 2, (), None),
    "ggx": (lambda dt: ggx(dt), 2, 3, ("alpha",), (0.05, 1.0)),
    "ggx_naive_sin": (lambda dt: ggx(dt, naive=True), 2, 3, ("alpha",), (0.05, 1.0)),
    "box_muller": (lambda dt: box_muller(dt), 2, 2, (), None),
    "truncated_exponential": (lambda dt: trunc_exp(dt), 1, 1, (), None),
}


# ----------------------------------------------------------------------------- tests

def test_status_codes_and_steps():
    assert (fd.PASS, fd.FAIL, fd.DISCONTINUITY, fd.NONFINITE, fd.PDF_ZERO, fd.UNRESOLVED, fd.NO_MASS) == tuple(range(7))
    assert fd.STATUS_NAMES[fd.PDF_ZERO] == "PDF_ZERO"
    assert fd.base_step("float64") == 2.0 ** -11
    assert fd.base_step("float32") == 2.0 ** -6
    q = fd.quantise(np.array([[0.0, 0.3, 1.0 - 1e-12]]))
    assert np.all(q > 0) and np.all(q < 1) and np.all(q / fd.GRID == np.round(q / fd.GRID))


@pytest.mark.parametrize("prec", PRECS)
@pytest.mark.parametrize("name", CORRECT)
def test_correct_samplers_verified(name, prec):
    make, n, m, pn, pr = CORRECT[name]
    res, out = run(make(PRECS[prec]), n, m, prec=prec, p_names=pn, p_range=pr)
    c = res.counts()
    assert c["FAIL"] == 0 and c["NONFINITE"] == 0 and c["PDF_ZERO"] == 0, c
    assert out.status == "VERIFIED", out.message
    assert c["PASS"] >= 0.95 * len(res.status)
    ev = out.evidence
    assert ev["points"] == len(res.status) and ev["seed"] == 1 and ev["precision"] == prec
    assert "tol = 8*est" in ev["tolerance"] and ev["steps"][1] == fd.base_step(prec)
    ok = res.status == fd.PASS
    assert np.all(np.abs(res.residual[ok]) <= res.tol[ok])
    if prec == "float64":   # the tolerance is tight enough to mean something
        assert np.median(res.tol[ok]) < 1e-6
    else:
        assert np.median(res.tol[ok]) < 3e-3
    if name == "concentric_disk":
        assert c["DISCONTINUITY"] > 0 and ev["counts"]["DISCONTINUITY"] == c["DISCONTINUITY"]
        bad = res.u[res.status == fd.DISCONTINUITY]
        a, b = 2 * bad[:, 0] - 1, 2 * bad[:, 1] - 1
        near_diag = np.abs(np.abs(a) - np.abs(b)) < 2 * 4 * fd.base_step(prec)
        near_centre = np.hypot(a, b) < 0.2
        assert np.mean(near_diag | near_centre) > 0.95


@pytest.mark.parametrize("prec", PRECS)
def test_pdf_times_1_01_fails_with_constant_ratio(prec):
    res, out = run(cosine_hemisphere(PRECS[prec], pdf_scale=1.01), 2, 3, prec=prec)
    assert out.status == "FAILED"
    assert res.counts()["FAIL"] > 0.8 * len(res.status)
    cr = out.where["constant_ratio"]
    assert cr is not None and abs(cr["ratio"] - 1.01) < 1e-4


@pytest.mark.parametrize("prec", PRECS)
def test_bug_only_above_alpha_half(prec):
    res, out = run(ggx(PRECS[prec], bug_above=0.5), 2, 3, prec=prec, p_names=("alpha",), p_range=(0.1, 0.9))
    assert out.status == "FAILED"
    w = out.where
    assert w["bbox"]["alpha"][0] > 0.5
    assert w["param_cells"] and all(c["cell"]["alpha"][0] >= 0.5 for c in w["param_cells"])
    failing = res.status == fd.FAIL
    assert np.all(res.params[failing, 0] > 0.5)
    above = res.params[:, 0] > 0.5
    assert failing[above].mean() > 0.8


@pytest.mark.parametrize("prec", PRECS)
def test_bug_in_one_concentric_branch(prec):
    res, out = run(concentric(PRECS[prec], branch_bug=True), 2, 2, prec=prec)
    assert out.status == "FAILED"
    a, b = 2 * res.u[:, 0] - 1, 2 * res.u[:, 1] - 1
    failing = res.status == fd.FAIL
    assert np.all(np.abs(b[failing]) >= np.abs(a[failing]))          # only the buggy wedge
    assert failing[np.abs(b) > np.abs(a) + 0.1].mean() > 0.9
    assert out.where["constant_ratio"] is None
    def abs_range(lo, hi):          # range of |2u - 1| over [lo, hi]
        a, b = abs(2 * lo - 1), abs(2 * hi - 1)
        return (0.0 if lo <= 0.5 <= hi else min(a, b)), max(a, b)

    assert out.where["u_cells"]
    for cell in out.where["u_cells"]:   # no reported cell lies inside the correct |a| > |b| wedges
        amin, _ = abs_range(*cell["cell"]["u1"])
        _, bmax = abs_range(*cell["cell"]["u2"])
        assert not amin >= bmax, cell
    assert res.counts()["DISCONTINUITY"] > 0


@pytest.mark.parametrize("prec", PRECS)
def test_pdf_zero_at_samples(prec):
    pair = with_pdf(cosine_hemisphere(PRECS[prec]), lambda x, P, v: np.where(x[:, 2] < 0.3, 0.0, v))
    res, out = run(pair, 2, 3, prec=prec)
    assert out.status == "FAILED"
    c = res.counts()
    assert c["PDF_ZERO"] > 0 and c["FAIL"] == 0
    zero = res.status == fd.PDF_ZERO
    assert np.all(res.x[zero, 2] < 0.3) and np.all(res.u[zero, 0] > 0.9)
    assert out.where["bbox"]["u1"][0] >= 0.9 and out.evidence["counts"]["PDF_ZERO"] == c["PDF_ZERO"]


def _reflected_ramp(dt, extra=0.0):
    """x = 1 - u with input density p_in(u) = 8·Max(0, u - 1/2) (0 on half the cube) and pdf
    4·Max(0, 1 - 2x), plus ``extra`` for x > 1/2 (``extra`` > 0: mass where the input has none)."""
    def sample(u, P):
        return (dt(1) - _c(u[:, :1], dt)).astype(np.float64)
    def pdf(x, P):
        x0 = _c(x[:, 0], dt)
        return (dt(4) * np.maximum(dt(0), dt(1) - dt(2) * x0) + np.where(x0 > dt(0.5), dt(extra), dt(0))).astype(np.float64)
    def p_in(u, P):
        return 8 * np.maximum(0.0, u[:, 0] - 0.5)
    return sample, pdf, p_in


@pytest.mark.parametrize("prec", PRECS)
@pytest.mark.parametrize("extra", [0.0, 1e-30, 1.0])
def test_vanishing_input_density(prec, extra):
    """Where p_in = 0 and the left side is 0 within tol (a pdf of 0, or of 1e-30) the residual
    form holds: NO_MASS, not PDF_ZERO (the correct pair was FAILED at every such point) nor
    UNRESOLVED, and not in the 90 % PASS count.  With pdf = 1 there (mass the sampler never
    puts) the points FAIL instead of staying UNRESOLVED."""
    sf, pf, pin = _reflected_ramp(PRECS[prec], extra)
    u = qmc.Sobol(1, scramble=True, seed=1).random(2 ** 12)
    res = fd.fd_identity(sf, pf, u, np.zeros((len(u), 0)), m=1, precision=prec, p_in_fn=pin)
    out = fd.summarise(res, u_names=["u1"])
    c, empty = res.counts(), u[:, 0] < 0.5 - 4 * fd.base_step(prec)
    if extra < 1.0:
        assert out.status == "VERIFIED", out.message
        assert np.all(res.status[empty] == fd.NO_MASS) and c["PDF_ZERO"] == c["FAIL"] == 0
        assert f"{c['NO_MASS']} where p_in = 0 and |det J|·w·pdf = 0" in out.message
    else:
        assert out.status == "FAILED"
        assert np.all(res.status[empty] == fd.FAIL) and c["NO_MASS"] == 0
        assert out.where["bbox"]["u1"][1] <= 0.5 + 4 * fd.base_step(prec)


@pytest.mark.parametrize("prec", PRECS)
def test_nan_in_boundary_region(prec):
    pair = with_sample(cosine_hemisphere(PRECS[prec]), lambda u, P, x: np.where(u[:, :1] > 0.99, np.nan, x))
    res, out = run(pair, 2, 3, prec=prec)
    assert out.status == "FAILED"
    c = res.counts()
    assert c["NONFINITE"] > 0 and c["FAIL"] == 0
    nonfin = res.status == fd.NONFINITE
    assert np.all(res.u[nonfin, 0] > 0.99 - 2 * fd.base_step(prec) / fd.REFINE)
    assert np.all(nonfin[res.u[:, 0] > 0.99])
    lo, hi = out.where["bbox"]["u1"]
    assert lo <= 0.9901 and hi > 0.995


@pytest.mark.parametrize("prec", PRECS)
def test_two_to_one_map_ratio_two(prec):
    res, out = run(hemisphere_two_to_one(PRECS[prec]), 2, 3, prec=prec)
    assert out.status == "FAILED"
    cr = out.where["constant_ratio"]
    assert cr is not None and abs(cr["ratio"] - 2) < 1e-4 and cr["named"] == "2"
    assert "constant ratio 2" in out.message


@pytest.mark.parametrize("prec", PRECS)
def test_area_vs_solid_angle_confusion(prec):
    # pdf per unit disk area (1/pi) returned where a per-steradian pdf (z/pi) is due
    pair = with_pdf(cosine_hemisphere(PRECS[prec]), lambda x, P, v: np.full(len(x), 1 / np.pi))
    res, out = run(pair, 2, 3, prec=prec)
    assert out.status == "FAILED"
    ok = (res.status == fd.FAIL) | (res.status == fd.PASS)
    z = res.x[ok, 2]
    assert np.allclose(res.ratio[ok], 1 / z, rtol=1e-2)                # ratio = 1/cos(theta)
    assert out.where["constant_ratio"] is None


def test_density_measure_and_input_pdf():
    # (theta, phi) outputs with measure density sin(theta): uniform sphere
    def sample(u, P):
        return np.stack([np.arccos(1 - 2 * u[:, 0]), 2 * np.pi * u[:, 1]], 1)

    def weight(x, P):
        return np.sin(x[:, 0])

    u = qmc.Sobol(2, scramble=True, seed=3).random(2 ** 12)
    for scale, want in ((1.0, "VERIFIED"), (1.01, "FAILED")):
        res = fd.fd_identity(sample, lambda x, P: np.full(len(x), scale / (4 * np.pi)), u, np.zeros((len(u), 0)),
                             m=2, weight_fn=weight, measure="density")
        assert fd.summarise(res, u_names=["u1", "u2"]).status == want
    # p_in(u) = 2 u1 on the unit square with T = identity and pdf 2 x
    res = fd.fd_identity(lambda u, P: u, lambda x, P: 2 * x[:, 0], u, np.zeros((len(u), 0)), m=2,
                         p_in_fn=lambda uu, P: 2 * uu[:, 0])
    assert fd.summarise(res, u_names=["u1", "u2"]).status == "VERIFIED"
    with pytest.raises(ValueError):
        fd.fd_identity(sample, weight, u, np.zeros((len(u), 0)), m=2, measure="density")


def test_deterministic():
    a, _ = run(ggx(np.float32), 2, 3, prec="float32", p_names=("alpha",), p_range=(0.05, 1.0), N=1024)
    b, _ = run(ggx(np.float32), 2, 3, prec="float32", p_names=("alpha",), p_range=(0.05, 1.0), N=1024)
    assert np.array_equal(a.status, b.status) and np.array_equal(a.tol, b.tol)


# ----------------------------------------------------------------------------- generated modules

@pytest.fixture(scope="module")
def generated():
    """The committed generated/numpy modules of specs/ and specs/broken/ (test_codegen's
    test_repo_generated_in_sync and ``isval gen --check`` prove they are what the specs
    generate, so they are not generated a second time here)."""
    from isval_sym.mixture_prove import is_mixture_path
    out = os.path.join(ROOT, "generated")
    paths = sorted(glob.glob(os.path.join(out, "numpy", "*.py")) +
                   glob.glob(os.path.join(out, "numpy", "broken", "*.py")))
    mods = {}
    for p in paths:
        rel = os.path.relpath(p, out).replace(os.sep, "/")
        sub = "broken" if "/broken/" in rel else ""
        name = os.path.splitext(os.path.basename(p))[0]
        spec_path = os.path.join(ROOT, "specs", sub, name + ".yaml")
        if not os.path.isfile(spec_path) or is_mixture_path(spec_path):
            continue   # multi-lobe specs' whole samplers and branches: tests/test_mixture.py
        ms = importlib.util.spec_from_file_location(f"isval_gen_{sub}_{name}", p)
        mod = importlib.util.module_from_spec(ms)
        ms.loader.exec_module(mod)
        mods[(sub, name)] = (load_spec(spec_path), mod)
    return mods


def _fns(mod, prec):
    if prec == "float64":
        return mod.sample, mod.pdf

    def f32(a):
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    return (lambda u, P: f32(mod.sample(f32(u), f32(P)))), (lambda x, P: f32(mod.pdf(f32(x), f32(P))))


@pytest.mark.parametrize("prec", PRECS)
def test_generated_modules(generated, prec):
    correct = [(k, v) for k, v in generated.items() if k[0] == ""]
    broken = [(k, v) for k, v in generated.items()
              if k[0] == "broken" and v[0].expect is not None and v[0].expect.check == "identity"]
    assert len(correct) >= 10 and len(broken) >= 5
    for (sub, name), (spec, mod) in correct + broken:
        out = fd.check_fd(spec, *_fns(mod, prec), precision=prec, points=2 ** 11, seed=0)
        want = "FAILED" if sub == "broken" else "VERIFIED"
        assert out.status == want, (name, prec, out.message)
        assert out.evidence["generator"] == fd.GENERATOR and out.evidence["seed"] == 0
        if sub == "broken" and spec.expect.ratio is not None:
            cr = out.where["constant_ratio"]
            assert cr is not None and abs(cr["ratio"] - spec.expect.ratio) < 1e-3 * spec.expect.ratio, name


# ----------------------------------------------------------------------------- two-stage scheme

STAGE1_CASES = {
    "cosine_hemisphere": (lambda dt: cosine_hemisphere(dt), 2, 3),
    "concentric_disk": (lambda dt: concentric(dt), 2, 2),
    "pdf_times_1_01": (lambda dt: cosine_hemisphere(dt, pdf_scale=1.01), 2, 3),
    "pdf_times_1_0001": (lambda dt: cosine_hemisphere(dt, pdf_scale=1.0001), 2, 3),
    "concentric_branch_bug": (lambda dt: concentric(dt, branch_bug=True), 2, 2),
    "area_not_solid_angle": (lambda dt: with_pdf(cosine_hemisphere(dt), lambda x, P, v: np.full(len(x), 1 / np.pi)),
                             2, 3),
    "nan_near_u1_1": (lambda dt: with_sample(cosine_hemisphere(dt),
                                             lambda u, P, x: np.where(u[:, :1] > 0.99, np.nan, x)), 2, 3),
    "pdf_zero": (lambda dt: with_pdf(cosine_hemisphere(dt), lambda x, P, v: np.where(x[:, 2] < 0.3, 0.0, v)), 2, 3),
    "truncated_exponential": (lambda dt: trunc_exp(dt), 1, 1),
}


@pytest.mark.parametrize("prec", PRECS)
@pytest.mark.parametrize("case", STAGE1_CASES)
def test_stage1_shortcut_against_full_stencil(case, prec):
    """A stage-1 PASS is never a FAIL/PDF_ZERO of the full method; every other point gets
    the full method's class and tolerance; verdicts and FAIL/PDF_ZERO counts agree."""
    make, n, m = STAGE1_CASES[case]
    sf, pf = make(PRECS[prec])
    u = qmc.Sobol(n, scramble=True, seed=5).random(2 ** 12)
    P = np.zeros((len(u), 0))
    kw = dict(m=m, precision=prec, measure="surface" if m > n else "lebesgue")
    lazy = fd.fd_identity(sf, pf, u, P, **kw)
    full = fd.fd_identity(sf, pf, u, P, stage1=False, **kw)
    cheap = lazy.stage1
    assert full.stage1 is not None and not full.stage1.any()
    assert lazy.evidence["cheap_pass"] == int(cheap.sum())
    assert np.all(lazy.status[cheap] == fd.PASS)
    assert np.all(np.abs(lazy.residual[cheap]) <= lazy.tol[cheap])
    assert not np.any(np.isin(full.status[cheap], (fd.FAIL, fd.PDF_ZERO)))
    assert np.array_equal(lazy.status[~cheap], full.status[~cheap])
    assert np.array_equal(lazy.tol[~cheap], full.tol[~cheap], equal_nan=True)
    same_level = cheap & (full.status == fd.PASS) & (full.jac == lazy.jac)   # full PASS at t = h
    assert np.all(lazy.tol[same_level] <= full.tol[same_level])
    lc, fc = lazy.counts(), full.counts()
    assert lc["FAIL"] == fc["FAIL"] and lc["PDF_ZERO"] == fc["PDF_ZERO"] and lc["NONFINITE"] <= fc["NONFINITE"]
    names = [f"u{i + 1}" for i in range(n)]
    assert fd.summarise(lazy, u_names=names).status == fd.summarise(full, u_names=names).status
    if case in ("cosine_hemisphere", "concentric_disk", "truncated_exponential"):
        assert cheap.mean() > (0.9 if prec == "float64" else 0.5)       # the shortcut is taken
        assert np.all(lazy.tol[cheap] <= fd.STAGE1_REL * np.abs(lazy.p_in[cheap]))
    if case in ("pdf_times_1_01", "area_not_solid_angle"):
        assert lc["FAIL"] > 0.5 * len(u)


def test_stage1_costs_1_plus_4n_calls_on_central_axes():
    """A point passed by stage 1 costs T(u) and T(u ± t/2 e_k), T(u ± t e_k): 1 + 4n rows."""
    sf, pf = cosine_hemisphere(np.float64)
    rows = []

    def counted(u, P):
        rows.append(len(u))
        return sf(u, P)

    u = 0.1 + 0.8 * qmc.Sobol(2, scramble=True, seed=2).random(256)     # every axis central
    res = fd.fd_identity(counted, pf, u, np.zeros((len(u), 0)), m=3, measure="surface")
    assert res.stage1.all() and res.evidence["refined"] == 0
    assert sum(rows) == 9 * len(u)


def test_stage1_sees_a_kink_at_a_third_of_the_step():
    """A kink at distance t/3 leaves δ⁴ = 0 (the 5-point stencil's blind spot); the levels test
    ||D(t) − D(t/2)|| <= 0.05·||A|| + ν must send such points to the full method.  The
    concentric disk's diagonal kink keeps jac exact there, so |r| <= tol_1 would pass them."""
    h = fd.base_step("float64")
    d = round(h / 3 / fd.GRID) * fd.GRID
    a = np.concatenate([np.linspace(0.05, 0.45, 16), np.linspace(0.55, 0.95, 16)])
    u = np.concatenate([np.stack([a, 1 - a - d], 1), np.stack([a, 1 - a + d], 1)])  # u1 + u2 = 1 ± t/3
    sf, pf = concentric(np.float64)
    res = fd.fd_identity(sf, pf, u, np.zeros((len(u), 0)), m=2)
    assert not res.stage1.any()          # without the levels test stage 1 passes all 64
    assert np.all(res.status == fd.DISCONTINUITY)


def test_full_method_trunc_includes_stage1_term():
    """tol_1 <= tol: on points the full method passes at t = h, the full tol bounds the
    stage-1 tol (the full truncation max contains |jac_A − jac_E+|)."""
    sf, pf = ggx(np.float64)
    X = qmc.Sobol(3, scramble=True, seed=4).random(2048)
    u, P = X[:, :2], 0.05 + 0.95 * X[:, 2:]
    lazy = fd.fd_identity(sf, pf, u, P, m=3, measure="surface")
    full = fd.fd_identity(sf, pf, u, P, m=3, measure="surface", stage1=False)
    same = lazy.stage1 & (full.status == fd.PASS) & (full.jac == lazy.jac)
    assert same.mean() > 0.9
    assert np.all(lazy.tol[same] <= full.tol[same])
