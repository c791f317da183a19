"""prove's normalisation by the change of variables, for a sampler whose identity and inverse hold.

If ``sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u)`` almost everywhere and T has a left inverse
(so T is injective), then ``∫_{T(U)} pdf dμ = ∫_U p_in du = 1`` exactly.  With the pdf
taken as 0 off the support,

    ∫_support pdf dμ = 1 - lost + stray,
    lost  = P_u(T(u) ∉ support)              (image mass the support cuts away),
    stray = ∫_{support \\ T(U)} pdf dμ        (pdf mass where T never goes),

and both are estimated by randomised QMC: ``lost`` over u (independent Sobol
scrambles, weighted by p_in), ``stray`` over the support with the inverse deciding
``x ∉ T(U)`` (``stray_mass``).  For a correct spec both are exactly 0 (se 0), so the
check resolves pdfs that plain RQMC over the support cannot (peaks, integrable
singularities).  The verdict is numeric (VERIFIED at best): the band is
``|I - 1| <= k·se + 1e-9`` with k the Student-t quantile of a normal z-tail.
"""
from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from . import domains, stray_mass
from .compiled import compiled
from .localise import name_constant
from .model import CheckResult, Spec
from .qmc import band_factor, param_grid, replicate_seeds, sobol
from .results import CheckName, Status

GENERATOR = "scrambled Sobol (scipy.stats.qmc), independent scrambles"
FLOOR = 1e-9
OFF_SUPPORT = 1e-9
"""A sample T(u) is off the support when its relative margin is below -OFF_SUPPORT (so the
round-off of a sample on the support's boundary is not lost mass)."""


def _lost(spec: Spec, pv: np.ndarray, points: int, seeds: list[int]) -> tuple[float, float, int]:
    """Replicates of P_u(T(u) ∉ support) at ``pv``: (mean, se, points per replicate)."""
    c = compiled(spec)
    vals, N = [], 0
    for s in seeds:
        u = sobol(spec.n, points, s)
        N = len(u)
        P = np.broadcast_to(np.asarray(pv, dtype=float), (N, len(spec.params)))
        with np.errstate(all="ignore"):
            x = np.asarray(c.T(u, P), dtype=float)
            w = np.ones(N) if c.input_pdf is None else np.asarray(c.input_pdf(u, P), dtype=float).reshape(N)
        off = domains.margin(spec, x, P, 64 * 2.0 ** -52) < -OFF_SUPPORT
        vals.append(float(np.mean(np.where(off, w, 0.0))))
    se = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.inf
    return float(np.mean(vals)), se, N


def check(spec: Spec, *, points: int = 2 ** 13, seed: int = 0, replicates: int = 16,
          param_sets: int = 4, z: float = 5.0, resolution: float = 2e-2,
          premises: str = "identity and inverse hold") -> CheckResult:
    """∫_support pdf dμ = 1 - lost + stray at ``param_grid(spec, param_sets, seed)`` (module
    doc).  Only meaningful when the identity and a left inverse hold (``premises`` says how
    they were established); needs a declared inverse."""
    if spec.inverse is None:
        raise ValueError("image normalisation needs a declared inverse")
    t0 = time.perf_counter()
    seeds = replicate_seeds(seed, replicates)
    k = band_factor(z, len(seeds))
    pdf = compiled(spec).pdf
    rows, failing, noisy = [], [], []
    N = M = 0
    for pv in param_grid(spec, param_sets, seed):
        lost, lost_se, N = _lost(spec, pv, points, seeds)
        st = stray_mass.estimate(spec, pdf, pv, points, replicate_seeds(seed + 1, replicates))
        M = st.points
        I, se = 1.0 - lost + st.mass, math.hypot(lost_se, st.se)
        row = {"params": {p.name: float(f"{v:.8g}") for p, v in zip(spec.params, pv)},
               "integral": float(f"{I:.12g}"), "se": float(f"{se:.3g}"),
               "lost": {"mass": float(f"{lost:.6g}"), "se": float(f"{lost_se:.3g}")},
               "stray": {"mass": float(f"{st.mass:.6g}"), "se": float(f"{st.se:.3g}"),
                         "points_outside_image": st.outside_points}}
        if st.example is not None:
            row["stray"]["example"] = st.example
        rows.append(row)
        if abs(I - 1.0) > k * se + FLOOR:
            failing.append(dict(row, named=name_constant(I), excess=float(f"{I - 1.0:.6g}")))
        elif k * se > resolution:
            noisy.append(row)
    max_se = max(r["se"] for r in rows)
    evidence: dict[str, Any] = {
        "points": N, "stray_points": M, "replicates": len(seeds), "generator": GENERATOR, "seed": seed,
        "z": z, "t_quantile": float(f"{k:.4g}"),
        "tolerance": (f"|I-1| <= {k:.4g}*se + {FLOOR:g} (Student-t, {len(seeds) - 1} dof, tail of normal "
                      f"z={z})"),
        "resolution": resolution, "precision": "float64", "domain": spec.support.domain,
        "estimator": ("change of variables: ∫ over T's image = 1 (" + premises + "); "
                      "I = 1 - P(T(u) off the support) + pdf mass on the support outside T's image "
                      f"(the inverse leaves [0,1]^n or misses the round trip by > {stray_mass.ROUND_TRIP:g})"),
        "round_trip_tolerance": stray_mass.ROUND_TRIP,
        "param_sets": rows, "max_se": max_se, "bound": float(f"{k * max_se:.3g}")}
    if failing:
        worst = max(failing, key=lambda r: abs(r["excess"]))
        parts = []
        if worst["stray"]["mass"]:
            parts.append(f"{worst['stray']['mass']:.4g} of the pdf's mass lies where T never goes")
        if worst["lost"]["mass"]:
            parts.append(f"{worst['lost']['mass']:.4g} of the samples fall off the support")
        msg = (f"∫ pdf dμ = {worst['integral']} ± {worst['se']} (not 1)"
               + (f" = {worst['named']}" if worst["named"] else "")
               + (f" at params {worst['params']}" if spec.params else "")
               + ("; " + "; ".join(parts) if parts else ""))
        status, where = Status.FAILED, {"param_sets": failing}
    elif noisy:
        status, where = Status.UNKNOWN, None
        msg = f"stray mass not resolved to {resolution} at {len(noisy)} param vector(s) (max se {max_se:.2g})"
    else:
        status, where = Status.VERIFIED, None
        msg = (f"∫ pdf dμ = 1 ± {k * max_se + FLOOR:.2g} at {len(rows)} param vector(s): 1 over T's image "
               f"by the change of variables ({premises}), no stray mass outside it")
    return CheckResult(check=CheckName.NORMALISATION, status=status,
                       method="change of variables + stray mass (rqmc)", message=msg,
                       evidence=evidence, where=where, seconds=time.perf_counter() - t0)
