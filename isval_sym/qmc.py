"""Seeded quasi-Monte Carlo point sets on the unit cube and the param box.

All points come from scrambled Sobol sequences (``scipy.stats.qmc.Sobol``,
``scramble=True``) so they are deterministic given ``seed``.  Counts are rounded
up to a power of two (Sobol's balance property), and points lie strictly inside
(0, 1): an exact 0 is nudged to 2**-40.  ``bits=53`` (points exact in float64):
with scipy's default 30 bits every point is a multiple of 2**-30 and a scrambled
net's mean is biased by ~2**-30 identically in every replicate, invisible to
randomised-QMC error bars.  Randomised QMC error bars use ``replicates``: ``r`` independent
scrambles whose seeds are spawned from ``seed`` by ``numpy.random.SeedSequence``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import qmc

from .model import Spec

_NUDGE = 2.0 ** -40


def pow2_at_least(n: int) -> int:
    """The smallest power of two >= max(n, 1)."""
    return 1 << max(0, math.ceil(math.log2(max(int(n), 1))))


def sobol(dim: int, n: int, seed: int) -> np.ndarray:
    """``pow2_at_least(n)`` scrambled Sobol points in (0, 1)^dim, shape (N, dim)."""
    N = pow2_at_least(n)
    if dim == 0:
        return np.zeros((N, 0))
    pts = qmc.Sobol(d=dim, scramble=True, bits=53, seed=seed).random_base2(int(math.log2(N)))
    return np.clip(pts, _NUDGE, 1.0 - _NUDGE)


def replicate_seeds(seed: int, r: int) -> list[int]:
    """``r`` independent integer seeds spawned from ``seed`` (deterministic)."""
    return [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(r)]


def replicates(dim: int, n: int, seed: int, r: int) -> list[np.ndarray]:
    """``r`` independently scrambled Sobol sets (each as ``sobol(dim, n, .)``)."""
    return [sobol(dim, n, s) for s in replicate_seeds(seed, r)]


def param_bounds(spec: Spec) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of the declared param box, shape (p,) each."""
    lo = np.array([p.lo_f for p in spec.params], dtype=float)
    hi = np.array([p.hi_f for p in spec.params], dtype=float)
    return lo, hi


def to_param_box(spec: Spec, v: np.ndarray) -> np.ndarray:
    """Map unit-cube points v (N, p) linearly to the param box: lo + v (hi - lo)."""
    lo, hi = param_bounds(spec)
    return lo + np.asarray(v, dtype=float) * (hi - lo)


def input_param_points(spec: Spec, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Sobol points over inputs x params: ``u`` (N, n) in (0,1)^n and ``P`` (N, p) in the box."""
    pts = sobol(spec.n + len(spec.params), n, seed)
    return pts[:, :spec.n], to_param_box(spec, pts[:, spec.n:])


def param_grid(spec: Spec, k: int, seed: int) -> np.ndarray:
    """Up to ``k`` representative param vectors, shape (k', p): the box centre, then
    the first k-1 scrambled Sobol points of the box.  With no params: one empty row.
    """
    p = len(spec.params)
    if p == 0 or k <= 1:
        lo, hi = param_bounds(spec)
        return ((lo + hi) / 2.0).reshape(1, p)
    lo, hi = param_bounds(spec)
    rest = to_param_box(spec, sobol(p, k - 1, seed)[: k - 1])
    return np.vstack([(lo + hi) / 2.0, rest])
