"""Global coverage: does the sampler put the claimed mass everywhere on the support?

The local identity ``sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u)`` and ``∫ pdf dμ = 1`` both
hold for a k-to-1 fold (a sign error in one quadrant, ``z = |1 - 2u|``, ``atan`` for
``atan2``): the image is covered k times and the rest of the support never.  This
check compares, for a family of test functions g, the two sides of

    E_u[p_in(u) g(T(u))]  =  ∫_support g(x) pdf(x) dμ(x)        (true iff T covers as claimed)

for g = the indicators of the regions of ``regions.family`` (intervals of each unit
coordinate of the domain, rectangles of two, the coarse cells), the indicator of
"outside the support" (pdf side exactly 0), and the moments s_i, s_i s_j of the scaled
outputs (s_i = x_i / max(|lo_i|, |hi_i|) on bounded axes, x_i / (1 + |x_i|) on infinite
ones, so |g| <= 1).

**Sample side, exact bounds.**  u are N jittered points (``qmc.stratified``): one
independent uniform point per box of a grid of N congruent boxes.  With weights
w = p_in(u) <= B (B = 1 for uniform inputs) the terms Y_i = w_i g(T(u_i)) / B are
independent, in [0, 1] for an indicator and in [-1, 1] for a moment, and under the
hypothesis "T is correct" their sum has mean N·μ/B, μ = ∫ g pdf dμ, and variance at most
N·(E_pdf[g²]/B - μ²/B²) (stratification never adds variance; Y² <= w g²/B).  So, with
p̂ = ΣY/N:

- indicator rows (Chernoff-Hoeffding, independent [0, 1] terms):
  P(p̂ >= a) <= exp(-N·KL(a ‖ μ/B)) for a > μ/B, and the mirror bound below;
- moment rows (Bernstein, |Y - EY| <= 2): P(|ΣY - Nμ/B| >= t) <= exp(-t² / (2(V + 2t/3)))
  per tail, V the variance bound;
- the outside row: any sample outside the support fails (its pdf side is 0).

A row fails when a bound is below δ = ``ALPHA`` / (2·rows): by Bonferroni, a correct
sampler fails the check at one param vector with probability at most ``ALPHA`` (given
the pdf side below).  These bounds assume nothing about T, need no variance estimate
and no replicates; a fold of mass m that is one of the regions is caught once
(1 - m)^N < δ, e.g. from N ≈ 36 on when half the sphere is never hit.

**Pdf side, randomised QMC.**  μ (and E_pdf[g²]) come from ``PDF_REPLICATES`` i.i.d.
scrambled Sobol quadratures of the support (``domains.support_replicates``, pdf
evaluations only, no sample evaluations).  Each is used as an interval: mean ±
(z·se + FLOOR), z the Student-t quantile at the same tail δ, each replicate variance
floored at gran²/4 (``lattice_floor``; gran = the largest contribution one support
point can make to the row, or the largest pdf(T(u)) the sampler reached in the region
times the largest support weight there: a sharp peak no support point hit still counts
as one point's worth).  The bounds above are taken at the worst end of the interval.
This interval is the one approximate ingredient (Student-t on 32 replicates); it only
widens with more doubt, so it costs power, never soundness beyond its own tail.
``FLOOR`` (1e-9) absorbs summation round-off on rows whose two sides are exact.

Over-covered regions (sample side above the pdf side; the ratio is ≈ k for a k-to-1
fold) are mapped back to the u points that land in them (``localise``), and
``find_fold_pairs`` exhibits u ≠ u' with T(u) = T(u').
"""
from __future__ import annotations

import functools
import math
import time
from typing import Any, Callable, Optional, Sequence

import numpy as np
from scipy import special
from scipy.spatial import cKDTree

from . import domains, qmc, regions
from .compiled import compiled, param_cols
from .localise import localise, rounded
from .model import CheckResult, Spec
from .results import CheckName, Status

SampleFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]

FLOOR = 1e-9
ALPHA = 1e-7
PDF_REPLICATES = 32
PDF_POINTS = 256
METHOD = "exact stratified region test"


# ----------------------------------------------------------------------------- spec functions



# ----------------------------------------------------------------------------- test family

@functools.lru_cache(maxsize=64)
def _moment_scale_fn(spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
    """``theta -> scales`` (m,) with |x_i| <= scale_i on the domain (``Domain.moment_scale``;
    0 for an infinite axis, then squashed by x/(1+|x|)); so every moment has |g| <= 1."""
    return domains.of(spec).moment_scale(spec)


def _moment_names(spec: Spec) -> list[str]:
    names = [f"E[{o.name}]" for o in spec.outputs]
    m = spec.m
    names += [f"E[{spec.outputs[i].name}*{spec.outputs[j].name}]" for i in range(m) for j in range(i, m)]
    return names


def _moments(x: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """(K, m + m(m+1)/2): s_i and s_i s_j (i <= j) of the scaled outputs, |.| <= 1."""
    with np.errstate(all="ignore"):
        s = np.where(scales > 0, x / np.where(scales > 0, scales, 1.0), x / (1.0 + np.abs(x)))
    s = np.where(np.isfinite(s), s, 0.0)
    i, j = np.triu_indices(x.shape[1])                # (0,0), (0,1), ..., (1,1), ... as _moment_names
    return np.hstack([s, s[:, i] * s[:, j]])


# ----------------------------------------------------------------------------- fold pairs

def _refine(spec: Spec, sample_fn: SampleFn, theta: np.ndarray, u0: np.ndarray, target: np.ndarray,
            margin: float, iters: int = 25, h: float = 1e-6) -> np.ndarray:
    """Gauss-Newton on u (K, n) to minimise |T(u) - target| (central-difference Jacobian,
    steps <= 0.05); a row stops once |T(u) - target| <= 1e-10·max(1, |target|), far below
    the 1e-5 that ``find_fold_pairs`` accepts, so converged rows cost no more evaluations."""
    u = u0.copy()
    K, n = u.shape
    P = param_cols(spec, theta, K).copy()
    tol = 1e-10 * np.maximum(1.0, np.max(np.abs(target), axis=1))
    active = np.ones(K, dtype=bool)
    for _ in range(iters):
        rows = np.flatnonzero(active)
        ua, Pa = u[rows], P[rows]
        x = np.asarray(sample_fn(ua, Pa), dtype=float).reshape(len(rows), -1)
        r = target[rows] - x
        done = np.all(np.isfinite(r), axis=1) & (np.sqrt(np.sum(r * r, axis=1)) <= tol[rows])
        active[rows[done]] = False
        keep = ~done
        rows, ua, Pa, r = rows[keep], ua[keep], Pa[keep], r[keep]
        if not len(rows):
            break
        cols = []
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            up = np.clip(ua + e, 0.0, 1.0)
            um = np.clip(ua - e, 0.0, 1.0)
            dx = np.asarray(sample_fn(up, Pa), dtype=float) - np.asarray(sample_fn(um, Pa), dtype=float)
            cols.append(dx.reshape(len(rows), -1) / (up[:, j] - um[:, j])[:, None])
        J = np.stack(cols, axis=2)                                    # (K', m, n)
        step = np.zeros_like(ua)
        for i in range(len(rows)):
            if np.all(np.isfinite(J[i])) and np.all(np.isfinite(r[i])):
                step[i] = np.linalg.lstsq(J[i], r[i], rcond=None)[0]
        big = np.max(np.abs(step), axis=1, keepdims=True)
        step = np.where(big > 0.05, step * (0.05 / np.maximum(big, 1e-300)), step)
        u[rows] = np.clip(ua + step, margin, 1.0 - margin)
    return u


def find_fold_pairs(spec: Spec, over_cells: Sequence[int], *, sample_fn: Optional[SampleFn] = None,
                    params: Optional[np.ndarray] = None, points: int = 4096, seed: int = 0,
                    cells_per_axis: int = 4, u: Optional[np.ndarray] = None,
                    x: Optional[np.ndarray] = None, min_separation: float = 0.1,
                    max_pairs: int = 3, mask: Optional[np.ndarray] = None) -> list[dict[str, Any]]:
    """Injectivity counter-examples: u ≠ u' (sup-distance >= ``min_separation``) with T(u) = T(u').

    Candidates are nearest neighbours in x (``cKDTree``) among the points ``u`` (default:
    ``points`` scrambled Sobol points, ``seed``) whose T(u) lies in ``over_cells`` (or, if
    given, the points selected by ``mask`` (N,) instead); u' is
    then refined by Gauss-Newton towards T(u) inside [1e-3, 1 - 1e-3]^n (so wrap-around
    seams at the edge of the unit square are not reported), and a pair is kept only if
    |T(u) - T(u')| <= 1e-5 · max(1, |T(u)|).  Returns dicts
    ``{"u": {...}, "u_prime": {...}, "x": [...], "distance": d}``, closest first.
    """
    sample_fn = sample_fn or compiled(spec).T
    theta = (qmc.param_grid(spec, 1, seed)[0] if params is None
             else np.asarray(params, dtype=float).reshape(len(spec.params)))
    if u is None:
        u = qmc.sobol(spec.n, points, seed)
        x = None
    u = np.asarray(u, dtype=float)
    if x is None:
        x = np.asarray(sample_fn(u, param_cols(spec, theta, len(u)).copy()), dtype=float)
    x = np.asarray(x, dtype=float).reshape(len(u), -1)
    cell = domains.cell_of(spec, np.where(np.isfinite(x), x, np.nan), theta, cells_per_axis)
    margin = 1e-3
    chosen = np.isin(cell, np.asarray(list(over_cells), dtype=int)) if mask is None else np.asarray(mask, bool)
    sel = chosen & np.all(np.isfinite(x), axis=1)
    sel &= np.all((u > margin) & (u < 1 - margin), axis=1)
    idx = np.flatnonzero(sel)
    if len(idx) < 2:
        return []
    if len(idx) > 4096:
        idx = idx[np.linspace(0, len(idx) - 1, 4096).astype(int)]
    tree = cKDTree(x[idx])
    kq = min(16, len(idx))
    dist, nb = tree.query(x[idx], k=kq)
    cand = []
    for a in range(len(idx)):
        for d, b in zip(np.atleast_1d(dist[a]), np.atleast_1d(nb[a])):
            if b <= a:
                continue
            if np.max(np.abs(u[idx[a]] - u[idx[b]])) >= min_separation:
                cand.append((float(d), idx[a], idx[b]))
                break
    cand.sort()
    cand = cand[: 8 * max_pairs]
    if not cand:
        return []
    ia = np.array([c[1] for c in cand])
    ib = np.array([c[2] for c in cand])
    ub = _refine(spec, sample_fn, theta, u[ib], x[ia], margin)
    xb = np.asarray(sample_fn(ub, param_cols(spec, theta, len(ub)).copy()), dtype=float).reshape(len(ub), -1)
    names = [s.name for s in spec.inputs]
    out, seen = [], []
    for j in range(len(cand)):
        d = float(np.linalg.norm(xb[j] - x[ia[j]]))
        scale = max(1.0, float(np.max(np.abs(x[ia[j]]))))
        sep = float(np.max(np.abs(u[ia[j]] - ub[j])))
        if not (np.isfinite(d) and d <= 1e-5 * scale and sep >= min_separation):
            continue
        if any(np.max(np.abs(u[ia[j]] - s)) < 0.02 for s in seen):
            continue
        seen.append(u[ia[j]])
        out.append({"u": {nm: rounded(v, 6) for nm, v in zip(names, u[ia[j]])},
                    "u_prime": {nm: rounded(v, 6) for nm, v in zip(names, ub[j])},
                    "x": [rounded(v, 6) for v in x[ia[j]]],
                    "distance": rounded(d, 3)})
    out.sort(key=lambda c: c["distance"])
    return out[:max_pairs]


def _pair_text(pair: dict[str, Any]) -> str:
    u = ", ".join(f"{v:.4g}" for v in pair["u"].values())
    v = ", ".join(f"{w:.4g}" for w in pair["u_prime"].values())
    x = ", ".join(f"{w:.4g}" for w in pair["x"])
    return f"u=({u}) and u=({v}) both map to x=({x})"


# ----------------------------------------------------------------------------- the check

# ----------------------------------------------------------------------------- exact tail bounds

def kl_bernoulli(a: np.ndarray, p: np.ndarray) -> np.ndarray:
    """KL(a ‖ p) = a ln(a/p) + (1-a) ln((1-a)/(1-p)) for a, p in [0, 1] (inf where undefined)."""
    a = np.clip(np.asarray(a, dtype=float), 0.0, 1.0)
    p = np.clip(np.asarray(p, dtype=float), 0.0, 1.0)
    with np.errstate(all="ignore"):
        out = special.xlogy(a, a) - special.xlogy(a, p) + special.xlogy(1 - a, 1 - a) - special.xlogy(1 - a, 1 - p)
    return np.where(np.isnan(out), np.inf, out)


def chernoff_log_p(phat: np.ndarray, lo: np.ndarray, hi: np.ndarray, N: int) -> np.ndarray:
    """ln of the Chernoff-Hoeffding bound on the tail that p̂ (the mean of N independent
    [0, 1] terms) lies in, when their mean is anywhere in [lo, hi]: -N·KL(p̂ ‖ hi) above hi,
    -N·KL(p̂ ‖ lo) below lo, 0 inside."""
    lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
    up = np.where(phat > hi, -N * kl_bernoulli(phat, hi), 0.0)
    down = np.where(phat < lo, -N * kl_bernoulli(phat, lo), 0.0)
    return np.minimum(up, down)


def bernstein_log_p(shat: np.ndarray, lo: np.ndarray, hi: np.ndarray, var: np.ndarray, N: int,
                    b: float = 2.0) -> np.ndarray:
    """ln of Bernstein's bound exp(-t² / (2(V + b t/3))) on one tail of a sum of N independent
    terms with |term - mean| <= b and total variance <= V = N·var, its mean N·μ for some μ in
    [lo, hi], at distance t = N·dist(ŝ, [lo, hi])."""
    t = N * np.maximum(0.0, np.maximum(shat - hi, lo - shat))
    V = N * np.maximum(var, 0.0)
    with np.errstate(all="ignore"):
        out = -t * t / (2.0 * (V + b * t / 3.0))
    return np.where(t > 0, out, 0.0)


# ----------------------------------------------------------------------------- the two sides

def _input_weight_bound(spec: Spec, p_in, theta: np.ndarray, w: np.ndarray) -> float:
    """B >= p_in: 1 for uniform inputs, else 1.25 × the largest p_in at 4096 Sobol points and
    at the sample points (an assumption the evidence states)."""
    if p_in is None:
        return 1.0
    probe = np.asarray(p_in(qmc.sobol(spec.n, 4096, 0), theta), dtype=float)
    big = max(float(np.nanmax(probe, initial=0.0)), float(np.nanmax(w, initial=0.0)))
    return 1.25 * big if big > 0 else 1.0


def _sample_side(spec: Spec, sample_fn: SampleFn, theta: np.ndarray, N: int, seed: int, k: int,
                 scales: np.ndarray, p_in, band: float = 0.0) -> dict[str, Any]:
    """N jittered u, T(u), unit coordinates, cells, and the weighted terms Y = w/B.
    ``band`` > 0: a sample within that relative margin of a ``where`` boundary is inside
    (the round-off of a lower-precision implementation; its sanity check judges membership)."""
    u = qmc.stratified(spec.n, N, seed)
    raw = np.asarray(sample_fn(u, param_cols(spec, theta, N).copy()))
    x = raw.astype(float).reshape(N, spec.m)
    w = np.ones(N) if p_in is None else np.asarray(p_in(u, theta), dtype=float).reshape(N)
    B = _input_weight_bound(spec, p_in, theta, w)
    finite = np.all(np.isfinite(x), axis=1)
    xc = np.where(finite[:, None], x, np.nan)
    cell = domains.cell_of(spec, xc, theta, k)
    inside_where = domains.where_mask(spec, xc, theta)
    if band > 0:
        inside_where |= finite & (domains.margin(spec, np.where(finite[:, None], xc, 0.0),
                                                 np.broadcast_to(theta, (N, len(theta))), band) >= -band)
    inside = finite & (cell >= 0) & inside_where
    t, axes, d = domains.unit_coords(spec, xc, theta, cell)
    t = np.where(inside[:, None], t, np.nan)
    cell = np.where(inside, cell, -1)
    mom = _moments(np.where(inside[:, None], xc, 0.0), scales) * inside[:, None]
    Y = np.where(np.isfinite(w), w, 0.0) / B
    return {"u": u, "x": x, "t": t, "cell": cell, "inside": inside, "axes": axes, "d": d,
            "Y": Y, "B": B, "mom": mom, "outside": w > 0, "dtypes": {str(raw.dtype)}}


def lattice_floor(gran: np.ndarray) -> np.ndarray:
    """Variance floor gran²/4 for one replicate's estimate whose points contribute <= gran each.

    A randomised-QMC estimate of a region's mass often takes one value, or two adjacent
    ones, in almost every replicate, so identical replicates say nothing about its spread;
    an estimate confined to two values gran apart has variance f(1-f)·gran² <= gran²/4
    whatever its mean.
    """
    g = np.asarray(gran, dtype=float)
    return np.where(np.isfinite(g), g * g / 4.0, np.inf)


def _band(reps: np.ndarray, gran: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean and half-width z·se + FLOOR of replicate estimates (R, q), variances floored."""
    R = reps.shape[0]
    var = np.maximum(reps.var(axis=0, ddof=1), lattice_floor(gran))
    se = np.sqrt(var / R)
    return reps.mean(axis=0), z * se + FLOOR


def _pdf_side(spec: Spec, pdf_fn: PdfFn, theta: np.ndarray, fam: regions.Family, sup: domains.SupportSample,
              R: int, scales: np.ndarray, S: dict[str, Any], z: float) -> dict[str, Any]:
    """Bands for ∫_A pdf dμ (every region A), ∫ g pdf dμ and ∫ g² pdf dμ (every moment g).

    One pdf_fn call covers the support points and the sample side's points (whose pdf
    values give each region's peak for the granularity floor, see the module doc).
    """
    N = len(sup.x) // R
    rep = np.repeat(np.arange(R), N)
    ok = sup.inside & (sup.cell >= 0)
    sok = S["cell"] >= 0
    xs = np.vstack([sup.x, S["x"][sok]])
    pdf_all = np.asarray(pdf_fn(xs, param_cols(spec, theta, len(xs)).copy()),
                         dtype=float).reshape(len(xs))
    pdf, spdf = pdf_all[: R * N], pdf_all[R * N:]
    nonfinite = int((ok & ~np.isfinite(pdf)).sum())
    c = np.where(ok & np.isfinite(pdf), sup.weight * pdf, 0.0)              # 0 off the support
    t_dom, _, _ = domains.unit_coords(spec, sup.x, theta, sup.cell)
    dom = regions.bin_points(fam, t_dom, sup.cell)
    masses = regions.sums(fam, dom, c, rep, R)                                 # (R, M)
    speak = np.zeros(len(S["x"]))                    # pdf(T(u)) at the sample points on the support
    speak[sok] = spdf
    peak = regions.maxima(fam, S["binned"], speak)
    wmax = regions.maxima(fam, dom, np.where(np.isfinite(sup.weight), sup.weight, 0.0))
    gran = np.maximum(regions.maxima(fam, dom, c), peak * wmax)
    g = _moments(np.where(ok[:, None], sup.x, 0.0), scales)
    mom = (c[:, None] * g).reshape(R, N, -1).sum(axis=1)
    mom2 = (c[:, None] * g * g).reshape(R, N, -1).sum(axis=1)
    gran_m = np.full(g.shape[1], float(np.max(gran, initial=0.0)))
    m_mean, m_half = _band(masses, gran, z)
    g_mean, g_half = _band(mom, gran_m, z)
    g2_mean, g2_half = _band(mom2, gran_m, z)
    return {"mass": m_mean, "mass_half": m_half, "mom": g_mean, "mom_half": g_half,
            "mom2_hi": g2_mean + g2_half, "pdf_nonfinite": nonfinite}


# ----------------------------------------------------------------------------- the check

def _test_param_vector(spec: Spec, sample_fn: SampleFn, pdf_fn: PdfFn, theta: np.ndarray, *,
                       u_seed: int, support_seed: int, N: int, k: int, alpha: float, p_in,
                       scale_fn: Callable[[np.ndarray], np.ndarray], band: float = 0.0) -> dict[str, Any]:
    """Both sides at one param vector and every row's tail bound (module doc)."""
    scales = scale_fn(theta)
    S = _sample_side(spec, sample_fn, theta, N, u_seed, k, scales, p_in, band)
    sup = domains.support_replicates(spec, theta, PDF_POINTS, support_seed, PDF_REPLICATES, k)
    fam = regions.family(S["axes"], S["d"], tuple(sup.cell_names))
    S["binned"] = regions.bin_points(fam, S["t"], S["cell"])
    q = S["mom"].shape[1]
    rows = fam.size + q
    delta = alpha / (2.0 * rows)                       # per tail; the outside row is exact
    z = float(-special.stdtrit(PDF_REPLICATES - 1, delta))
    Pd = _pdf_side(spec, pdf_fn, theta, fam, sup, PDF_REPLICATES, scales, S, z)
    B = S["B"]
    phat = regions.sums(fam, S["binned"], S["Y"])[0] / N
    lo, hi = (Pd["mass"] - Pd["mass_half"]) / B, (Pd["mass"] + Pd["mass_half"]) / B
    log_p_reg = chernoff_log_p(phat, lo, hi, N)
    shat = (S["Y"][:, None] * S["mom"]).sum(axis=0) / N
    mlo, mhi = (Pd["mom"] - Pd["mom_half"]) / B, (Pd["mom"] + Pd["mom_half"]) / B
    min_sq = np.where((mlo <= 0) & (mhi >= 0), 0.0, np.minimum(mlo * mlo, mhi * mhi))
    var = Pd["mom2_hi"] / B - min_sq
    log_p_mom = bernstein_log_p(shat, mlo, mhi, var, N)
    n_out = int((~S["inside"] & S["outside"]).sum())
    log_delta = math.log(delta)
    fail_reg = log_p_reg < log_delta
    fail_mom = log_p_mom < log_delta
    return {"theta": theta, "S": S, "fam": fam, "Pd": Pd, "phat": phat * B, "log_p_reg": log_p_reg,
            "shat": shat * B, "log_p_mom": log_p_mom, "fail_reg": fail_reg, "fail_mom": fail_mom,
            "n_out": n_out, "delta": delta, "z_pdf": z, "rows": rows + 1,
            "n_fail": int(fail_reg.sum() + fail_mom.sum() + (n_out > 0)),
            "min_log10_p": float(min(np.min(log_p_reg, initial=0.0), np.min(log_p_mom, initial=0.0))
                                 / math.log(10) if n_out == 0 else -math.inf),
            "pdf_nonfinite": Pd["pdf_nonfinite"]}


def _region_row(res: dict[str, Any], i: int) -> dict[str, Any]:
    fam, Pd = res["fam"], res["Pd"]
    s, p = float(res["phat"][i]), float(Pd["mass"][i])
    return {"cell": fam.cells[i] if fam.cells[i] >= 0 else None, "name": fam.names[i],
            "kind": fam.kinds[i], "sample": rounded(s), "pdf": rounded(p),
            "pdf_band": rounded(float(Pd["mass_half"][i]), 3),
            "ratio": rounded(s / p, 4) if p > FLOOR else (None if s <= FLOOR else math.inf),
            "log10_p": rounded(float(res["log_p_reg"][i]) / math.log(10), 4)}


def _failing(res: dict[str, Any], kind: Optional[str], over: bool) -> list[dict[str, Any]]:
    """Failing region rows (cells if kind == "cell", else the other kinds), the purest first:
    over-covered by decreasing sample/pdf ratio (≈ k where a k-to-1 fold lands), under-covered
    by increasing ratio (0: never hit), then by decreasing pdf mass (the biggest such region)."""
    fam, mass = res["fam"], res["Pd"]["mass"]
    idx = [i for i in np.flatnonzero(res["fail_reg"])
           if (fam.kinds[i] == "cell") == (kind == "cell") and (res["phat"][i] > mass[i]) == over]
    ratio = {i: res["phat"][i] / mass[i] if mass[i] > FLOOR else math.inf for i in idx}
    idx.sort(key=lambda i: ((-1 if over else 1) * round(min(ratio[i], 1e6), 1), -mass[i], i))
    return [_region_row(res, i) for i in idx]


def check_coverage_fns(spec: Spec, sample_fn: SampleFn, pdf_fn: PdfFn, *, points: int = 2 ** 12,
                       seed: int = 0, param_sets: int = 3, cells_per_axis: int = 4,
                       alpha: float = ALPHA, band: float = 0.0) -> CheckResult:
    """Exact stratified region test of ``sample_fn`` against ``pdf_fn`` on ``spec``'s support
    (module doc): ``points`` sample evaluations per param vector (``qmc.param_grid(spec,
    param_sets, seed)``), false-alarm probability at most ``alpha`` per param vector.
    ``band``: the implementation precision's support band (``precision.Tolerance``)."""
    t0 = time.perf_counter()
    N = max(1, int(points))
    k = int(cells_per_axis)
    thetas = qmc.param_grid(spec, param_sets, seed)
    seeds = qmc.replicate_seeds(seed, 2 * len(thetas))
    p_in = compiled(spec).input_pdf
    pnames = [p.name for p in spec.params]
    scale_fn = _moment_scale_fn(spec)
    results = [_test_param_vector(spec, sample_fn, pdf_fn, theta, u_seed=seeds[2 * i],
                                  support_seed=seeds[2 * i + 1], N=N, k=k, alpha=alpha, p_in=p_in,
                                  scale_fn=scale_fn, band=band)
               for i, theta in enumerate(thetas)]
    per_theta = []
    for res in results:
        res["pv"] = {nm: rounded(v, 8) for nm, v in zip(pnames, res["theta"])}
        per_theta.append({"params": res["pv"], "failing_rows": res["n_fail"],
                          "min_log10_p": rounded(res["min_log10_p"], 4)})
    dtypes = set().union(*(res["S"]["dtypes"] for res in results))
    r0 = results[0]
    evidence: dict[str, Any] = {
        "points": N, "generator": ("jittered (qmc.stratified: one independent uniform point per box "
                                   f"of a {'x'.join(map(str, qmc.grid_shape(spec.n, N)))} grid)"),
        "seed": seed,
        "seed_scheme": "qmc.replicate_seeds(seed, 2·K): [2k] -> u points, [2k+1] -> support replicates",
        "alpha": alpha, "rows": r0["rows"], "regions": r0["fam"].size, "cells_per_axis": k,
        "n_cells": r0["fam"].n_cells, "moments": _moment_names(spec), "tail_bound": rounded(r0["delta"], 4),
        "pdf_side": {"generator": "scrambled Sobol (LMS + digital shift, 53 bits), domains.support_replicates",
                     "replicates": PDF_REPLICATES, "points_per_replicate": PDF_POINTS,
                     "z": rounded(r0["z_pdf"], 4), "floor": FLOOR},
        "input_weight_bound": rounded(r0["S"]["B"], 6),
        "param_vectors": [row["params"] for row in per_theta], "per_param": per_theta,
        "precision": "float64" if dtypes <= {"float64"} else ",".join(sorted(dtypes)),
        "pdf_nonfinite_support_points": sum(res["pdf_nonfinite"] for res in results),
        "rule": ("fail if a row's bound < tail_bound = alpha/(2·rows): Chernoff-Hoeffding "
                 "exp(-N·KL(p̂‖m)) for region indicators, Bernstein for moments, taken at the worst "
                 "end of the pdf-side band mean ± (z·se + floor) (32 RQMC replicates, variances "
                 "floored at gran²/4); any sample outside the support fails"),
    }
    if p_in is not None:
        evidence["input_weight_bound_rule"] = ("assumed p_in <= B = 1.25 × the largest p_in at 4096 "
                                               "Sobol points and at the sample points")
    failing = [res for res in results if res["n_fail"]]
    if not failing:
        return CheckResult(check=CheckName.COVERAGE, status=Status.VERIFIED, method=METHOD,
                           message=(f"sample side matches pdf side on {r0['fam'].size} regions, the "
                                    f"outside indicator and {len(evidence['moments'])} moments at "
                                    f"{len(thetas)} param vector(s), N = {N}, false-alarm "
                                    f"probability <= {alpha:g} per param vector"),
                           evidence=evidence, seconds=time.perf_counter() - t0)
    worst = min(failing, key=lambda res: (res["min_log10_p"], -res["n_fail"]))
    where = _where(spec, sample_fn, worst, seed, k)
    evidence["failing_param_vectors"] = [res["pv"] for res in failing]
    return CheckResult(check=CheckName.COVERAGE, status=Status.FAILED, method=METHOD, message=_message(worst, where),
                       evidence=evidence, where=where, seconds=time.perf_counter() - t0)


def _where(spec: Spec, sample_fn: SampleFn, w: dict[str, Any], seed: int, k: int) -> dict[str, Any]:
    """Localisation of the worst param vector's failure: cells, regions, moments, u regions,
    fold pairs."""
    S, fam = w["S"], w["fam"]
    over_cells, under_cells = _failing(w, "cell", True), _failing(w, "cell", False)
    over_reg, under_reg = _failing(w, None, True), _failing(w, None, False)
    where: dict[str, Any] = {}
    u_names = [s.name for s in spec.inputs]
    if over_cells:
        bad = np.isin(S["cell"], [r["cell"] for r in over_cells])
        meaning = "u points whose T(u) lands in an over-covered cell"
    elif over_reg:
        bad = regions.contains(fam, fam.names.index(over_reg[0]["name"]), S["t"], S["cell"])
        meaning = f"u points whose T(u) lands in the over-covered region {over_reg[0]['name']}"
    elif w["n_out"]:
        bad = ~S["inside"] & S["outside"]
        meaning = "u points whose T(u) lands outside the support"
    else:
        bad = None
    if bad is not None:
        where.update(localise(S["u"], bad, u_names=u_names, values={"x": S["x"]}))
        where["u_regions_meaning"] = meaning
    where["params"] = w["pv"]
    where["over_covered"] = over_cells
    where["under_covered"] = under_cells
    where["regions"] = {"over_covered": over_reg[:5], "under_covered": under_reg[:5],
                        "failing": int(len(over_reg) + len(under_reg))}
    if w["n_out"]:
        where["outside"] = {"sample": rounded(float(w["n_out"]) / len(S["u"])), "pdf": 0.0,
                            "count": w["n_out"]}
    names = _moment_names(spec)
    Pd = w["Pd"]
    where["moments"] = [{"name": names[i], "sample": rounded(float(w["shat"][i])),
                         "pdf": rounded(float(Pd["mom"][i])), "pdf_band": rounded(float(Pd["mom_half"][i]), 3),
                         "log10_p": rounded(float(w["log_p_mom"][i]) / math.log(10), 4)}
                        for i in np.flatnonzero(w["fail_mom"])]
    mask = bad if bad is not None and not w["n_out"] else None
    where["fold_pairs"] = find_fold_pairs(spec, [], sample_fn=sample_fn, params=w["theta"], seed=seed,
                                          cells_per_axis=k, u=S["u"], x=S["x"],
                                          mask=mask if mask is not None else S["cell"] >= 0)
    return where


def _message(w: dict[str, Any], where: dict[str, Any]) -> str:
    parts = []
    pv = f" at params {w['pv']}" if w["pv"] else ""
    reg = where["regions"]
    for key, label in (("over_covered", "over-covered"), ("under_covered", "under-covered")):
        rows = where[key] or reg[key]
        if rows:
            parts.append(f"{label}: " + "; ".join(f"{r['name']} (sample/pdf = {r['ratio']})" for r in rows[:3]))
    if "outside" in where:
        parts.append(f"{where['outside']['sample']:.3g} of the samples land outside the support")
    if where["moments"] and not parts:
        parts.append("moments differ: " + ", ".join(r["name"] for r in where["moments"][:3]))
    if where["fold_pairs"]:
        parts.append(_pair_text(where["fold_pairs"][0]))
    return (f"sampler does not cover the support as the pdf claims{pv} (N = {len(w['S']['u'])}, "
            f"bound p <= 10^{w['min_log10_p']:.3g}): " + "; ".join(parts))


def check_coverage(spec: Spec, **kw: Any) -> CheckResult:
    """``check_coverage_fns`` with the spec's own transform and pdf."""
    cs = compiled(spec)
    return check_coverage_fns(spec, cs.T, cs.pdf, **kw)
