"""Finite-difference check of the change-of-variables identity on a black-box sampler.

For vectorised ``sample_fn(u (K,n), params (K,p)) -> x (K,m)`` and
``pdf_fn(x (K,m), params (K,p)) -> (K,)`` the engine estimates ``J = dT/du`` by
Richardson-extrapolated finite differences and tests, at every point,

    r = jac · w(x) · pdf(x) − p_in(u) = 0,   jac = |det J| (m == n) or sqrt(det JᵀJ) (m > n).

Per step and chunk of points (about 2^18 evaluations) ``sample_fn`` is called for
the sample points, the stage-1 stencil, the rest of the stencil and the diagonal
probes (four batched calls; the last two only for points stage 1 does not pass);
``pdf_fn`` is called at the sample points only.

Method (shared with the C harness ``isval_check.h``; deviations from the
original shared brief are marked **[change]**):

- eps = 2.2e-16 (float64) or 1.19e-7 (float32).  **[change]** The base step is a
  power of two: ``h = 2**floor(log2(eps**(1/5)))``, clamped to ``1/64`` for float32
  (float64: 2^-11 ≈ 4.9e-4; float32: 2^-6).  **[change]** Sample points are
  rounded to the grid ``2^-24 · k`` (k in [1, 2^24 − 1]), so every stencil point
  ``u ± c·h`` is exactly representable in float32 and float64: a float32
  sampler sees no input round-off and ``1 − u`` is exact (no fake noise at poles).
- Per axis k with step t (= h): central differences ``D(s) = (T(u+s e_k) − T(u−s e_k))/2s``
  at s = t/2, t, 2t when ``u_k − 2t > 0`` and ``u_k + 2t < 1``; otherwise the
  one-sided second-order ``D_σ(s) = σ(−3T(u) + 4T(u+σs) − T(u+2σs))/2s`` pointing
  into the cube (σ = +1 near 0, −1 near 1; points up to u ± 4t).
  Richardson ``R(s) = (4 D(s/2) − D(s))/3`` (computed as ``(4 D(s/2) − D(s))·(1/3)``,
  as in the C harness); column estimates ``A = R(t)``
  (the Jacobian used) and ``B = R(2t)``.
- **[change]** Auxiliary column estimates from the same points: interior axes
  ``F = (4 D+(t/2) − D+(t))/3`` and ``K`` (mirrored), the one-sided Richardson
  estimates from the right and left half of the central stencil; edge axes
  ``F = K = D_σ(t/2)`` (plain second order).  They guard against a coincidence
  ``R(t) ≈ R(2t)`` at a kink or singularity (three levels have no redundancy).
  **[change]** And ``E± = A ± (2/3)·δ⁴/t`` on interior axes with the fourth difference
  ``δ⁴ = T(u+t) − 4T(u+t/2) + 6T(u) − 4T(u−t/2) + T(u−t) ≈ (t/2)⁴ T⁽⁴⁾``, so
  ``E± ≈ A ± t³/24·T⁽⁴⁾``, the leading terms of F and K, from u ± t/2, u ± t alone
  (edge axes: ``E± = D_σ(t/2)``); the stage-1 estimate uses E+.
- jac_X = vol(J_X) for X in {A, B, F, K, E+, E−}.  In units of r, with wp = |w·pdf|:

      est   = wp · ( max_X |jac_A − jac_X| over X in {B, F, K, E+, E−}          [truncation]
                     + 64·eps·κ·jac_A )                                          [output round-off]
      noise = wp · Σ_k vol(J_A without column k) · δA_k                          [FD round-off bound]
      err   = est + noise
      tol   = 8·est + noise + 64·eps·max(1,|p_in|)·n

  **[change]** κ = max(1, σ_max/σ_min of J_A): an ill-conditioned J near a pole
  (e.g. sinθ = sqrt(1 − cos²θ) in float) loses ~eps·κ relative accuracy invisibly
  to finite differences.  **[change]** δA_k = sqrt(m)·η + 3·ρ_k bounds the
  round-off in column k: ``η = 4·eps·(s + Σ_j ||A_j||)/t`` (s = max |x| over the
  stencil) and, on central axes, the measured roughness
  ``ρ_k = ||(I − V V⁺) v_k|| / sqrt(2) · 1.90/t`` where v_k are the 7 stencil values
  along axis k, V the degree-4 Vandermonde matrix of the nodes
  (±1/2, ±1, ±2, 0) and 1.90 = ||weights of R(t)||·t (ρ_k = 0 on one-sided axes).
  The bound is added once, not multiplied by 8 (it is a bound, not an estimate).
- Classification, first match wins:
  NONFINITE (x at the point or any stencil/probe point, pdf, w, jac or err non-finite);
  NO_MASS (p_in(u) == 0 and ``|r| <= tol``: the residual form holds, and no sample comes
  from u); PDF_ZERO (pdf(x) == 0 where p_in(u) != 0); DISCONTINUITY (any axis: (i) three-level test
  ``|d23 − 4 d12| > 0.5 (|d23| + 4|d12| + ν)`` with ``d12 = D(t) − D(t/2)``,
  ``d23 = D(2t) − D(t)``, ``ν = 1e3·eps·s/t`` — smooth functions give d23 ≈ 4 d12;
  (ii) **[change]** interior axes: ``|F − K| > 0.05 |A| + ν`` (a kink between the
  left and right halves); (iii) output jump ``|T(u+2t) − T(u−2t)|`` (one-sided:
  ``|T(u+4σt) − T(u)|``) ``> 10·|A|·4t + 4t·ν``; (iv) **[change]** for n ≥ 2 a
  diagonal probe: with d_k = σ_k (+1 on central axes) and
  ``e(s) = T(u + s d) − T(u) − s Σ_k d_k A_k`` at s = t, 2t (2 extra evaluations),
  ``|e(2t) − 4 e(t)| > 0.2 (|e(2t)| + 4|e(t)|) + ν t`` — catches a point on a kink
  whose one-sided columns come from different branches (each column self-consistent,
  their mix wrong: the concentric disk's diagonal near a corner gave ratio 0.002);
  norms are Euclidean over the m outputs); **[change]** UNRESOLVED if
  ``tol > 0.05·|p_in|`` and p_in ≠ 0 (on tol, not err: a PASS certifies the identity to
  5%); FAIL if ``|r| > tol`` (where p_in = 0: mass the input never puts there); else PASS.
- **[change]** Two stages at t = h (the classes above are the full method).  Stage 1
  evaluates only u, u ± t/2 and u ± t on central axes (σ(t/2, t, 2t) on edge axes;
  1 + 4n points when all axes are central, 9 for n = 2), enough for A and E+.  The
  point is PASS at once (``evidence["cheap_pass"]``) iff x, the stage-1 values, pdf,
  w, jac_A and err_1 are finite, pdf ≠ 0, ``tol_1 <= 1e-3·|p_in|`` and
  ``|r| <= tol_1``, and no kink shows on the stage-1 stencil: on every axis
  ``||D(t) − D(t/2)|| <= 0.05·||A_k|| + ν_1`` (the two levels agree), on central axes
  ``||δ⁴_k|| <= t·(0.05·||A_k|| + ν_1)`` (``||δ⁴||/t = ||D+(t/2) − D−(t/2)||``,
  ``D±(t/2) = ±(−3T(u) + 4T(u ± t/2) − T(u ± t))/t``), and ``||T(u+t) − T(u−t)||``
  (edge: ``||T(u+2σt) − T(u)||``) ``<= 10·||A_k||·2t + 2t·ν_1``.  A kink at distance
  t/3 makes δ⁴ = 0 but ``D(t) − D(t/2)`` ≈ slope jump/6: the levels test closes that
  blind spot of the 5-point stencil (the concentric disk's anti-diagonal at t/3 keeps
  jac exact, so |r| <= tol_1 alone would pass it).  Here
  ``tol_1 = 8·est_1 + wp·noise_1 + 64·eps·max(1,|p_in|)·n``,
  ``est_1 = wp·(|jac_A − jac_E+| + 64·eps·κ·jac_A)``, ``noise_1`` the noise bound with
  ρ_k = 0, and η_1, ν_1 use s over the stage-1 values.  Otherwise the remaining points
  (u ± 2t, or u + 4σt, and the diagonal probes) are evaluated and the point is
  classified by the full method.  ``tol_1 <= tol`` term by term (same A, κ and jac_A;
  ``|jac_A − jac_E+|`` is one of the five terms of the truncation max; ρ_k ≥ 0;
  s_1 ≤ s), so a stage-1 PASS has ``|r| <= tol_1 <= min(tol, 1e-3·|p_in|)``: the full
  method would not call it FAIL or PDF_ZERO at t = h, only PASS, DISCONTINUITY (e.g.
  a kink 1–2 steps away, outside the stage-1 stencil) or UNRESOLVED (then refine),
  or NONFINITE if just a skipped point is non-finite.  Every point stage 1 does not
  pass gets exactly the full method's class.  The bound 1e-3 (50× below the
  UNRESOLVED threshold) keeps stage 1 off barely resolved points near poles: there
  the full method may find ``tol > 5%`` from u ± 2t (K, B), call the point UNRESOLVED
  and resolve it, e.g. as FAIL, at h/4 (with 0.05 instead, a 1% pdf error lost 16 of
  4076 FAIL points near u1 = 0 this way; tests/test_fd.py compares both schemes on
  correct samplers and mutants).  Stage 1 saves 2n + 2 of 1 + 6n + 2 evaluations
  (6 of 15 for n = 2).
- **[change]** One refinement pass: points that are DISCONTINUITY or UNRESOLVED
  at t = h, or NONFINITE only on the stencil (x and pdf finite at the sample), are
  recomputed with t = h/4 and the full stencil (no stage 1); the refined class
  replaces the first one when it is PASS, FAIL, NONFINITE or PDF_ZERO (else the first
  class stays).  With t = h alone the straddle bands of e.g. the concentric disk's
  diagonals cover ~12% of [0,1)^2 in float32 and a correct sampler would be
  inconclusive.
- Verdict (``summarise``): FAILED if any FAIL, PDF_ZERO or NONFINITE point;
  else VERIFIED if PASS ≥ 90% of the points with input mass (all but NO_MASS); else
  UNKNOWN (inconclusive).
- Points (``check_fd``): scrambled Sobol (``scipy.stats.qmc.Sobol``, scramble=True,
  seeded) over u × params, params mapped linearly to [lo, hi] (``qmc.input_param_points``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .compiled import compiled
from .localise import constant_ratio, localise, name_constant
from .model import CheckResult, Spec
from .qmc import input_param_points
from .results import CheckName, Status

PASS, FAIL, DISCONTINUITY, NONFINITE, PDF_ZERO, UNRESOLVED, NO_MASS = 0, 1, 2, 3, 4, 5, 6
STATUS_NAMES = {PASS: "PASS", FAIL: "FAIL", DISCONTINUITY: "DISCONTINUITY",
                NONFINITE: "NONFINITE", PDF_ZERO: "PDF_ZERO", UNRESOLVED: "UNRESOLVED", NO_MASS: "NO_MASS"}
BAD = (FAIL, PDF_ZERO, NONFINITE)

EPS = {"float64": float(np.finfo(np.float64).eps), "float32": float(np.finfo(np.float32).eps)}
GRID = 2.0 ** -24
REFINE = 4
TOL_FACTOR = 8.0
ROUND_C = 64.0
NOISE_C = 4.0
ROUGH_C = 3.0
JUMP_NOISE_C = 1e3
RHO_MAX = 0.5
RHO_DIAG = 0.2
FK_REL = 0.05
UNRESOLVED_REL = 0.05
STAGE1_REL = 1e-3          # stage 1 passes only points resolved 50x below UNRESOLVED_REL
RESOLVED_MIN = 0.9
NAME_REL_MAX = 1e-4
METHOD = "finite differences (Richardson)"
GENERATOR = "scrambled Sobol (scipy.stats.qmc.Sobol)"
TOLERANCE = ("tol = 8*est + noise + 64*eps*max(1,|p_in|)*n; est = |w*pdf|*(max(|jac_A-jac_B|,"
             "|jac_A-jac_F|,|jac_A-jac_K|,|jac_A-jac_E+|,|jac_A-jac_E-|) + 64*eps*max(1,cond J_A)*jac_A); "
             "noise = |w*pdf|*sum_k "
             "vol(J_A without col k)*(sqrt(m)*4*eps*(max|x| + sum_j |A_j|)/t + 3*roughness_k); "
             "UNRESOLVED if tol > 0.05*|p_in|")
_CHUNK_EVALS = 2 ** 18
_THIRD = 1.0 / 3.0          # Richardson weight, as in isval_check.h

SampleFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class FDResult:
    """Per-point results of :func:`fd_identity` (N points, n inputs, p params, m outputs).

    ``jac`` is sqrt(det JᵀJ) (m > n) or |det J| (m == n) from the Richardson
    estimate; ``residual = jac·w·pdf − p_in``, ``ratio = jac·w·pdf/p_in``; ``err``
    the error estimate and ``tol`` the tolerance (module doc); ``status`` one of the
    module's status codes; ``step`` the base step h; ``p_in`` the input density;
    ``stage1`` marks the points passed by stage 1 (their err/tol are err_1/tol_1).
    """

    u: np.ndarray
    params: np.ndarray
    x: np.ndarray
    pdf: np.ndarray
    jac: np.ndarray
    residual: np.ndarray
    ratio: np.ndarray
    err: np.ndarray
    tol: np.ndarray
    status: np.ndarray
    precision: str
    step: float
    evidence: dict[str, Any] = field(default_factory=dict)
    p_in: Optional[np.ndarray] = None
    stage1: Optional[np.ndarray] = None

    def counts(self) -> dict[str, int]:
        """Number of points per status name."""
        return {name: int((self.status == code).sum()) for code, name in STATUS_NAMES.items()}


def base_step(precision: str) -> float:
    """h = 2**floor(log2(eps**(1/5))), clamped to 1/64 for float32."""
    eps = EPS[precision]
    h = 2.0 ** math.floor(math.log2(eps ** 0.2))
    return min(h, 1.0 / 64) if precision == "float32" else h


def quantise(u: np.ndarray) -> np.ndarray:
    """Round points to the 2^-24 grid inside (0, 1) (exact stencils in float32)."""
    return np.clip(np.round(np.asarray(u, dtype=float) / GRID), 1, 2 ** 24 - 1) * GRID


def _vol(J: np.ndarray) -> np.ndarray:
    """|det J| (m == n) or sqrt(det JᵀJ) (m > n), batched over the first axis; 1 for n == 0."""
    N, m, n = J.shape
    if n == 0:
        return np.ones(N)
    if m == n:
        return np.abs(np.linalg.det(J))
    return np.sqrt(np.maximum(np.linalg.det(np.einsum("kia,kib->kab", J, J)), 0.0))


def _call(fn: Callable[..., np.ndarray], a: np.ndarray, b: np.ndarray, width: Optional[int]) -> np.ndarray:
    """Call a user function and return float64 of shape (K, width) or (K,)."""
    with np.errstate(all="ignore"):
        out = np.asarray(fn(a, b), dtype=np.float64)
    K = len(a)
    return out.reshape(K, width) if width is not None else np.broadcast_to(out.reshape(-1), (K,)).copy()


def _offsets(u: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Stencil offsets (N, n, 6) and side σ (N, n): 0 central, +1 forward, -1 backward.

    Central slots: +t/2, +t, +2t, -t/2, -t, -2t; one-sided: σ(t/2, t, 2t, 4t) (slots 4, 5
    repeat slots 0, 1 and are never evaluated).
    """
    N, n = u.shape
    side = np.zeros((N, n))
    side[u - 2 * t <= 0] = 1.0
    side[(u + 2 * t >= 1) & (side == 0)] = -1.0
    central = np.array([0.5, 1, 2, -0.5, -1, -2]) * t
    onesided = np.array([0.5, 1, 2, 4, 0.5, 1]) * t
    off = np.where(side[..., None] == 0, central, side[..., None] * onesided)
    return off, side


_STAGE1_CENTRAL = np.array([True, True, False, True, True, False])   # ±t/2, ±t
_STAGE1_ONESIDED = np.array([True, True, True, False, False, False])  # σ(t/2, t, 2t)
_ONESIDED_EVAL = np.array([True, True, True, True, False, False])     # σ(t/2, t, 2t, 4t)


def _eval_slots(sample_fn: SampleFn, u: np.ndarray, P: np.ndarray, m: int, off: np.ndarray,
                need: np.ndarray, S: np.ndarray) -> None:
    """Evaluate T at u + off[j, k, slot]·e_k where ``need`` (N, n, 6) is set, into S (N, n, 6, m)."""
    j, k, slot = np.nonzero(need)
    if not len(j):
        return
    U = u[j].copy()
    U[np.arange(len(j)), k] += off[j, k, slot]
    S[j, k, slot] = _call(sample_fn, U, P[j], m)


def _diag(sample_fn: SampleFn, u: np.ndarray, P: np.ndarray, m: int, side: np.ndarray,
          t: float) -> np.ndarray:
    """Diagonal probes G (N, 2, m) at u + t·d and u + 2t·d (d_k = σ_k, or +1 on central axes);
    (N, 0, m) for n < 2."""
    N, n = u.shape
    if n < 2:
        return np.zeros((N, 0, m))
    d = np.where(side == 0, 1.0, side)
    diag = u[:, None, :] + np.array([t, 2 * t])[None, :, None] * d[:, None, :]   # (N, 2, n)
    return _call(sample_fn, diag.reshape(-1, n), np.repeat(P, 2, axis=0), m).reshape(N, 2, m)


def _rough_projector() -> np.ndarray:
    """I − V V⁺ for the central nodes (t/2, t, 2t, −t/2, −t, −2t, 0)/t and degree-4 polynomials."""
    tau = np.array([0.5, 1, 2, -0.5, -1, -2, 0.0])
    V = np.vander(tau, 5, increasing=True)
    return np.eye(7) - V @ np.linalg.pinv(V)


_ROUGH = _rough_projector()
_ROUGH_DOF = 2
_RICH_NORM = math.sqrt(2 * (4 / 3) ** 2 + 2 * (1 / 6) ** 2)   # ||weights of R(t)|| · t, central


def _levels(x0: np.ndarray, S: np.ndarray, side: np.ndarray, t: float) -> np.ndarray:
    """D(t/2), D(t), D(2t) per axis (N, n, 3, m): central or one-sided second order.

    Level j reads only slots j, j+3 (central) or 0..j+1 (one-sided), so D(t/2), D(t) and
    A = R(t) are exact from the stage-1 slots alone.
    """
    sg = side[..., None]                                                      # (N, n, 1)
    f0 = x0[:, None, :]
    fp, fm = S[:, :, 0:3, :], S[:, :, 3:6, :]
    steps = np.array([0.5, 1.0, 2.0]) * t
    Dc = (fp - fm) / (2 * steps[None, None, :, None])
    g = S[:, :, 0:4, :]                                                       # σ(t/2, t, 2t, 4t)
    Ds = np.stack([(-3 * f0 + 4 * g[:, :, j] - g[:, :, j + 1]) / (2 * steps[j]) for j in range(3)], axis=2)
    Ds = Ds * sg[..., None]
    return np.where((side == 0)[..., None, None], Dc, Ds)


def _half(x0: np.ndarray, g3: np.ndarray, sgn: float, t: float) -> np.ndarray:
    """One-sided Richardson (4 D±(t/2) − D±(t))/3 from T(u), T(u ± t/2), T(u ± t), T(u ± 2t)."""
    f0 = x0[:, None, :]
    d1 = sgn * (-3 * f0 + 4 * g3[:, :, 0] - g3[:, :, 1]) / t
    d2 = sgn * (-3 * f0 + 4 * g3[:, :, 1] - g3[:, :, 2]) / (2 * t)
    return (4 * d1 - d2) * _THIRD


def _pm(x0: np.ndarray, S: np.ndarray, side: np.ndarray, A: np.ndarray, D0: np.ndarray,
        t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """E± = A ± (2/3)·δ⁴/t on central axes (D(t/2) on edge axes) and δ⁴ (N, n, m).

    δ⁴ = T(u+t) − 4T(u+t/2) + 6T(u) − 4T(u−t/2) + T(u−t) ≈ (t/2)⁴ T⁽⁴⁾, so E± ≈ A ± t³/24·T⁽⁴⁾,
    the leading terms of F and K, from the stage-1 points alone.
    """
    f0 = x0[:, None, :]
    q = S[:, :, 1] - 4 * S[:, :, 0] + 6 * f0 - 4 * S[:, :, 3] + S[:, :, 4]
    dl = q * (2 / (3 * t))
    c2 = (side == 0)[..., None]
    return np.where(c2, A + dl, D0), np.where(c2, A - dl, D0), q


def _columns(x0: np.ndarray, S: np.ndarray, side: np.ndarray, t: float) -> dict[str, np.ndarray]:
    """Column estimates A, B, F, K, E± (P, M) (N, n, m) and the three D levels (N, n, 3, m)."""
    f0 = x0[:, None, :]
    fp, fm = S[:, :, 0:3, :], S[:, :, 3:6, :]
    D = _levels(x0, S, side, t)
    A = (4 * D[:, :, 0] - D[:, :, 1]) * _THIRD
    B = (4 * D[:, :, 1] - D[:, :, 2]) * _THIRD
    c2 = (side == 0)[..., None]
    F = np.where(c2, _half(x0, fp, 1.0, t), D[:, :, 0])
    K = np.where(c2, _half(x0, fm, -1.0, t), D[:, :, 0])
    P, M, _ = _pm(x0, S, side, A, D[:, :, 0], t)
    far = np.where(c2, S[:, :, 2] - S[:, :, 5], S[:, :, 3] - f0)
    vals = np.concatenate([S, np.broadcast_to(f0[:, :, None, :], S[:, :, :1].shape)], axis=2)
    resid = np.einsum("ij,knjm->knim", _ROUGH, vals)                          # (N, n, 7, m)
    rough = np.sqrt((resid ** 2).sum(axis=(2, 3)) / _ROUGH_DOF) * _RICH_NORM / t
    rough = np.where(side == 0, rough, 0.0)                                   # (N, n): noise of A_k
    return {"A": A, "B": B, "F": F, "K": K, "P": P, "M": M, "D": D, "far": far, "rough": rough}


def _kappa(JA: np.ndarray) -> np.ndarray:
    """max(1, σ_max/σ_min) of each (m, n) matrix (inf if σ_min = 0; 1 for n = 0)."""
    if not JA.shape[2]:
        return np.ones(len(JA))
    sv = np.linalg.svd(JA, compute_uv=False)
    return np.maximum(np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf), 1.0)


def _noise(JA: np.ndarray, dA: np.ndarray) -> np.ndarray:
    """Σ_k vol(J_A without column k) · δA_k (zeros for n = 0)."""
    n = JA.shape[2]
    return sum(_vol(np.delete(JA, k, axis=2)) * dA[:, k] for k in range(n)) if n else np.zeros(len(JA))


def _tolerance(wp: np.ndarray, trunc: np.ndarray, kappa: np.ndarray, jA: np.ndarray, noise: np.ndarray,
               eps: float, p_in: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """err = est + wp·noise and tol = 8·est + wp·noise + 64·eps·max(1,|p_in|)·n, est = wp·(trunc + 64·eps·κ·jA)."""
    est = wp * (trunc + ROUND_C * eps * kappa * jA)
    err = est + wp * noise
    tol = TOL_FACTOR * est + wp * noise + ROUND_C * eps * np.maximum(1.0, np.abs(p_in)) * n
    return err, tol


def _stage1(x0: np.ndarray, S: np.ndarray, side: np.ndarray, pdf: np.ndarray, w: np.ndarray,
            p_in: np.ndarray, t: float, eps: float) -> dict[str, np.ndarray]:
    """The stage-1 (cheap) test from x0 and the stage-1 slots of S (module doc).

    Returns the per-point arrays of a PASS (jac, residual, ratio, err, tol from the
    stage-1 tolerance) and ``clean``: the point is a PASS without the other probes.
    """
    N, n, _, m = S.shape
    first = np.where((side == 0)[..., None], _STAGE1_CENTRAL, _STAGE1_ONESIDED)     # (N, n, 6)
    finite = np.all(np.isfinite(x0), axis=1) & np.all(np.isfinite(S) | ~first[..., None], axis=(1, 2, 3))
    x0s = np.where(np.isfinite(x0), x0, 0.0)
    Ss = np.where(first[..., None] & np.isfinite(S), S, 0.0)
    D = _levels(x0s, Ss, side, t)
    A = (4 * D[:, :, 0] - D[:, :, 1]) * _THIRD
    P, _, q = _pm(x0s, Ss, side, A, D[:, :, 0], t)
    JA = np.swapaxes(A, 1, 2)
    jA = _vol(JA)
    trunc = np.abs(jA - _vol(np.swapaxes(P, 1, 2)))
    kappa = _kappa(JA)
    s = np.maximum(np.abs(x0s).max(axis=1), np.abs(Ss).max(axis=(1, 2, 3)))
    colnorm = np.linalg.norm(A, axis=2)                                       # (N, n)
    eta = NOISE_C * eps * (s + colnorm.sum(axis=1)) / t
    noise = _noise(JA, math.sqrt(m) * eta[:, None] * np.ones((1, n)))
    wp = np.abs(w * pdf)
    err, tol = _tolerance(wp, trunc, kappa, jA, noise, eps, p_in, n)
    val = jA * w * pdf
    residual = val - p_in
    nu = (JUMP_NOISE_C * eps * s / t)[:, None]                                # (N, 1)
    f0 = x0s[:, None, :]
    far = np.where((side == 0)[..., None], Ss[:, :, 1] - Ss[:, :, 4], Ss[:, :, 2] - f0)
    lim = FK_REL * colnorm + nu
    kink = ~(np.linalg.norm(D[:, :, 1] - D[:, :, 0], axis=2) <= lim)                  # levels disagree
    kink |= (side == 0) & ~(np.linalg.norm(q, axis=2) <= lim * t)                    # ||D+(t/2) − D−(t/2)||·t
    kink |= ~(np.linalg.norm(far, axis=2) <= 10 * colnorm * 2 * t + 2 * t * nu)
    clean = (finite & np.isfinite(pdf) & np.isfinite(w) & np.isfinite(jA) & np.isfinite(err) & (pdf != 0)
             & (tol <= STAGE1_REL * np.abs(p_in)) & (np.abs(residual) <= tol) & ~kink.any(axis=1))
    return {"jac": jA, "residual": residual, "ratio": val / p_in, "err": err, "tol": tol, "clean": clean}


def _classify(x0: np.ndarray, S: np.ndarray, G: np.ndarray, side: np.ndarray, pdf: np.ndarray,
              w: np.ndarray, p_in: np.ndarray, t: float, eps: float) -> dict[str, np.ndarray]:
    """Classify points from the full stencil S (N, n, 6, m) and diagonal probes G (module doc)."""
    N, n, _, m = S.shape
    used = np.where((side == 0)[..., None], True, _ONESIDED_EVAL)                 # (N, n, 6)
    finite_st = (np.all(np.isfinite(x0), axis=1) & np.all(np.isfinite(S) | ~used[..., None], axis=(1, 2, 3))
                 & np.all(np.isfinite(G), axis=(1, 2)))
    x0s = np.where(np.isfinite(x0), x0, 0.0)
    Ss = np.where(np.isfinite(S), S, 0.0)
    Ss = np.where(used[..., None], Ss, Ss[:, :, [0, 1, 2, 3, 0, 1]])           # one-sided 4, 5 := 0, 1
    Gs = np.where(np.isfinite(G), G, 0.0)
    c = _columns(x0s, Ss, side, t)
    JA, JB, JF, JK, JP, JM = (np.swapaxes(c[k], 1, 2) for k in "ABFKPM")  # (N, m, n)
    jA = _vol(JA)
    trunc = np.maximum.reduce([np.abs(jA - _vol(J)) for J in (JB, JF, JK, JP, JM)])
    kappa = _kappa(JA)
    s = np.maximum(np.abs(x0s).max(axis=1), np.abs(Ss).max(axis=(1, 2, 3)))
    colnorm = np.linalg.norm(c["A"], axis=2)                                  # (N, n)
    eta = NOISE_C * eps * (s + colnorm.sum(axis=1)) / t
    dA = math.sqrt(m) * eta[:, None] + ROUGH_C * c["rough"]                    # (N, n)
    noise = _noise(JA, dA)
    wp = np.abs(w * pdf)
    err, tol = _tolerance(wp, trunc, kappa, jA, noise, eps, p_in, n)
    val = jA * w * pdf
    residual = val - p_in
    ratio = val / p_in
    # discontinuity tests per axis
    nu = (JUMP_NOISE_C * eps * s / t)[:, None]                               # (N, 1)
    D = c["D"]
    d12 = np.linalg.norm(D[:, :, 1] - D[:, :, 0], axis=2)
    d23 = np.linalg.norm(D[:, :, 2] - D[:, :, 1], axis=2)
    mix = np.linalg.norm(D[:, :, 2] - 5 * D[:, :, 1] + 4 * D[:, :, 0], axis=2)
    disc = mix > RHO_MAX * (d23 + 4 * d12 + nu)
    fk = np.linalg.norm(c["F"] - c["K"], axis=2)
    disc |= (side == 0) & (fk > FK_REL * colnorm + nu)
    disc |= np.linalg.norm(c["far"], axis=2) > 10 * colnorm * 4 * t + 4 * t * nu
    disc = disc.any(axis=1) if n else np.zeros(N, bool)
    if G.shape[1]:
        d = np.where(side == 0, 1.0, side)
        lin = np.einsum("knm,kn->km", c["A"], d)
        e1 = Gs[:, 0] - x0s - t * lin
        e2 = Gs[:, 1] - x0s - 2 * t * lin
        en = np.linalg.norm(e2 - 4 * e1, axis=1)
        disc |= en > RHO_DIAG * (np.linalg.norm(e2, axis=1) + 4 * np.linalg.norm(e1, axis=1)) + nu[:, 0] * t
    status = np.full(N, PASS, dtype=np.int8)
    nonfin = ~finite_st | ~np.isfinite(pdf) | ~np.isfinite(w) | ~np.isfinite(jA) | ~np.isfinite(err)
    fail = ~(np.abs(residual) <= tol)
    unres = ~(tol <= UNRESOLVED_REL * np.abs(p_in)) & (p_in != 0)
    for code, mask in ((FAIL, fail), (UNRESOLVED, unres), (DISCONTINUITY, disc),
                       (PDF_ZERO, (pdf == 0) & (p_in != 0)), (NO_MASS, (p_in == 0) & ~fail),
                       (NONFINITE, nonfin)):
        status[mask] = code
    return {"jac": jA, "residual": residual, "ratio": ratio, "err": err, "tol": tol, "status": status}


def _level(sample_fn: SampleFn, pdf_fn: PdfFn, u: np.ndarray, P: np.ndarray, m: int, t: float,
           eps: float, p_in: np.ndarray, weight_fn: Optional[PdfFn], lazy: bool) -> dict[str, np.ndarray]:
    """Classify points (u, P) at step t; returns the per-point arrays of FDResult plus
    ``cheap`` (PASS decided by stage 1).  ``lazy=False`` evaluates the full stencil
    for every point (the refinement pass)."""
    N, n = u.shape
    off, side = _offsets(u, t)
    central = (side == 0)[..., None]
    first = np.where(central, _STAGE1_CENTRAL, _STAGE1_ONESIDED)                  # (N, n, 6)
    rest = np.where(central, ~_STAGE1_CENTRAL, _ONESIDED_EVAL & ~_STAGE1_ONESIDED)
    S = np.full((N, n, 6, m), np.nan)
    x0 = _call(sample_fn, u, P, m)
    _eval_slots(sample_fn, u, P, m, off, first if lazy else first | rest, S)
    with np.errstate(all="ignore"):
        pdf = _call(pdf_fn, x0, P, None)
        w = np.ones(N) if weight_fn is None else _call(weight_fn, x0, P, None)
        out = _stage1(x0, S, side, pdf, w, p_in, t, eps)
        cheap = out.pop("clean") & lazy
        out["status"] = np.full(N, PASS, dtype=np.int8)
        full = np.flatnonzero(~cheap)
        if len(full):
            if lazy:
                sub = np.zeros_like(first)
                sub[full] = rest[full]
                _eval_slots(sample_fn, u, P, m, off, sub, S)
            G = _diag(sample_fn, u[full], P[full], m, side[full], t)
            res = _classify(x0[full], S[full], G, side[full], pdf[full], w[full], p_in[full], t, eps)
            for k, arr in res.items():
                out[k][full] = arr
    out.update(x=x0, pdf=pdf, cheap=cheap)
    return out


def fd_identity(sample_fn: SampleFn, pdf_fn: PdfFn, u: np.ndarray, params: np.ndarray, *, m: int,
                precision: str = "float64", p_in_fn: Optional[PdfFn] = None,
                weight_fn: Optional[PdfFn] = None, measure: str = "lebesgue",
                stage1: bool = True) -> FDResult:
    """Check sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u) at the points ``u`` (N, n) × ``params`` (N, p).

    ``sample_fn(u (K,n), params (K,p)) -> x (K,m)`` and ``pdf_fn(x, params) -> (K,)``
    are vectorised (they may compute in float32 internally: pass
    ``precision="float32"``).  ``p_in_fn(u, params) -> (K,)`` is the input density (default 1);
    ``weight_fn(x, params) -> (K,)`` the measure density, required for
    ``measure="density"``.  ``measure`` is ``lebesgue`` (m == n), ``surface`` (m > n)
    or ``density`` (m == n).  Points are rounded to the 2^-24 grid (module doc).
    ``stage1=False`` skips the stage-1 shortcut: every point gets the full stencil (the
    reference the two-stage scheme is tested against).
    """
    if precision not in EPS:
        raise ValueError(f"precision must be float64 or float32, not {precision!r}")
    if measure not in ("lebesgue", "surface", "density"):
        raise ValueError(f"unknown measure {measure!r}")
    if measure == "density" and weight_fn is None:
        raise ValueError("measure='density' needs weight_fn")
    u = quantise(np.atleast_2d(np.asarray(u, dtype=float)))
    N, n = u.shape
    P = np.asarray(params, dtype=float).reshape(N, -1)
    if m < n:
        raise ValueError(f"m = {m} outputs < n = {n} inputs: no n-dimensional image")
    if measure == "lebesgue" and m != n:
        raise ValueError("measure='lebesgue' needs m == n (use 'surface')")
    eps, h = EPS[precision], base_step(precision)
    with np.errstate(all="ignore"):
        p_in = np.ones(N) if p_in_fn is None else np.broadcast_to(
            np.asarray(p_in_fn(u, P), dtype=float).reshape(-1), (N,)).copy()
    chunk = max(1, _CHUNK_EVALS // (1 + 6 * n))

    def run(idx: np.ndarray, t: float, lazy: bool) -> dict[str, np.ndarray]:
        parts = [_level(sample_fn, pdf_fn, u[i], P[i], m, t, eps, p_in[i], weight_fn, lazy)
                 for i in np.array_split(idx, max(1, math.ceil(len(idx) / chunk)))]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    out = run(np.arange(N), h, stage1)
    first = out["status"].copy()
    sample_ok = np.all(np.isfinite(out["x"]), axis=1) & np.isfinite(out["pdf"])
    redo = np.flatnonzero((first == DISCONTINUITY) | (first == UNRESOLVED) | ((first == NONFINITE) & sample_ok))
    taken = np.zeros(N, bool)
    if len(redo):
        fine = run(redo, h / REFINE, False)
        take = ~np.isin(fine["status"], (DISCONTINUITY, UNRESOLVED))
        for k, arr in out.items():
            arr[redo[take]] = fine[k][take]
        taken[redo[take]] = True
    evidence = {
        "method": METHOD, "precision": precision, "eps": eps, "steps": [h / 2, h, 2 * h],
        "refined_steps": [h / (2 * REFINE), h / REFINE, 2 * h / REFINE],
        "stencil": "central (u±t/2, u±t, u±2t) or one-sided into the cube (u, u+σt/2..u+4σt)",
        "tolerance": TOLERANCE, "point_grid": "u rounded to multiples of 2^-24",
        "first_pass": {name: int((first == code).sum()) for code, name in STATUS_NAMES.items()},
        "refined": int(taken.sum()), "cheap_pass": int(out["cheap"].sum()), "measure": measure,
    }
    return FDResult(u=u, params=P, x=out["x"], pdf=out["pdf"], jac=out["jac"],
                    residual=out["residual"], ratio=out["ratio"], err=out["err"], tol=out["tol"],
                    status=out["status"], precision=precision, step=h, evidence=evidence, p_in=p_in,
                    stage1=out["cheap"])


def _constant_ratio(res: FDResult) -> Optional[dict[str, Any]]:
    """constant_ratio over the better-resolved half of the resolved points (spread from tol)."""
    st = res.status
    resolved = (st == PASS) | (st == FAIL)
    if not resolved.any():
        return None
    p_in = np.ones(len(st)) if res.p_in is None else np.abs(res.p_in)
    rel = np.where(resolved, res.tol / np.where(p_in > 0, p_in, np.inf), np.inf)
    cut = np.quantile(rel[resolved], 0.5)
    sel = resolved & (rel <= cut)
    spread = max(1e-6, 4.0 * float(rel[sel].max()))
    out = constant_ratio(res.ratio[sel], rel_spread=spread)
    if out is not None and out.get("named") is None:
        out["named"] = name_constant(out["ratio"], rel=min(spread, NAME_REL_MAX))
    return out


def summarise(result: FDResult, *, u_names: Sequence[str], p_names: Sequence[str] = (),
              p_ranges: Sequence[tuple[float, float]] = (), seed: Optional[int] = None,
              generator: Optional[str] = None) -> CheckResult:
    """Verdict and localisation of an :class:`FDResult` (check "identity").

    FAILED if any FAIL, PDF_ZERO or NONFINITE point; VERIFIED if PASS ≥ 90% of the
    points with input mass (NO_MASS points, p_in = 0 and |r| <= tol, hold and are not
    counted); else UNKNOWN.  ``where`` localises FAIL ∪ PDF_ZERO ∪ NONFINITE (values
    x, ratio, residual, status at the worst points) plus ``constant_ratio`` of the
    resolved points.  ``seed``/``generator`` (or the same keys in
    ``result.evidence``) name the point set in the evidence.
    """
    st = result.status
    N = len(st)
    counts = result.counts()
    bad = np.isin(st, BAD)
    n_pass = counts["PASS"]
    with_mass = N - counts["NO_MASS"]
    if bad.any():
        status = Status.FAILED
    elif with_mass and n_pass >= RESOLVED_MIN * with_mass:
        status = Status.VERIFIED
    else:
        status = Status.UNKNOWN
    score = np.where(st == FAIL, np.abs(result.residual) / np.where(result.tol > 0, result.tol, 1e-300),
                     np.where(bad, np.inf, 0.0))
    where = localise(result.u, bad, u_names=u_names, params=result.params, p_names=p_names,
                     p_ranges=p_ranges, score=score,
                     values={"x": result.x, "ratio": result.ratio, "residual": result.residual,
                             "status": st.astype(float)})
    where["constant_ratio"] = _constant_ratio(result)
    for pt in where.get("worst", []):
        pt["status"] = STATUS_NAMES.get(int(pt["status"]), "?")
    evidence = dict(result.evidence)
    evidence.update(points=N, counts=counts, seed=seed if seed is not None else evidence.get("seed"),
                    generator=generator or evidence.get("generator", GENERATOR))
    evidence["resolved_fraction"] = round((n_pass + counts["FAIL"]) / N, 6) if N else 0.0
    if status == Status.FAILED:
        parts = [f"{counts[k]} {k}" for k in ("FAIL", "PDF_ZERO", "NONFINITE") if counts[k]]
        msg = f"identity fails at {int(bad.sum())}/{N} points ({', '.join(parts)})"
        cr = where["constant_ratio"]
        if cr:
            msg += f"; constant ratio {cr['named'] or cr['ratio']}"
        bbox = where.get("bbox") or {}
        if bbox:
            msg += "; bbox " + ", ".join(f"{k} in [{v[0]:g}, {v[1]:g}]" for k, v in bbox.items())
    elif status == Status.VERIFIED:
        msg = f"identity holds at {n_pass}/{N} points ({counts['DISCONTINUITY']} straddle a discontinuity, " \
              f"{counts['UNRESOLVED']} unresolved" + \
              (f", {counts['NO_MASS']} where p_in = 0 and |det J|·w·pdf = 0 within the point's tol (no input mass))" if counts["NO_MASS"] else ")")
    else:
        msg = f"inconclusive: only {n_pass}/{with_mass} points" + (" with input mass" if counts["NO_MASS"] else "") + \
              f" resolved ({counts['DISCONTINUITY']} discontinuity, {counts['UNRESOLVED']} unresolved; " \
              f"need {RESOLVED_MIN:.0%})"
    return CheckResult(check=CheckName.IDENTITY, status=status, method=METHOD, message=msg,
                       evidence=evidence, where=where)


def degenerate_roundoff(res: FDResult, roundoff: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
                        ) -> np.ndarray:
    """Points whose FD Jacobian is exactly degenerate (jac = 0: a stencil column did not move)
    at a finite sample with a finite pdf > 0, where ``roundoff(u, P, x)`` says the sample is
    the reference T(u) to the precision's sqrt(eps) class: the precision cannot resolve
    the map there (a float32 Phong lobe at u1 > 1 - 2^-24 (e+1) gives cos = 1 exactly,
    sin = 0), so those points are UNRESOLVED, not FAIL/NONFINITE."""
    cand = (np.isin(res.status, (FAIL, NONFINITE)) & (res.jac == 0) & np.all(np.isfinite(res.x), axis=1)
            & np.isfinite(res.pdf) & (res.pdf > 0))
    out = np.zeros(len(cand), dtype=bool)
    if cand.any():
        out[cand] = np.asarray(roundoff(res.u[cand], res.params[cand], res.x[cand]), dtype=bool)
    return out


def check_fd(spec: Spec, sample_fn: SampleFn, pdf_fn: PdfFn, *, precision: str = "float64",
             points: int = 2 ** 14, seed: int = 0,
             roundoff: Optional[Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]] = None
             ) -> CheckResult:
    """FD identity check of ``sample_fn``/``pdf_fn`` against ``spec``'s measure and input pdf.

    Points: ``points`` (rounded up to a power of two) scrambled Sobol points over
    u × params (seeded), params mapped linearly to their ranges.  ``roundoff``: see
    :func:`degenerate_roundoff` (check-impl passes "x is the spec's T(u) to 8·sqrt(eps)").
    """
    t0 = time.perf_counter()
    u, P = input_param_points(spec, points, seed)
    res = fd_identity(sample_fn, pdf_fn, u, P, m=spec.m, precision=precision,
                      p_in_fn=compiled(spec).input_pdf, weight_fn=compiled(spec).density,
                      measure=spec.measure.kind)
    if roundoff is not None:
        ro = degenerate_roundoff(res, roundoff)
        res.status[ro] = UNRESOLVED
        res.evidence["roundoff_unresolved"] = int(ro.sum())
        res.evidence["roundoff_rule"] = ("jac = 0 at a finite sample with pdf > 0 that equals the spec's "
                                         "T(u) to 8*sqrt(eps): the precision cannot resolve J there")
    out = summarise(res, u_names=[str(s) for s in spec.inputs], p_names=[p.name for p in spec.params],
                    p_ranges=[(p.lo_f, p.hi_f) for p in spec.params], seed=seed, generator=GENERATOR)
    out.seconds = time.perf_counter() - t0
    return out
