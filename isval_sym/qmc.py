"""Seeded quasi-Monte Carlo point sets on the unit cube and the param box.

All points come from scrambled Sobol sequences (``scipy.stats.qmc.Sobol``,
``scramble=True``) so they are deterministic given ``seed``.  Counts are rounded
up to a power of two (Sobol's balance property), and points lie strictly inside
(0, 1): an exact 0 is nudged to 2**-40.  ``bits=53`` (points exact in float64):
with scipy's default 30 bits every point is a multiple of 2**-30 and a scrambled
net's mean is biased by ~2**-30 identically in every replicate, invisible to
randomised-QMC error bars.  Randomised QMC error bars use ``replicates``: ``r`` independent
scrambles whose seeds are spawned from ``seed`` by ``numpy.random.SeedSequence``.

``lms_replicates`` draws the same kind of replicates (independent linear matrix
scramble + uniform digital shift of the 53-bit Sobol digits, as scipy's ``scramble=True``)
vectorised over replicates: with the first m generator columns v_j of the unscrambled
sequence (v_j = the point of index 2^(j+1) - 1, Gray-code order), replicate r uses
v'_j = L_r v_j over GF(2) (L_r random lower unit-triangular 53x53 per dimension) and
points ⊕_{j: bit j of i} v'_j ⊕ D_r (D_r a uniform 53-bit shift), i = 0 .. 2^m - 1.
The (L_r, D_r) are i.i.d., so the replicate estimates are i.i.d. (not bit-identical to
``replicates``; one unscrambled construction instead of r scrambled ones).

``stratified`` is jittered sampling, for tests that need *independent* points: the unit
cube is cut into N congruent boxes and each holds one uniform point, independent of the
others.  A sum over the points is then a sum of independent terms, so Chernoff-Hoeffding
and Bernstein bounds hold for it exactly, and each term's variance is at most the
i.i.d. one (stratification never hurts).  Scrambled Sobol points are dependent, and
no such bound is known for counts in arbitrary sets.
"""
from __future__ import annotations

import functools
import importlib
import math

import numpy as np

from .model import Spec

_NUDGE = 2.0 ** -40


def pow2_at_least(n: int) -> int:
    """The smallest power of two >= max(n, 1)."""
    return 1 << max(0, math.ceil(math.log2(max(int(n), 1))))


def load() -> None:
    """Import scipy.stats.qmc now: its import (scipy.stats, ~1.4 s of CPU) then falls outside
    the CPU slice of whichever check draws the first points.  The import is lazy so that
    ``gen`` and bad input (exit 2) never pay it."""
    importlib.import_module("scipy.stats.qmc")


KEPT_VALUES = 1 << 17
"""``sobol`` keeps the sets of at most this many values (points x dim: 1 MiB), the last
:data:`KEPT_SETS` of them (64 MiB at most): the checks of one run draw the same small sets
again and again (each spec, implementation and check at the same seed and counts)."""
KEPT_SETS = 64


def _sobol(dim: int, N: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc   # lazily (load)
    pts = qmc.Sobol(d=dim, scramble=True, bits=53, seed=seed).random_base2(int(math.log2(N)))
    return np.clip(pts, _NUDGE, 1.0 - _NUDGE)


@functools.lru_cache(maxsize=KEPT_SETS)
def _kept_sobol(dim: int, N: int, seed: int) -> np.ndarray:
    pts = _sobol(dim, N, seed)
    pts.setflags(write=False)
    return pts


def sobol(dim: int, n: int, seed: int) -> np.ndarray:
    """``pow2_at_least(n)`` scrambled Sobol points in (0, 1)^dim, shape (N, dim): a function
    of (dim, N, seed) only.  Small sets are kept (:data:`KEPT_VALUES`); every call gets an
    array of its own, which it may change."""
    N = pow2_at_least(n)
    if dim == 0:
        return np.zeros((N, 0))
    if N * dim <= KEPT_VALUES:
        return _kept_sobol(int(dim), N, int(seed)).copy()
    return _sobol(dim, N, seed)


def replicate_seeds(seed: int, r: int) -> list[int]:
    """``r`` independent integer seeds spawned from ``seed`` (deterministic)."""
    return [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(r)]


def band_factor(z: float, r: int) -> float:
    """k of a randomised-QMC band |I - 1| <= k·se from ``r`` replicates: the Student-t
    (r - 1 dof) quantile of the normal tail ``z`` (se is itself estimated from the r
    replicates), inf for r < 2.  ``scipy.special`` (stdtrit, ndtr) gives exactly what
    ``scipy.stats.t.ppf(stats.norm.cdf(z), r - 1)`` does, without scipy.stats' import."""
    from scipy import special
    return float(special.stdtrit(r - 1, special.ndtr(z))) if r > 1 else math.inf


def replicates(dim: int, n: int, seed: int, r: int) -> list[np.ndarray]:
    """``r`` independently scrambled Sobol sets (each as ``sobol(dim, n, .)``)."""
    return [sobol(dim, n, s) for s in replicate_seeds(seed, r)]


_BITS = 53


def lms_replicates(dim: int, n: int, seed: int, r: int) -> np.ndarray:
    """``r`` independent LMS+shift scrambled Sobol sets (module doc), shape (r, N, dim),
    N = ``pow2_at_least(n)``, in (0, 1) like ``sobol``; the scrambles come from ``seed``."""
    N = pow2_at_least(n)
    m = int(math.log2(N))
    if dim == 0:
        return np.zeros((r, N, 0))
    from scipy.stats import qmc
    base = qmc.Sobol(d=dim, scramble=False, bits=_BITS).random_base2(m)
    ints = np.ldexp(base, _BITS).astype(np.uint64)         # exact: points are k·2**-53, k < 2**53
    cols = ints[(1 << np.arange(1, m + 1)) - 1]             # (m, dim) generator columns v_j
    sh = np.arange(_BITS - 1, -1, -1, dtype=np.uint64)       # digit k (k = 0 most significant)
    vbits = ((cols.T[:, :, None] >> sh) & np.uint64(1)).astype(float)      # (dim, m, 53)
    rng = np.random.default_rng(seed)
    L = np.tril(rng.integers(0, 2, size=(r, dim, _BITS, _BITS), dtype=np.uint8), -1).astype(float)
    L[..., np.arange(_BITS), np.arange(_BITS)] = 1.0
    vb = (L @ vbits.transpose(0, 2, 1)[None]).astype(np.uint64) & np.uint64(1)  # (r, dim, 53, m), exact
    v = np.bitwise_or.reduce(vb << sh[None, None, :, None], axis=2)          # (r, dim, m): L v_j
    pts = np.zeros((r, N, dim), dtype=np.uint64)
    for j in range(m):
        pts[:, 1 << j: 2 << j] = pts[:, : 1 << j] ^ v[:, None, :, j]
    pts ^= rng.integers(0, 1 << _BITS, size=(r, 1, dim), dtype=np.uint64)
    return np.clip(np.ldexp(pts.astype(float), -_BITS), _NUDGE, 1.0 - _NUDGE)


def grid_shape(dim: int, n: int) -> tuple[int, ...]:
    """Strata per axis for ``n`` jittered points in ``dim`` dimensions: the prime factors
    of n, largest first, each given to the axis with the fewest strata so far (the grid is
    as square as n allows; product = n)."""
    shape = [1] * dim
    rest, f, primes = int(n), 2, []
    while rest > 1:
        while rest % f == 0:
            primes.append(f)
            rest //= f
        f += 1 if f == 2 else 2
        if f * f > rest and rest > 1:
            primes.append(rest)
            break
    for q in sorted(primes, reverse=True):
        j = int(np.argmin(shape))
        shape[j] *= q
    return tuple(shape)


def stratified(dim: int, n: int, seed: int) -> np.ndarray:
    """``n`` jittered points in (0, 1)^dim, shape (n, dim): one independent uniform point in
    each box of the ``grid_shape(dim, n)`` grid (numpy ``default_rng(seed)``), in grid order."""
    n = max(int(n), 1)
    if dim == 0:
        return np.zeros((n, 0))
    shape = np.array(grid_shape(dim, n))
    idx = np.stack(np.unravel_index(np.arange(n), tuple(shape)), axis=1)
    pts = (idx + np.random.default_rng(seed).random((n, dim))) / shape
    return np.clip(pts, _NUDGE, 1.0 - _NUDGE)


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
