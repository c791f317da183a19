"""Numerical checks of a spec: the pointwise identity (QMC + mpmath) and normalisation (RQMC).

``check_identity`` evaluates the exact ratio ``q(u) = sqrt(det JᵀJ) w pdf / p_in``
(``derive.Derivation.ratio``) in float64 at scrambled Sobol points of inputs x
params.  Points with ``|q - 1| > rtol`` or a non-finite q, plus the worst
``mp_points`` of the rest, are re-evaluated with mpmath at D and 2D digits
(decimal literals taken as exact decimals): a point FAILS only when the 2D-digit
value satisfies ``|q - 1| > 10**-(D-20)`` and both precisions agree on q to 1%
of that deviation (else the precision is doubled once more; still unstable:
UNRESOLVED).  A point whose q is non-finite even in mpmath is an isolated
singularity (not a failure) when the identity holds at high precision at four
points 1e-6 away in two random directions; otherwise it fails.

Where the input density vanishes, q = 0/0 and the identity is its residual form
``sqrt(det JᵀJ) w pdf = p_in = 0``: a point with p_in = 0 and
``|sqrt(det JᵀJ) w pdf| <= rtol·s`` in float64 (s = max(1, largest |p_in| at the points))
carries no input mass and holds (class NO_MASS, not a candidate); the first
``mp_points`` of them in Sobol order are re-evaluated at 2D digits, where
``|p_in| > 10**-(D-20)·s`` sends the point to the ratio rule above and a left side
above that bound fails it.  A candidate whose q is not finite in mpmath gets the same
2D-digit test before the singularity rule (float64 may round a left side of exactly 0 off
0), so p_in = 0 with a nonzero left side fails.

Float candidates beyond ``mp_cap`` are not all re-evaluated: the verdict is then
decided on a power-of-two prefix of the Sobol points (every outcome there
known), over which failures are localised with unbiased failing fractions.

``check_normalisation`` estimates ``∫_support pdf dμ`` with randomised QMC
(independent scrambles of ``domains.sample_support``, plain and smoothstep-warped)
at a few param vectors and compares it with 1 within a Student-t band of the
replicate standard error.

``progress(done, total)`` is called as work completes; ``total`` grows once the
mpmath set is known (float phase: N; then N + number re-evaluated).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import mpmath
import numpy as np

from .derive import Derivation
from .compiled import compiled, lambdify_mp, vectorise
from . import domains
from .domains import sample_support
from .localise import constant_ratio, localise, name_constant
from .model import CheckResult, Spec
from .qmc import band_factor, input_param_points, param_grid, replicate_seeds
from .results import CheckName, Status

GENERATOR = "scrambled Sobol (scipy.stats.qmc)"

# point classes of ``identity_at``
OK, FAIL, ROUNDOFF, SINGULAR, UNRESOLVED, UNCHECKED, NO_MASS = 0, 1, 2, 3, 4, 5, 6
CLASS_NAMES = {OK: "ok", FAIL: "fail", ROUNDOFF: "roundoff", SINGULAR: "singular",
               UNRESOLVED: "unresolved", UNCHECKED: "unchecked", NO_MASS: "no_input_mass"}

_CHUNK = 1024
_NEIGHBOUR_STEP = 1e-6


def _mp_value(fn: Callable[..., Any], vals: Sequence[float], dps: int) -> Optional[mpmath.mpf]:
    """fn at the exact binary values ``vals`` with ``dps`` digits; None if not a finite real."""
    with mpmath.workdps(dps):
        try:
            r = fn(*[mpmath.mpf(float(v)) for v in vals])
        except (ZeroDivisionError, ValueError, OverflowError, TypeError, ArithmeticError):
            return None
        if isinstance(r, mpmath.mpc):
            if abs(r.imag) > mpmath.mpf(10) ** (-(dps // 2)) * max(1, abs(r.real)):
                return None
            r = r.real
        try:
            r = mpmath.mpf(r)
        except (TypeError, ValueError):
            return None
        return r if mpmath.isfinite(r) else None


def _stable(lo: Optional[mpmath.mpf], hi: Optional[mpmath.mpf], D: int,
            tol: mpmath.mpf) -> Optional[int]:
    """OK/FAIL if ``lo`` and ``hi`` (higher precision) agree to max(tol, 1% of |hi-1|)."""
    if lo is None or hi is None:
        return None
    with mpmath.workdps(4 * D):
        dev = abs(hi - 1)
        if abs(lo - hi) > max(tol, dev / 100):
            return None
        return OK if dev <= tol else FAIL


def _classify_mp(fn: Callable[..., Any], vals: Sequence[float], D: int,
                 tol: mpmath.mpf) -> tuple[int, Optional[float]]:
    """(class, ratio) of one point by mpmath at D and 2D digits, then 4D if they disagree.

    OK / FAIL when two successive precisions agree (see ``_stable``); SINGULAR
    when the ratio is not a finite real at 2D and 4D digits; else UNRESOLVED.
    """
    r1, r2 = _mp_value(fn, vals, D), _mp_value(fn, vals, 2 * D)
    cls = _stable(r1, r2, D, tol)
    if cls is not None:
        return cls, float(r2)
    r4 = _mp_value(fn, vals, 4 * D)
    if r2 is None and r4 is None:
        return SINGULAR, None
    cls = _stable(r2, r4, D, tol)
    if cls is not None:
        return cls, float(r4)
    return UNRESOLVED, (float(r4) if r4 is not None else None)


@dataclass
class IdentityPoints:
    """Per-point outcome of the identity at points (u, P).

    ``float_ratio`` the float64 ratio; ``ratio`` the best value known (mpmath
    where re-evaluated); ``status`` one of OK, FAIL, ROUNDOFF (float deviated or
    was non-finite, mpmath says the identity holds), SINGULAR (isolated
    non-finite point), UNRESOLVED, UNCHECKED (a float candidate beyond the
    mpmath cap), NO_MASS (p_in = 0 and the left side 0: module doc); ``mp_checked``
    which points mpmath evaluated; every point of the prefix ``[:decided]`` has a
    known outcome (no UNCHECKED there); ``p_in`` the float64 input density.
    """

    float_ratio: np.ndarray
    ratio: np.ndarray
    status: np.ndarray
    mp_checked: np.ndarray
    mp_tolerance: float
    decided: int
    p_in: np.ndarray


def _select_mp(dev: np.ndarray, finite: np.ndarray, rtol: float, mp_points: int,
               cap: int) -> tuple[np.ndarray, int]:
    """Indices to re-evaluate in mpmath, and the length L of the fully decided prefix.

    Every float candidate (|q-1| > rtol or non-finite) among the first L points is
    re-evaluated, L the largest of N, N/2, N/4, ... with at most ``cap`` of them
    (a power-of-two prefix of a Sobol sequence is itself balanced, so failing
    fractions over it are unbiased); plus the ``mp_points`` worst candidates and
    the ``mp_points`` worst non-candidates anywhere.
    """
    N = len(dev)
    flagged = ~finite | (dev > rtol)
    L = N
    while L > 1 and int(flagged[:L].sum()) > cap:
        L = (L + 1) // 2
    order = np.argsort(-np.where(finite, dev, np.inf), kind="stable")
    worst_flag = order[flagged[order]][:mp_points]
    worst_quiet = order[~flagged[order]][:mp_points]
    idx = np.unique(np.concatenate([np.flatnonzero(flagged[:L]), worst_flag, worst_quiet]).astype(int))
    return idx, L


def identity_at(spec: Spec, deriv: Derivation, u: np.ndarray, P: np.ndarray, *,
                rtol: float = 1e-9, mp_digits: int = 50, mp_points: int = 64,
                mp_cap: int = 512, seed: int = 0,
                progress: Optional[Callable[[int, int], None]] = None) -> IdentityPoints:
    """Classify the identity q(u, P) = 1 at the given points (see module doc).

    Give the points in Sobol order: when more than ``mp_cap`` are float
    candidates, only a power-of-two prefix is decided in full (``decided``).
    """
    D = max(int(mp_digits), 50)
    syms = tuple(spec.inputs) + spec.param_symbols
    u = np.asarray(u, float).reshape(-1, spec.n)
    N = len(u)
    cols = np.hstack([u, np.asarray(P, float).reshape(N, -1)])
    f = vectorise(deriv.ratio, syms)
    q = np.empty(N)
    for a in range(0, N, _CHUNK):
        q[a:a + _CHUNK] = f(cols[a:a + _CHUNK])
        if progress:
            progress(min(a + _CHUNK, N), N)
    with np.errstate(all="ignore"):
        pin = np.broadcast_to(np.asarray(vectorise(deriv.p_in, syms)(cols), float), (N,))
    no_mass, scale = _no_input_mass(deriv, syms, cols, q, pin, rtol)
    finite = np.isfinite(q) | no_mass
    dev = np.where(np.isfinite(q), np.abs(q - 1.0), np.where(no_mass, 0.0, np.inf))
    idx, L = _select_mp(dev, finite, rtol, mp_points, mp_cap)
    status = np.where(no_mass, NO_MASS, np.where(finite & (dev <= rtol), OK, UNCHECKED)).astype(int)
    best = q.copy()
    checked = np.zeros(N, dtype=bool)
    fmp = lambdify_mp(deriv.ratio, syms)
    tol = mpmath.mpf(10) ** (-(D - 20))
    rng = np.random.default_rng(seed)
    idx = [i for i in idx if not no_mass[i]]
    mass_fns: list = []    # mpmath p_in and left side, printed at the first point that needs them

    def mass_class(vals: np.ndarray) -> int:
        if not mass_fns:
            mass_fns.extend([lambdify_mp(deriv.p_in, syms), lambdify_mp(deriv.residual, syms)])
        return _confirm_no_mass(mass_fns[0], mass_fns[1], vals, 2 * D, tol * scale)
    for i in np.flatnonzero(no_mass)[:mp_points]:
        checked[i] = True
        status[i] = mass_class(cols[i])
        if status[i] == UNCHECKED:    # p_in is not 0 at high precision: the ratio rule
            idx.append(int(i))
    for j, i in enumerate(idx):
        cls, val = _classify_mp(fmp, cols[i], D, tol)
        if cls == SINGULAR and not deriv.p_in.is_number:
            cls = mass_class(cols[i])     # 0/0 where float64 rounded the left side off 0
            cls = SINGULAR if cls == UNCHECKED else cls
        if cls == SINGULAR:
            cls = _neighbours(fmp, cols[i], spec.n, D, tol, rng)
        elif cls == OK and not (finite[i] and dev[i] <= rtol):
            cls = ROUNDOFF
        status[i] = cls
        checked[i] = True
        if val is not None:
            best[i] = val
        if progress:
            progress(N + j + 1, N + len(idx))
    return IdentityPoints(float_ratio=q, ratio=best, status=status, mp_checked=checked,
                          mp_tolerance=float(tol), decided=L, p_in=pin)


def _no_input_mass(deriv: Derivation, syms: tuple, cols: np.ndarray, q: np.ndarray, pin: np.ndarray,
                   rtol: float) -> tuple[np.ndarray, float]:
    """(points where q is not finite because p_in (``pin``) = 0 and |sqrt(det JᵀJ)·w·pdf| <=
    rtol·scale in float64, scale) with scale = max(1, the largest finite |p_in| at the points)."""
    bad = ~np.isfinite(q)
    out = np.zeros(len(q), dtype=bool)
    if not bad.any() or deriv.p_in.is_number:
        return out, 1.0
    fin = np.isfinite(pin)
    scale = max(1.0, float(np.max(np.abs(pin[fin]))) if fin.any() else 1.0)
    zero = np.flatnonzero(bad & (pin == 0))
    if len(zero):
        with np.errstate(all="ignore"):
            lhs = np.broadcast_to(np.asarray(vectorise(deriv.residual, syms)(cols[zero]), float), (len(zero),))
        out[zero[np.abs(lhs) <= rtol * scale]] = True
    return out, scale


def _confirm_no_mass(fpin: Callable[..., Any], flhs: Callable[..., Any], vals: np.ndarray, dps: int,
                     atol: mpmath.mpf) -> int:
    """With ``dps`` digits at the exact binary ``vals``: NO_MASS if |p_in| (``fpin``) and
    |sqrt(det JᵀJ)·w·pdf − p_in| (``flhs``) are both <= ``atol``; FAIL if p_in is and the left side
    is not; UNCHECKED (for the ratio rule) if |p_in| > atol."""
    pin = _mp_value(fpin, vals, dps)
    if pin is None or abs(pin) > atol:
        return UNCHECKED
    lhs = _mp_value(flhs, vals, dps)
    return NO_MASS if lhs is not None and abs(lhs) <= atol else FAIL


def _neighbours(fmp: Callable[..., Any], vals: np.ndarray, n: int, D: int,
                tol: mpmath.mpf, rng: np.random.Generator) -> int:
    """SINGULAR if the identity holds (mpmath) at 4 points 1e-6 away in u, else FAIL."""
    for _ in range(2):
        d = rng.normal(size=n)
        d /= np.linalg.norm(d)
        for sgn in (1.0, -1.0):
            w = np.array(vals, dtype=float)
            w[:n] = np.clip(w[:n] + sgn * _NEIGHBOUR_STEP * d, 1e-12, 1 - 1e-12)
            cls, _ = _classify_mp(fmp, w, D, tol)
            if cls != OK:
                return FAIL
    return SINGULAR


def _point(spec: Spec, u: np.ndarray, P: np.ndarray, i: int) -> dict[str, Any]:
    out: dict[str, Any] = {"u": {s.name: float(f"{u[i, k]:.8g}") for k, s in enumerate(spec.inputs)}}
    if spec.params:
        out["params"] = {p.name: float(f"{P[i, k]:.8g}") for k, p in enumerate(spec.params)}
    return out


def check_identity(spec: Spec, deriv: Derivation, *, points: int = 4096, seed: int = 0,
                   rtol: float = 1e-9, mp_digits: int = 50, mp_points: int = 64,
                   mp_cap: int = 512,
                   progress: Optional[Callable[[int, int], None]] = None) -> CheckResult:
    """QMC check of ``deriv.ratio == 1`` at ``pow2_at_least(points)`` Sobol points of
    inputs x params (see module doc); FAILED with a localisation, else VERIFIED, or
    UNKNOWN when a float candidate could not be settled in mpmath."""
    t0 = time.perf_counter()
    u, P = input_param_points(spec, points, seed)
    N = len(u)
    res = identity_at(spec, deriv, u, P, rtol=rtol, mp_digits=mp_digits, mp_points=mp_points,
                      mp_cap=mp_cap, seed=seed, progress=progress)
    D = max(int(mp_digits), 50)
    st, q = res.status, res.ratio
    fail = st == FAIL
    finite_f = np.isfinite(res.float_ratio)
    with np.errstate(invalid="ignore"):    # q = ±inf where p_in = 0: not a residual, dropped below
        residual = (q - 1.0) * res.p_in
    fin = np.isfinite(residual)
    counts = {CLASS_NAMES[c]: int((st == c).sum()) for c in CLASS_NAMES}
    nonfin_idx = np.flatnonzero(~finite_f)
    evidence: dict[str, Any] = {
        "points": N, "generator": GENERATOR, "seed": seed,
        "float_tolerance": rtol,
        "precision": (f"float64, worst {int(res.mp_checked.sum())} re-evaluated with mpmath "
                      f"at {D} and {2 * D} digits"),
        "mp_tolerance": res.mp_tolerance,
        "mp_rule": (f"a point fails if |ratio-1| > {res.mp_tolerance:.0e} at {2 * D} digits and the "
                    f"{D}- and {2 * D}-digit ratios agree to 1% of |ratio-1|"),
        "max_abs_residual": float(np.max(np.abs(residual[fin]))) if fin.any() else None,
        "float_candidates": int((finite_f & (np.abs(res.float_ratio - 1) > rtol)).sum()),
        "nonfinite": int(len(nonfin_idx)),
        "roundoff_only": counts["roundoff"],
        "singular_isolated": counts["singular"],
        "unresolved": counts["unresolved"],
        "unchecked": counts["unchecked"],
        "failing": counts["fail"],
        "decided_prefix": res.decided,
    }
    if counts["no_input_mass"]:
        evidence["no_input_mass"] = counts["no_input_mass"]
        evidence["no_input_mass_rule"] = (
            f"p_in = 0 and |sqrt(det JᵀJ)·w·pdf| <= {rtol:g}·max(1, max|p_in|) in float64 (the residual form "
            f"holds, no input mass); the first {mp_points} such points re-evaluated with mpmath at {2 * D} "
            f"digits, within {res.mp_tolerance:.0e}·max(1, max|p_in|)")
    if len(nonfin_idx):
        evidence["nonfinite_examples"] = [
            dict(_point(spec, u, P, int(i)), outcome=CLASS_NAMES[int(st[i])]) for i in nonfin_idx[:5]]
    if fail.any():
        T = compiled(spec).T(u, P)
        score = np.where(np.isfinite(q), np.abs(q - 1.0), np.inf)
        keep = np.arange(N) < res.decided   # a balanced prefix with every outcome known
        where = localise(u[keep], fail[keep], u_names=[s.name for s in spec.inputs], params=P[keep],
                         p_names=[p.name for p in spec.params],
                         p_ranges=[(p.lo_f, p.hi_f) for p in spec.params], score=score[keep],
                         values={"x": T[keep], "ratio": q[keep], "residual": residual[keep]})
        if res.decided < N:
            where["localised_over"] = (f"the first {res.decided} of {N} Sobol points (all decided); "
                                       f"{counts['unchecked']} later float candidates not re-evaluated")
        const = constant_ratio(q)
        if const is not None:
            where["constant_ratio"] = const
        zero = int((fail & (q == 0)).sum())
        if zero:
            where["pdf_zero"] = zero
        if res.decided < N:
            msg = (f"identity fails at {int(fail[:res.decided].sum())} of the first {res.decided} "
                   f"of {N} points (all decided)")
        else:
            msg = f"identity fails at {int(fail.sum())} of {N} points"
        if const is not None:
            msg += f"; constant ratio {const['ratio']}" + (f" = {const['named']}" if const["named"] else "")
        if zero:
            msg += f"; pdf is 0 at {zero} sample(s)"
        if counts["unchecked"]:
            msg += f"; {counts['unchecked']} later float candidates not re-evaluated"
        status, result_where = Status.FAILED, where
    elif counts["unresolved"] or counts["unchecked"]:
        status, result_where = Status.UNKNOWN, None
        msg = (f"{counts['unresolved']} points unresolved at {4 * D} digits, "
               f"{counts['unchecked']} float candidates not re-evaluated")
    else:
        status, result_where = Status.VERIFIED, None
        empty = counts["no_input_mass"]
        msg = (f"ratio = 1 at all {N - empty} points" + (" with input mass" if empty else "")
               + f" (float64 within {rtol:g}, mpmath-confirmed otherwise)")
        if counts["singular"]:
            msg += f"; {counts['singular']} isolated singular point(s)"
        if empty:
            msg += (f"; {empty} point(s) where p_in = 0 and |det J|·w·pdf = 0 within {rtol:g}·max(1, max|p_in|) "
                    "(no input mass)")
    return CheckResult(check=CheckName.IDENTITY, status=status, method="qmc", message=msg,
                       evidence=evidence, where=result_where, seconds=time.perf_counter() - t0)


def check_sign(spec: Spec, deriv: Derivation, *, points: int = 4096, seed: int = 0,
               mp_digits: int = 50, mp_points: int = 64) -> CheckResult:
    """QMC check of ``w·pdf(T(u)) >= 0`` at the identity's Sobol points of inputs x params.

    A point fails when its float64 value is negative and the ``mp_digits``-digit mpmath value
    at the same exact binary inputs is negative too (so round-off of a pdf that vanishes on
    a boundary is never a failure); candidates beyond ``mp_points`` leave the check UNKNOWN
    unless some point already failed.
    """
    t0 = time.perf_counter()
    u, P = input_param_points(spec, points, seed)
    N = len(u)
    syms = tuple(spec.inputs) + spec.param_symbols
    expr = deriv.weight * deriv.pdf_at_T
    cols = np.hstack([u, P])
    val = vectorise(expr, syms)(cols)
    cand = np.flatnonzero(np.isfinite(val) & (val < 0))
    fmp = lambdify_mp(expr, syms)
    confirmed = np.zeros(N, dtype=bool)
    # re-evaluate candidates spread over the whole set, most negative first within each stride
    for i in cand[np.linspace(0, len(cand) - 1, min(len(cand), mp_points)).astype(int)] if len(cand) else ():
        v = _mp_value(fmp, cols[i], mp_digits)
        confirmed[i] = v is not None and v < 0
    scale = float(np.median(np.abs(val[np.isfinite(val)]))) if np.isfinite(val).any() else 0.0
    # where: confirmed points and float values far below round-off of the pdf's own scale
    fail = confirmed | (np.isfinite(val) & (val < -1e-9 * scale)) if confirmed.any() else confirmed
    evidence: dict[str, Any] = {"points": N, "generator": GENERATOR, "seed": seed,
                                "precision": (f"float64; negative values re-evaluated with mpmath at "
                                              f"{mp_digits} digits (at most {mp_points})"),
                                "float_candidates": int(len(cand))}
    if fail.any():
        where = localise(u, fail, u_names=[s.name for s in spec.inputs], params=P,
                         p_names=[p.name for p in spec.params],
                         p_ranges=[(p.lo_f, p.hi_f) for p in spec.params], score=-val,
                         values={"x": compiled(spec).T(u, P), "pdf": val})
        return CheckResult(check=CheckName.SIGN, status=Status.FAILED, method="qmc",
                           message=(f"pdf(T(u)) < 0 at {int(fail.sum())} of {N} points (float64; "
                                    f"{int(confirmed.sum())} of {min(len(cand), mp_points)} re-evaluated "
                                    f"at {mp_digits} digits confirmed negative)"),
                           evidence=evidence, where=where, seconds=time.perf_counter() - t0)
    status = Status.UNKNOWN if len(cand) > mp_points else Status.VERIFIED
    msg = (f"pdf(T(u)) >= 0 at all {N} points" if status == Status.VERIFIED else
           f"{len(cand) - mp_points} negative float values not re-evaluated")
    return CheckResult(check=CheckName.SIGN, status=status, method="qmc", message=msg,
                       evidence=evidence, seconds=time.perf_counter() - t0)


RESCUE_DIGITS = 20
RESCUE_POINTS = 2 ** 16
"""A spec pdf that is not finite in float64 at a support point (``exp(-x)/(1+exp(-x))**2`` far
in a tail is inf/inf) is re-evaluated there with mpmath, whose exponent range is unbounded, at
RESCUE_DIGITS digits, at most RESCUE_POINTS points per check; only a value that is not finite
there either (or beyond the cap) is a defect of the pdf."""


class _Rescue:
    """The mpmath re-evaluation of a spec pdf at points where float64 is not finite."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.fn: Optional[Callable[..., Any]] = None   # compiled at the first non-finite value
        self.tried = self.finite = 0

    def __call__(self, f: np.ndarray, x: np.ndarray, pv: np.ndarray, idx: np.ndarray) -> None:
        """Replace ``f[i]`` by the high-precision value for i in ``idx`` (up to the cap)."""
        for i in idx[: max(0, RESCUE_POINTS - self.tried)]:
            if self.fn is None:
                self.fn = lambdify_mp(self.spec.pdf, tuple(self.spec.outputs) + self.spec.param_symbols)
            self.tried += 1
            v = _mp_value(self.fn, list(x[i]) + list(pv), RESCUE_DIGITS)
            if v is not None and math.isfinite(float(v)):
                f[i] = float(v)
                self.finite += 1


def _rqmc(spec: Spec, pdf: Callable[[np.ndarray, np.ndarray], np.ndarray], pv: np.ndarray,
          points: int, seeds: Sequence[int], warp: bool, bad_points: list,
          rescue: Optional[_Rescue] = None) -> dict[str, Any]:
    """Replicate estimates of ∫ pdf dμ at params ``pv``: mean, se and pdf defects (non-finite
    float values re-evaluated by ``rescue`` first, when given)."""
    vals, nonfinite, negative, N = [], 0, 0, 0
    for s in seeds:
        S = sample_support(spec, pv, points, s, warp=warp, cells=False)   # the integral needs no cell ids
        N = len(S.x)
        with np.errstate(all="ignore"):
            f = np.array(pdf(S.x, np.broadcast_to(pv, (N, len(pv)))), dtype=float).reshape(N)
        if rescue is not None:
            rescue(f, S.x, pv, np.flatnonzero(S.inside & ~np.isfinite(f)))
        nf = S.inside & ~np.isfinite(f)
        nonfinite += int(nf.sum())
        negative += int((S.inside & (f < 0)).sum())
        for i in np.flatnonzero(nf)[: max(0, 3 - len(bad_points))]:
            bad_points.append({"x": [float(f"{v:.8g}") for v in S.x[i]],
                               "params": [float(f"{v:.8g}") for v in pv]})
        vals.append(float(np.sum(np.where(S.inside & np.isfinite(f), f, 0.0) * S.weight)))
    I = float(np.mean(vals))
    se = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.inf
    return {"I": I, "se": se, "nonfinite": nonfinite, "negative": negative, "N": N}


def check_normalisation(spec: Spec, *, pdf_fn: Optional[Callable[[np.ndarray, np.ndarray], np.ndarray]] = None,
                        points: int = 2 ** 13, seed: int = 0, replicates: int = 16,
                        param_sets: int = 4, z: float = 5.0, resolution: float = 2e-2,
                        progress: Optional[Callable[[int, int], None]] = None) -> CheckResult:
    """RQMC estimate of I = ∫_support pdf dμ at ``param_grid(spec, param_sets, seed)``.

    Per param vector, two unbiased estimators, each the mean of ``replicates``
    independent scrambles (seeds from ``qmc.replicate_seeds``) of
    ``sample_support``: plain (exact for constants, best for smooth pdfs) and
    ``warp=True`` (finite variance for boundary singularities such as 1/√x).
    Each has I, se = std/sqrt(r) and the band |I - 1| <= k se + 1e-9, with ``z`` a
    normal-equivalent confidence: se is itself estimated from r replicates, so k
    is the Student-t (r-1 dof) quantile of the same tail (k = 8.27 for z = 5, r = 16;
    17.1 for r = 8, which is why 16 replicates of 2**13 points beat 8 of 2**14).
    FAILED if both estimators exclude 1 at some param vector, or the pdf is
    non-finite at a point of the support; VERIFIED if at every param vector one
    estimator includes 1 with k se <= ``resolution``; else UNKNOWN.  Points outside
    ``where`` count with pdf 0.  ``pdf_fn(x (N, m), params (N, p)) -> (N,)``
    defaults to the spec's own pdf (``compiled``).
    """
    t0 = time.perf_counter()
    pdf = pdf_fn or compiled(spec).pdf
    grid = param_grid(spec, param_sets, seed)
    seeds = replicate_seeds(seed, replicates)
    k = band_factor(z, len(seeds))
    rows, failing, noisy, bad_points = [], [], [], []
    N = 0
    rescue = _Rescue(spec) if pdf_fn is None else None   # the spec's own pdf has an exact form
    for j, pv in enumerate(grid):
        est = {}
        for name, warp in (("plain", False), ("warped", True)):
            est[name] = _rqmc(spec, pdf, pv, points, seeds, warp, bad_points, rescue)
        N = est["plain"]["N"]
        excl = {nm: abs(e["I"] - 1.0) > k * e["se"] + 1e-9 for nm, e in est.items()}
        ok = [nm for nm, e in est.items() if not excl[nm] and k * e["se"] <= resolution]
        pick = ok[0] if ok else min(est, key=lambda nm: est[nm]["se"])
        nonfinite = est["plain"]["nonfinite"] + est["warped"]["nonfinite"]
        row = {"params": {p.name: float(f"{v:.8g}") for p, v in zip(spec.params, pv)},
               "integral": float(f"{est[pick]['I']:.10g}"), "se": float(f"{est[pick]['se']:.3g}"),
               "estimator": pick,
               "estimators": {nm: {"integral": float(f"{e['I']:.10g}"), "se": float(f"{e['se']:.3g}")}
                              for nm, e in est.items()},
               "nonfinite_pdf": nonfinite,
               "negative_pdf": est["plain"]["negative"] + est["warped"]["negative"]}
        rows.append(row)
        if all(excl.values()) or nonfinite:
            failing.append(dict(row, named=name_constant(est[pick]["I"]),
                                excess=float(f"{est[pick]['I'] - 1.0:.6g}")))
        elif not ok:
            noisy.append(row)
        if progress:
            progress(j + 1, len(grid))
    evidence = {"points": N, "replicates": len(seeds), "generator": GENERATOR, "seed": seed,
                "z": z, "t_quantile": float(f"{k:.4g}"),
                "tolerance": (f"|I-1| <= {k:.4g}*se + 1e-9 (Student-t, {len(seeds) - 1} dof, "
                              f"tail of normal z={z})"),
                "resolution": resolution, "quadrature": domains.of(spec).quadrature,
                "precision": ("float64" if pdf_fn is not None else
                              f"float64; a pdf value not finite in float64 re-evaluated with mpmath at "
                              f"{RESCUE_DIGITS} digits (at most {RESCUE_POINTS} points)"),
                "domain": spec.support.domain,
                "param_sets": rows, "max_se": max(r["se"] for r in rows)}
    evidence["bound"] = float(f"{k * evidence['max_se']:.3g}")
    if rescue is not None and rescue.tried:
        evidence["reevaluated"] = {"points": rescue.tried, "finite": rescue.finite}
    if failing:
        worst = max(failing, key=lambda r: abs(r["excess"]))
        msg = (f"∫ pdf dμ = {worst['integral']} ± {worst['se']} (not 1)"
               + (f" = {worst['named']}" if worst["named"] and not worst["nonfinite_pdf"] else "")
               + (f" at params {worst['params']}" if spec.params else ""))
        if any(r["nonfinite_pdf"] for r in failing):
            msg += f"; pdf is not finite at {sum(r['nonfinite_pdf'] for r in failing)} support points"
        where: Optional[dict[str, Any]] = {"param_sets": failing}
        if bad_points:
            where["nonfinite_examples"] = bad_points
        status = Status.FAILED
    elif noisy:
        status, where = Status.UNKNOWN, None
        msg = (f"integral not resolved to {resolution} at {len(noisy)} param vector(s) "
               f"(max se {evidence['max_se']:.2g}, k = {k:.3g})")
    else:
        status, where = Status.VERIFIED, None
        msg = (f"∫ pdf dμ = 1 ± {k * evidence['max_se']:.2g} ({k:.3g} se) at {len(rows)} "
               f"param vector(s)")
    return CheckResult(check=CheckName.NORMALISATION, status=status, method="rqmc", message=msg,
                       evidence=evidence, where=where, seconds=time.perf_counter() - t0)
