"""Numeric round trip T⁻¹(T(u)) = u: a claimed inverse, checked at QMC points.

A correct inverse returns u itself (in [0, 1)), so no wrap-around is forgiven:
an inverse that returns u2 - 1 or u2 + 1 near a seam fails there.  The tolerance
respects the precision of the sampler's output: a round trip through T and T⁻¹
loses about cond·eps, so the default is ``sqrt(eps)`` per coordinate (1.5e-8 for
float64 outputs, 3.5e-4 for float32), which allows a condition number up to
1/sqrt(eps) while any real inverse bug (a wrong branch, a missing ``mod 1``, a
swapped coordinate) is off by O(1).  For a float32 sampler the reference u is the
float32-rounded input it actually saw.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Optional

import numpy as np

from . import qmc
from .compiled import compiled
from .coverage import SampleFn
from .localise import localise, rounded
from .model import CheckResult, Spec
from .results import CheckName, Status

InverseFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def check_inverse_numeric(spec: Spec, *, inverse_fn: Optional[InverseFn] = None,
                          sample_fn: Optional[SampleFn] = None, points: int = 4096, seed: int = 0,
                          tol: Optional[float] = None) -> CheckResult:
    """max_i |T⁻¹(T(u))_i - u_i| <= tol at scrambled Sobol points over u × params.

    ``tol`` defaults to sqrt(eps) of the sampler's output precision (module doc).  A point
    fails if the round trip is off by more than ``tol`` in any coordinate or is not
    finite; failures are localised over u and params.  SKIPPED when there is no inverse.
    """
    t0 = time.perf_counter()
    inverse_fn = inverse_fn or compiled(spec).inverse
    if inverse_fn is None:
        return CheckResult(check=CheckName.INVERSE, status=Status.SKIPPED, method="qmc",
                           message="no inverse declared", seconds=time.perf_counter() - t0)
    sample_fn = sample_fn or compiled(spec).T
    u, P = qmc.input_param_points(spec, points, seed)
    raw = np.asarray(sample_fn(u, P))
    dtype = raw.dtype if raw.dtype in (np.float32, np.float64) else np.dtype(np.float64)
    eps = float(np.finfo(dtype).eps)
    tol_used = math.sqrt(eps) if tol is None else float(tol)
    u_seen = u.astype(dtype).astype(float)        # the input a float32 sampler really received
    valid = np.all(u_seen < 1.0, axis=1)          # a float32 cast may round u up to 1.0
    x = raw.astype(float).reshape(len(u), spec.m)
    with np.errstate(all="ignore"):
        u_hat = np.asarray(inverse_fn(x, P), dtype=float).reshape(len(u), spec.n)
        err = np.max(np.abs(u_hat - u_seen), axis=1)
    nonfinite = ~np.all(np.isfinite(u_hat), axis=1) | ~np.all(np.isfinite(x), axis=1)
    bad = valid & (nonfinite | ~(err <= tol_used))
    evidence: dict[str, Any] = {
        "points": int(len(u)), "generator": "scrambled Sobol over u x params", "seed": seed,
        "tolerance": tol_used, "tolerance_rule": "max_i |T^-1(T(u))_i - u_i| <= tol; default sqrt(eps)",
        "precision": str(dtype), "excluded_u_rounded_to_1": int((~valid).sum()),
        "max_error": rounded(float(np.max(np.where(valid & ~nonfinite, err, 0.0), initial=0.0)), 4),
        "nonfinite": int((valid & nonfinite).sum()),
    }
    if not bad.any():
        return CheckResult(check=CheckName.INVERSE, status=Status.VERIFIED, method="qmc",
                           message=f"T^-1(T(u)) = u to {tol_used:.2g} at {int(valid.sum())} points",
                           evidence=evidence, seconds=time.perf_counter() - t0)
    where = localise(u, bad, u_names=[s.name for s in spec.inputs], params=P,
                     p_names=[p.name for p in spec.params],
                     p_ranges=[(p.lo_f, p.hi_f) for p in spec.params],
                     score=np.where(np.isfinite(err), err, np.inf),
                     values={"x": x, "u_hat": u_hat})
    w = where["worst"][0]
    return CheckResult(check=CheckName.INVERSE, status=Status.FAILED, method="qmc",
                       message=(f"T^-1(T(u)) != u at {int(bad.sum())} of {len(u)} points "
                                f"(tol {tol_used:.2g}); worst: u={w['u']} gives x={w['x']} "
                                f"and T^-1(x)={w['u_hat']}"),
                       evidence=evidence, where=where, seconds=time.perf_counter() - t0)
