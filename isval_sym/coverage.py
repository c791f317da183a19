"""Global coverage: does the sampler put the claimed mass everywhere on the support?

The local identity ``sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u)`` and ``∫ pdf dμ = 1`` both
hold for a k-to-1 fold (a sign error in one quadrant, ``z = |1 - 2u|``, ``atan`` for
``atan2``): the image is covered k times and the rest of the support never.  This
check compares, for a family of test functions g,

    sample side  E_u[g(T(u))] = ∫ g(T(u)) p_in(u) du      (RQMC over u),
    pdf side     ∫_support g(x) pdf(x) dμ(x)               (RQMC over the support,
                                                             ``domain.sample_support``),

for g = the indicators of the coarse equal-measure cells of the support's domain
(``domain.cell_of``), the indicator of "outside the support" (pdf side exactly 0),
and low-order moments s_i, s_i s_j of the scaled outputs (s_i = x_i / max(|lo_i|, |hi_i|)
on bounded axes, x_i / (1 + |x_i|) on infinite ones, so |g| <= 1).

Each side is estimated from ``replicates`` independent scrambles (u side:
``qmc.lms_replicates``, i.i.d. LMS + digital-shift scrambles of one Sobol generator
built at once; support side: ``domain.sample_support`` per replicate seed); all
replicates of a side are evaluated as one batch.  With means
``S, P`` and standard errors ``se_s, se_p`` a row fails when

    |S - P| > z_eff · sqrt(se_s² + se_p²) + FLOOR.

Three things keep a correct sampler from ever failing:

- ``z_eff`` is the Student-t quantile (Welch-Satterthwaite dof of the two replicate
  variances) with the same two-sided tail probability as a normal ``z``: with 8
  replicates the variance estimate has only 7-14 degrees of freedom, and the plain
  normal threshold would fail a correct sampler with probability ~5e-4 per row.
- Each replicate variance is floored at gran²/4 (``lattice_floor``), gran the largest
  contribution one point can make to the row: scrambled Sobol counts in a cell take
  one value (or two adjacent ones) in almost every replicate, so 8 identical
  replicates (43, 43, ..., 43 when the expectation is 43.08) say nothing about the
  spread.  On the pdf side gran is also at least (largest pdf(T(u)) the sampler reached
  in the cell) x (largest support weight in the cell): a sharp peak that no support
  point hit still counts as one point's worth of uncertainty (a Phong lobe at 16 points).
- ``FLOOR`` (1e-9) absorbs summation round-off on rows whose two sides are exact (a
  cell outside the image, both sides exactly 0; the outside row, whose pdf side is 0
  and which has no lattice floor): round-off is at most ~N·eps·Σ|terms| <= 2^22 ·
  2.2e-16 ≈ 1e-9 for estimators of at most 2^22 terms of total magnitude <= 1.  A fold
  moves a whole region's mass (>= 1e-3 of the total for any visible fold), so the floor
  hides nothing.

Over-covered cells (sample side > pdf side; the ratio is ≈ k for a k-to-1 fold) are
mapped back to the u points that land in them (``localise``), and
``find_fold_pairs`` exhibits u ≠ u' with T(u) = T(u').
"""
from __future__ import annotations

import functools
import math
import time
from typing import Any, Callable, Optional, Sequence

import numpy as np
import sympy as sp
from scipy import special
from scipy.spatial import cKDTree

from . import domain, numeric, qmc
from .localise import localise, rounded
from .model import CheckResult, Spec

SampleFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]

FLOOR = 1e-9
METHOD = "rqmc cell test"


# ----------------------------------------------------------------------------- spec functions

# The spec's own T and pdf as vectorised callables (params (p,) or (K, p)); numeric
# compiles them once per spec.
spec_sample_fn: Callable[[Spec], SampleFn] = numeric.lambdify_outputs
spec_pdf_fn: Callable[[Spec], PdfFn] = numeric.lambdify_pdf


@functools.lru_cache(maxsize=64)
def input_density_fn(spec: Spec) -> Optional[Callable[[np.ndarray], np.ndarray]]:
    """p_in(u) as ``f(u (K, n)) -> (K,)``, or None when p_in = 1."""
    if spec.input_pdf == 1:
        return None
    return domain.vectorise(spec.input_pdf, tuple(spec.inputs))


# ----------------------------------------------------------------------------- test family

@functools.lru_cache(maxsize=64)
def _moment_scale_fn(spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
    """``theta -> scales`` (m,): per output max(|lo|, |hi|) of its support interval at the
    params (1 on the sphere; on a triangle the largest |coordinate| of a vertex, 1 if all
    are 0), or 0 for an infinite axis (then squashed by x/(1+|x|)); so every moment has
    |g| <= 1.  Bounds without params are evaluated once, the others at each theta."""
    if spec.support.domain == "sphere":
        return lambda theta: np.ones(spec.m)
    if spec.support.domain == "triangle":
        def tri(theta: np.ndarray) -> np.ndarray:
            big = np.max(np.abs(domain.triangle(spec, theta).vertices), axis=0)
            return np.where(big > 0, big, 1.0)
        return tri
    bounds = {sym: (lo, hi) for sym, lo, hi in spec.support.box}
    exprs = [[sp.sympify(b) for b in bounds.get(o, (sp.oo, sp.oo))] for o in spec.outputs]
    psyms = set(spec.param_symbols)

    def value(e: sp.Basic, sub: dict) -> complex:
        return complex(sp.N(e.xreplace(sub)))

    fixed = [None if any(e.free_symbols & psyms for e in pair) else [value(e, {}) for e in pair]
             for pair in exprs]

    def scale(vals: list[complex]) -> float:
        if all(abs(v.imag) == 0 and math.isfinite(v.real) for v in vals):
            s = max(abs(v.real) for v in vals)
            return s if s > 0 else 1.0
        return 0.0

    def box(theta: np.ndarray) -> np.ndarray:
        sub = {sym: sp.Float(float(v), 30) for sym, v in zip(spec.param_symbols, np.ravel(theta))}
        return np.array([scale(f if f is not None else [value(e, sub) for e in pair])
                         for f, pair in zip(fixed, exprs)], dtype=float)
    return box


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


def _family(spec: Spec, x: np.ndarray, params: np.ndarray, k: int, n_cells: int,
            scales: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """g(x) for every point: (cells (K,), inside (K,), moments (K, q)); moments are 0 outside."""
    x = np.asarray(x, dtype=float)
    finite = np.all(np.isfinite(x), axis=1)
    xc = np.where(finite[:, None], x, np.nan)
    cell = domain.cell_of(spec, xc, params, k)
    inside = finite & (cell >= 0) & domain.where_mask(spec, xc, params)
    mom = _moments(np.where(inside[:, None], xc, 0.0), scales)
    return np.where(inside, cell, -1), inside, mom * inside[:, None]


# ----------------------------------------------------------------------------- the two sides

def _sample_side(spec: Spec, sample_fn: SampleFn, theta: np.ndarray, U: np.ndarray,
                 k: int, n_cells: int, scales: np.ndarray, p_in) -> dict[str, Any]:
    """Per replicate of U (R, N, n), evaluated as one batch: cell masses (R, n_cells),
    outside mass (R,), moments (R, q); plus u, x, cell of all R·N points."""
    R, N = U.shape[0], U.shape[1]
    u = U.reshape(R * N, spec.n)
    raw = np.asarray(sample_fn(u, domain.param_cols(spec, theta, R * N).copy()))
    x = raw.astype(float).reshape(R * N, spec.m)
    w = np.ones(R * N) if p_in is None else np.asarray(p_in(u), dtype=float).reshape(R * N)
    wmax = float(np.max(np.abs(w), initial=0.0))
    cell, inside, mom = _family(spec, x, theta, k, n_cells, scales)
    rep = np.repeat(np.arange(R), N)
    wi = np.where(inside, w, 0.0)
    cells = np.bincount(rep * n_cells + np.where(inside, cell, 0), weights=wi,
                        minlength=R * n_cells).reshape(R, n_cells) / N
    outside = np.bincount(rep, weights=np.where(inside, 0.0, w), minlength=R) / N
    moms = (w[:, None] * mom).reshape(R, N, -1).sum(axis=1) / N
    return {"cells": cells, "outside": outside, "moments": moms, "gran": wmax / N,
            "u": u, "x": x, "cell": cell, "dtypes": {str(raw.dtype)}}


def _pdf_side(spec: Spec, pdf_fn: PdfFn, theta: np.ndarray, sups: Sequence[domain.SupportSample],
              k: int, n_cells: int, scales: np.ndarray, S: dict[str, Any]) -> dict[str, Any]:
    """Per replicate: ∫_cell pdf dμ (R, n_cells) and ∫ g pdf dμ for the moments (R, q).

    Also the granularity of each row (largest single-point contribution): the largest
    weight·pdf seen at a support point, or ``peak[c]`` (the largest pdf the *sampler*
    reached in cell c, at the sample side's points S) times the largest support weight
    in c, whichever is larger: a sharp peak that no support point hit still counts as
    one point's worth of mass.  One pdf_fn call covers the support points and S's points.
    """
    R, N = len(sups), len(sups[0].x)
    X = np.vstack([Sp.x for Sp in sups])
    wt = np.concatenate([Sp.weight for Sp in sups])
    cell = np.concatenate([Sp.cell for Sp in sups])
    ok = np.concatenate([Sp.inside for Sp in sups]) & (cell >= 0)
    sx, scell = S["x"], S["cell"]
    sok = scell >= 0
    xs = np.vstack([X, sx[sok]])
    pdf_all = np.asarray(pdf_fn(xs, domain.param_cols(spec, theta, len(xs)).copy()),
                         dtype=float).reshape(len(xs))
    pdf, spdf = pdf_all[: R * N], pdf_all[R * N:]
    peak = np.zeros(n_cells)
    np.maximum.at(peak, scell[sok], np.where(np.isfinite(spdf), np.abs(spdf), 0.0))
    nonfinite = int((ok & ~np.isfinite(pdf)).sum())
    c = np.where(ok & np.isfinite(pdf), wt * pdf, 0.0)
    cz = np.where(ok, cell, 0)
    rep = np.repeat(np.arange(R), N)
    cells = np.bincount(rep * n_cells + cz, weights=c, minlength=R * n_cells).reshape(R, n_cells)
    gran_c = np.zeros(n_cells)
    np.maximum.at(gran_c, cz, np.abs(c))
    wmax_c = np.zeros(n_cells)
    dom = cell >= 0                          # quadrature weights of the domain, inside or not
    np.maximum.at(wmax_c, cell[dom], np.where(np.isfinite(wt[dom]), np.abs(wt[dom]), 0.0))
    moms = (c[:, None] * _moments(np.where(ok[:, None], X, 0.0), scales)).reshape(R, N, -1).sum(axis=1)
    wmax_c = np.where(wmax_c > 0, wmax_c, np.max(wmax_c, initial=0.0))
    gran_c = np.maximum(gran_c, peak * wmax_c)
    gran_m = np.full(moms.shape[1], float(np.max(gran_c, initial=0.0)))
    return {"cells": cells, "moments": moms, "pdf_nonfinite": nonfinite,
            "gran_cells": gran_c, "gran_moments": gran_m}


def _compare(s: np.ndarray, p: np.ndarray, z: float, gran_s: Optional[np.ndarray] = None,
             gran_p: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
    """Row-wise test of replicate arrays s, p (R, q): means, errors, z_eff, fail mask.

    ``gran_*`` (q,) is the largest single-point contribution to one replicate's estimate
    of a row; each replicate variance is floored at gran²/4 (see ``lattice_floor``; a
    gran of 0 means no floor).
    """
    Rs, Rp = s.shape[0], p.shape[0]
    ms, mp = s.mean(axis=0), p.mean(axis=0)
    vs = s.var(axis=0, ddof=1) if Rs > 1 else np.full(ms.shape, np.inf)
    vp = p.var(axis=0, ddof=1) if Rp > 1 else np.full(mp.shape, np.inf)
    if gran_s is not None:
        vs = np.maximum(vs, lattice_floor(gran_s))
    if gran_p is not None:
        vp = np.maximum(vp, lattice_floor(gran_p))
    vs, vp = vs / Rs, vp / Rp
    se = np.sqrt(vs + vp)
    with np.errstate(all="ignore"):
        denom = vs ** 2 / max(Rs - 1, 1) + vp ** 2 / max(Rp - 1, 1)
        dof = np.where(denom > 0, (vs + vp) ** 2 / np.where(denom > 0, denom, 1.0), float(Rs + Rp - 2))
    dof = np.clip(np.nan_to_num(dof, nan=min(Rs, Rp) - 1.0), min(Rs, Rp) - 1.0, Rs + Rp - 2.0)
    z_eff = -special.stdtrit(dof, special.ndtr(-z))     # = scipy.stats.t.isf(norm.sf(z), dof)
    diff = ms - mp
    fail = np.abs(diff) > z_eff * se + FLOOR
    with np.errstate(all="ignore"):
        score = np.where(se > 0, np.abs(diff) / se, np.where(np.abs(diff) > FLOOR, np.inf, 0.0))
    return {"sample": ms, "pdf": mp, "diff": diff, "se": se, "z_eff": z_eff, "fail": fail,
            "score": score}


def lattice_floor(gran: np.ndarray) -> np.ndarray:
    """Variance floor gran²/4 for one replicate's estimate whose points contribute <= gran each.

    A scrambled Sobol count in a cell takes one value, or two adjacent values, in almost
    every replicate, so identical replicates say nothing about its spread; an estimate
    confined to two values gran apart has variance f(1-f)·gran² <= gran²/4 whatever its
    mean.  Flooring at the maximum keeps a correct sampler from failing on a count that
    is 43 in all 8 replicates while its expectation is 43.08.
    """
    g = np.asarray(gran, dtype=float)
    return np.where(np.isfinite(g), g * g / 4.0, np.inf)


# ----------------------------------------------------------------------------- fold pairs

def _refine(spec: Spec, sample_fn: SampleFn, theta: np.ndarray, u0: np.ndarray, target: np.ndarray,
            margin: float, iters: int = 25, h: float = 1e-6) -> np.ndarray:
    """Gauss-Newton on u (K, n) to minimise |T(u) - target| (FD Jacobian, steps <= 0.05)."""
    u = u0.copy()
    K, n = u.shape
    P = domain.param_cols(spec, theta, K).copy()
    for _ in range(iters):
        x = np.asarray(sample_fn(u, P), dtype=float).reshape(K, -1)
        cols = []
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            up = np.clip(u + e, 0.0, 1.0)
            um = np.clip(u - e, 0.0, 1.0)
            dx = np.asarray(sample_fn(up, P), dtype=float) - np.asarray(sample_fn(um, P), dtype=float)
            cols.append(dx / (up[:, j] - um[:, j])[:, None])
        J = np.stack(cols, axis=2)                                    # (K, m, n)
        r = target - x
        step = np.zeros_like(u)
        for i in range(K):
            if np.all(np.isfinite(J[i])) and np.all(np.isfinite(r[i])):
                step[i] = np.linalg.lstsq(J[i], r[i], rcond=None)[0]
        big = np.max(np.abs(step), axis=1, keepdims=True)
        step = np.where(big > 0.05, step * (0.05 / np.maximum(big, 1e-300)), step)
        u = np.clip(u + step, margin, 1.0 - margin)
    return u


def find_fold_pairs(spec: Spec, over_cells: Sequence[int], *, sample_fn: Optional[SampleFn] = None,
                    params: Optional[np.ndarray] = None, points: int = 4096, seed: int = 0,
                    cells_per_axis: int = 4, u: Optional[np.ndarray] = None,
                    x: Optional[np.ndarray] = None, min_separation: float = 0.1,
                    max_pairs: int = 3) -> list[dict[str, Any]]:
    """Injectivity counter-examples: u ≠ u' (sup-distance >= ``min_separation``) with T(u) = T(u').

    Candidates are nearest neighbours in x (``cKDTree``) among the points ``u`` (default:
    ``points`` scrambled Sobol points, ``seed``) whose T(u) lies in ``over_cells``; u' is
    then refined by Gauss-Newton towards T(u) inside [1e-3, 1 - 1e-3]^n (so wrap-around
    seams at the edge of the unit square are not reported), and a pair is kept only if
    |T(u) - T(u')| <= 1e-5 · max(1, |T(u)|).  Returns dicts
    ``{"u": {...}, "u_prime": {...}, "x": [...], "distance": d}``, closest first.
    """
    sample_fn = sample_fn or spec_sample_fn(spec)
    theta = (qmc.param_grid(spec, 1, seed)[0] if params is None
             else np.asarray(params, dtype=float).reshape(len(spec.params)))
    if u is None:
        u = qmc.sobol(spec.n, points, seed)
        x = None
    u = np.asarray(u, dtype=float)
    if x is None:
        x = np.asarray(sample_fn(u, domain.param_cols(spec, theta, len(u)).copy()), dtype=float)
    x = np.asarray(x, dtype=float).reshape(len(u), -1)
    cell = domain.cell_of(spec, np.where(np.isfinite(x), x, np.nan), theta, cells_per_axis)
    margin = 1e-3
    sel = np.isin(cell, np.asarray(list(over_cells), dtype=int)) & np.all(np.isfinite(x), axis=1)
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
    xb = np.asarray(sample_fn(ub, domain.param_cols(spec, theta, len(ub)).copy()), dtype=float).reshape(len(ub), -1)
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

def _rows(names: Sequence[str], cmp: dict[str, np.ndarray], idx: Sequence[int]) -> list[dict[str, Any]]:
    out = []
    for i in idx:
        s, p = float(cmp["sample"][i]), float(cmp["pdf"][i])
        out.append({"cell": int(i) if i < len(names) else None, "name": names[i],
                    "sample": rounded(s), "pdf": rounded(p),
                    "ratio": rounded(s / p, 4) if p > FLOOR else (None if s <= FLOOR else math.inf),
                    "se": rounded(float(cmp["se"][i]), 3), "z": rounded(float(cmp["score"][i]), 4),
                    "z_eff": rounded(float(cmp["z_eff"][i]), 4)})
    out.sort(key=lambda r: -r["z"] if math.isfinite(r["z"]) else -math.inf)
    return out


def _test_param_vector(spec: Spec, sample_fn: SampleFn, pdf_fn: PdfFn, theta: np.ndarray, *,
                       u_seed: int, support_seed: int, n_rep: int, R: int, k: int, z: float,
                       p_in, scale_fn: Callable[[np.ndarray], np.ndarray]) -> dict[str, Any]:
    """Both sides at one param vector and the row-wise comparison (cells, outside, moments)."""
    sups = [domain.sample_support(spec, theta, n_rep, s, k) for s in qmc.replicate_seeds(support_seed, R)]
    n_cells = sups[0].n_cells
    scales = scale_fn(theta)
    S = _sample_side(spec, sample_fn, theta, qmc.lms_replicates(spec.n, n_rep, u_seed, R), k, n_cells,
                     scales, p_in)
    Pd = _pdf_side(spec, pdf_fn, theta, sups, k, n_cells, scales, S)
    q = Pd["moments"].shape[1]
    # one comparison for all rows: cells, moments, then the outside row (pdf side exactly 0, no floor)
    allc = _compare(np.hstack([S["cells"], S["moments"], S["outside"][:, None]]),
                    np.hstack([Pd["cells"], Pd["moments"], np.zeros((R, 1))]), z,
                    np.concatenate([np.full(n_cells + q, S["gran"]), [0.0]]),
                    np.concatenate([Pd["gran_cells"], Pd["gran_moments"], [0.0]]))
    cc, mc, oc = ({key: v[sl] for key, v in allc.items()}
                  for sl in (slice(0, n_cells), slice(n_cells, n_cells + q), slice(n_cells + q, None)))
    over = [i for i in range(n_cells) if cc["fail"][i] and cc["diff"][i] > 0]
    under = [i for i in range(n_cells) if cc["fail"][i] and cc["diff"][i] < 0]
    mom_fail = [i for i in range(q) if mc["fail"][i]]
    return {"theta": theta, "S": S, "cc": cc, "oc": oc, "mc": mc, "over": over, "under": under,
            "mom_fail": mom_fail, "names": list(sups[0].cell_names), "n_cells": n_cells,
            "n_fail": len(over) + len(under) + len(mom_fail) + int(oc["fail"][0]),
            "max_z": float(np.max(allc["score"])),
            "pdf_nonfinite": Pd["pdf_nonfinite"]}


def check_coverage_fns(spec: Spec, sample_fn: SampleFn, pdf_fn: PdfFn, *, points: int = 2 ** 14,
                       seed: int = 0, replicates: int = 8, param_sets: int = 3,
                       cells_per_axis: int = 4, z: float = 6.0) -> CheckResult:
    """RQMC cell test of ``sample_fn`` against ``pdf_fn`` on ``spec``'s support (module doc).

    ``points`` sample evaluations per param vector (``qmc.param_grid(spec, param_sets,
    seed)``), split over ``replicates`` scrambles (each rounded up to a power of two); the
    pdf side uses as many support points per replicate.
    """
    t0 = time.perf_counter()
    R = max(2, int(replicates))
    n_rep = qmc.pow2_at_least(max(1, points // R))
    k = int(cells_per_axis)
    thetas = qmc.param_grid(spec, param_sets, seed)
    seeds = qmc.replicate_seeds(seed, 2 * len(thetas))
    p_in = input_density_fn(spec)
    pnames = [p.name for p in spec.params]
    mnames = _moment_names(spec)
    scale_fn = _moment_scale_fn(spec)
    results = [_test_param_vector(spec, sample_fn, pdf_fn, theta, u_seed=seeds[2 * i],
                                  support_seed=seeds[2 * i + 1], n_rep=n_rep, R=R, k=k, z=z, p_in=p_in,
                                  scale_fn=scale_fn)
               for i, theta in enumerate(thetas)]
    per_theta = []
    for res in results:
        res["pv"] = {nm: rounded(v, 8) for nm, v in zip(pnames, res["theta"])}
        per_theta.append({"params": res["pv"], "failing_rows": res["n_fail"], "max_z": rounded(res["max_z"], 4)})
    z_effs = [float(v) for res in results for v in np.concatenate([res["cc"]["z_eff"], res["mc"]["z_eff"]])]
    dtypes = set().union(*(res["S"]["dtypes"] for res in results))
    n_cells = results[0]["n_cells"]
    evidence: dict[str, Any] = {
        "points": int(n_rep * R), "points_per_replicate": int(n_rep), "replicates": R,
        "generator": ("scrambled Sobol (RQMC, LMS + digital shift, 53 bits): u side "
                      "qmc.lms_replicates, support side domain.sample_support"), "seed": seed,
        "seed_scheme": ("qmc.replicate_seeds(seed, 2·K): [2k] -> u replicates (lms_replicates), "
                        "[2k+1] -> support replicates (replicate_seeds of it, one per replicate)"),
        "support_points_per_replicate": int(n_rep), "z": z,
        "z_eff_range": [rounded(min(z_effs), 4), rounded(max(z_effs), 4)],
        "floor": FLOOR, "cells_per_axis": k, "n_cells": int(n_cells), "moments": mnames,
        "param_vectors": [row["params"] for row in per_theta], "per_param": per_theta,
        "precision": "float64" if dtypes <= {"float64"} else ",".join(sorted(dtypes)),
        "pdf_nonfinite_support_points": sum(res["pdf_nonfinite"] for res in results),
        "rule": ("fail if |S-P| > z_eff*sqrt(se_s^2+se_p^2) + floor; se from the replicate "
                 "variances, each floored at gran^2/4 (gran = largest single-point contribution, "
                 "on the pdf side max(weight*pdf at support points, max pdf(T(u)) in the cell * "
                 "max support weight in the cell); not for the outside row, whose pdf side is "
                 "exactly 0); z_eff = Student-t quantile (Welch dof) at the two-sided tail of normal z"),
    }
    failing = [res for res in results if res["n_fail"]]
    if not failing:
        return CheckResult(check="coverage", status="VERIFIED", method=METHOD,
                           message=(f"sample side matches pdf side on {n_cells} cells, the outside "
                                    f"indicator and {len(mnames)} moments at {len(thetas)} param "
                                    f"vector(s)"),
                           evidence=evidence, seconds=time.perf_counter() - t0)
    worst = max(failing, key=lambda res: res["n_fail"])
    where = _where(spec, sample_fn, worst, seed, k)
    evidence["failing_param_vectors"] = [res["pv"] for res in failing]
    return CheckResult(check="coverage", status="FAILED", method=METHOD, message=_message(worst, where),
                       evidence=evidence, where=where, seconds=time.perf_counter() - t0)


def _where(spec: Spec, sample_fn: SampleFn, w: dict[str, Any], seed: int, k: int) -> dict[str, Any]:
    """Localisation of the worst param vector's failure: cells, moments, u regions, fold pairs."""
    names = w["names"]
    S = w["S"]
    over_rows = _rows(names, w["cc"], w["over"])
    under_rows = _rows(names, w["cc"], w["under"])
    mom_rows = [dict(r, cell=None, ratio=None) for r in _rows(_moment_names(spec), w["mc"], w["mom_fail"])]
    oc = w["oc"]
    where: dict[str, Any] = {}
    u_names = [s.name for s in spec.inputs]
    if w["over"]:
        bad = np.isin(S["cell"], w["over"])
        where.update(localise(S["u"], bad, u_names=u_names, values={"x": S["x"]}))
        where["u_regions_meaning"] = "u points whose T(u) lands in an over-covered cell"
    elif oc["fail"][0]:
        bad = S["cell"] < 0
        where.update(localise(S["u"], bad, u_names=u_names, values={"x": S["x"]}))
        where["u_regions_meaning"] = "u points whose T(u) lands outside the support"
    where["params"] = w["pv"]
    where["over_covered"] = over_rows
    where["under_covered"] = under_rows
    if oc["fail"][0]:
        where["outside"] = {"sample": rounded(float(oc["sample"][0])), "pdf": 0.0,
                            "z": rounded(float(oc["score"][0]), 4)}
    where["moments"] = mom_rows
    cells = w["over"] if w["over"] else list(range(len(names)))
    where["fold_pairs"] = find_fold_pairs(spec, cells, sample_fn=sample_fn, params=w["theta"],
                                          seed=seed, cells_per_axis=k, u=S["u"], x=S["x"])
    return where


def _message(w: dict[str, Any], where: dict[str, Any]) -> str:
    parts = []
    pv = f" at params {w['pv']}" if w["pv"] else ""
    if where["over_covered"]:
        parts.append("over-covered: " + "; ".join(
            f"{r['name']} (sample/pdf = {r['ratio']})" for r in where["over_covered"][:3]))
    if where["under_covered"]:
        parts.append("under-covered: " + "; ".join(
            f"{r['name']} (sample/pdf = {r['ratio']})" for r in where["under_covered"][:3]))
    if "outside" in where:
        parts.append(f"{where['outside']['sample']:.3g} of the samples land outside the support")
    if where["moments"] and not parts:
        parts.append("moments differ: " + ", ".join(r["name"] for r in where["moments"][:3]))
    if where["fold_pairs"]:
        parts.append(_pair_text(where["fold_pairs"][0]))
    return f"sampler does not cover the support as the pdf claims{pv}: " + "; ".join(parts)


def check_coverage(spec: Spec, **kw: Any) -> CheckResult:
    """``check_coverage_fns`` with the spec's own transform and pdf."""
    return check_coverage_fns(spec, spec_sample_fn(spec), spec_pdf_fn(spec), **kw)
