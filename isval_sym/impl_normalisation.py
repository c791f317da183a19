"""check-impl's normalisation: the implementation's pdf integrated with the spec's own sampler.

The spec is the reference (its identity, normalisation and injectivity are proved or
verified by ``prove``), so x = T_ref(u) has density pdf_ref on T_ref's image and

    ∫_support pdf_impl dμ = E_u[p_in(u) · pdf_impl(T_ref(u)) / pdf_ref(T_ref(u))] + stray,

with ``stray = ∫ pdf_impl·1[x ∉ T_ref(U)] dμ`` (``stray_mass``: points where the masked
pdf_ref is 0, or that the spec's inverse maps outside [0,1]^n or off a round trip).
For a correct implementation the ratio is 1 up to round-off and the stray mass is 0: the
estimator has (near) zero variance whatever the pdf's peaks or integrable singularities
(GGX reflection's 1/|wo·h|, a small spherical triangle), which plain RQMC over the support
cannot resolve.  Each term is the mean of ``replicates`` independent Sobol scrambles; the
band is ``|I - 1| <= k·se + floor`` with k the Student-t quantile of a normal z-tail and
``floor = max(1e-9, 64·eps)`` of the implementation's precision (rounded constants).

A spec that is expected to fail (``expect: FAILED``) is no reference: the plain RQMC check
(``numeric.check_normalisation``) is used for it instead.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np
from scipy import stats

from . import domains, stray_mass
from .compiled import compiled
from .localise import name_constant
from .model import CheckResult, Spec
from .qmc import param_grid, replicate_seeds, sobol
from .results import CheckName, Status

GENERATOR = "scrambled Sobol (scipy.stats.qmc), independent scrambles"
PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def is_reference(spec: Spec) -> bool:
    """The spec can serve as the importance sampler (it is not a showcase of a failure)."""
    return spec.expect is None or str(spec.expect.verdict) != "FAILED"


def _image_term(spec: Spec, pdf: PdfFn, pv: np.ndarray, points: int, seeds: list[int],
                band: float) -> dict[str, Any]:
    """Replicates of E_u[p_in · pdf_impl(T(u)) / pdf_ref(T(u))] at ``pv``."""
    c = compiled(spec)
    vals, degenerate, outside, nonfinite, N = [], 0, 0, 0, 0
    worst = 0.0
    for s in seeds:
        u = sobol(spec.n, points, s)
        N = len(u)
        P = np.broadcast_to(np.asarray(pv, dtype=float), (N, len(spec.params)))
        with np.errstate(all="ignore"):
            x = np.asarray(c.T(u, P), dtype=float)
            ref = np.asarray(c.pdf(x, P), dtype=float).reshape(N)
            f = np.asarray(pdf(x, P), dtype=float).reshape(N)
            w = np.ones(N) if c.input_pdf is None else np.asarray(c.input_pdf(u, P), dtype=float).reshape(N)
        inside = domains.margin(spec, x, P, band) > 0
        good = np.isfinite(ref) & (ref > 0) & np.isfinite(w)
        degenerate += int((~good).sum())
        outside += int((good & ~inside).sum())
        nonfinite += int((good & inside & ~np.isfinite(f)).sum())
        with np.errstate(all="ignore"):
            r = np.where(good & inside & np.isfinite(f), w * f / np.where(good, ref, 1.0), 0.0)
        dev = np.abs(r[good & inside] - 1.0)
        if dev.size:
            worst = max(worst, float(dev.max()))
        vals.append(float(np.mean(r)))
    I = float(np.mean(vals))
    se = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.inf
    return {"I": I, "se": se, "N": N, "reference_degenerate": degenerate,
            "reference_outside_support": outside, "nonfinite_pdf": nonfinite,
            "max_ratio_deviation": float(f"{worst:.3g}")}


def check(spec: Spec, pdf: PdfFn, *, points: int = 2 ** 14, seed: int = 0, replicates: int = 16,
          param_sets: int = 4, z: float = 5.0, resolution: float = 2e-2, eps: float = 2.0 ** -52,
          band: float = 64 * 2.0 ** -52, precision: str = "float64") -> CheckResult:
    """∫_support pdf dμ = 1 for ``pdf`` (the implementation's), by importance sampling with
    the spec's T plus the stray mass (module doc), at ``param_grid(spec, param_sets, seed)``.

    FAILED if the band excludes 1 at some param vector or the pdf is not finite at a
    reference sample; VERIFIED if it includes 1 with k·se <= ``resolution`` everywhere;
    else UNKNOWN.
    """
    t0 = time.perf_counter()
    seeds = replicate_seeds(seed, replicates)
    k = float(stats.t.ppf(stats.norm.cdf(z), len(seeds) - 1)) if len(seeds) > 1 else math.inf
    floor = max(1e-9, 64.0 * eps)
    ref_masked = _masked_reference(spec, band)
    rows, failing, noisy = [], [], []
    N = M = 0
    for pv in param_grid(spec, param_sets, seed):
        img = _image_term(spec, pdf, pv, points, seeds, band)
        st = stray_mass.estimate(spec, pdf, pv, points, replicate_seeds(seed + 1, replicates), ref_masked)
        N, M = img["N"], st.points
        I, se = img["I"] + st.mass, math.hypot(img["se"], st.se)
        row = {"params": {p.name: float(f"{v:.8g}") for p, v in zip(spec.params, pv)},
               "integral": float(f"{I:.12g}"), "se": float(f"{se:.3g}"),
               "image": {"integral": float(f"{img['I']:.12g}"), "se": float(f"{img['se']:.3g}"),
                         "max_ratio_deviation": img["max_ratio_deviation"],
                         "reference_degenerate": img["reference_degenerate"],
                         "reference_outside_support": img["reference_outside_support"]},
               "stray": {"mass": float(f"{st.mass:.6g}"), "se": float(f"{st.se:.3g}"),
                         "points_outside_image": st.outside_points},
               "nonfinite_pdf": img["nonfinite_pdf"]}
        if st.example is not None:
            row["stray"]["example"] = st.example
        rows.append(row)
        if abs(I - 1.0) > k * se + floor or img["nonfinite_pdf"]:
            failing.append(dict(row, named=name_constant(I), excess=float(f"{I - 1.0:.6g}")))
        elif k * se > resolution:
            noisy.append(row)
    max_se = max(r["se"] for r in rows)
    evidence: dict[str, Any] = {
        "points": N, "stray_points": M, "replicates": len(seeds), "generator": GENERATOR, "seed": seed,
        "z": z, "t_quantile": float(f"{k:.4g}"), "floor": floor,
        "tolerance": (f"|I-1| <= {k:.4g}*se + {floor:.3g} (Student-t, {len(seeds) - 1} dof, tail of "
                      f"normal z={z}; floor max(1e-9, 64 eps))"),
        "resolution": resolution, "precision": precision, "pdf": "implementation (isolated)",
        "estimator": ("importance sampling with the spec's sampler: E[p_in·pdf_impl(T(u))/pdf_ref(T(u))] "
                      "+ stray mass outside T's image (pdf_ref = 0"
                      + (" or the spec's inverse leaves [0,1]^n / fails the round trip" if spec.inverse is not None
                         else "") + ")"),
        "param_sets": rows, "max_se": max_se, "bound": float(f"{k * max_se:.3g}")}
    if failing:
        worst = max(failing, key=lambda r: abs(r["excess"]))
        msg = (f"∫ pdf dμ = {worst['integral']} ± {worst['se']} (not 1)"
               + (f" = {worst['named']}" if worst["named"] and not worst["nonfinite_pdf"] else "")
               + (f" at params {worst['params']}" if spec.params else ""))
        if worst["stray"]["mass"] > k * worst["stray"]["se"] + floor:
            msg += f"; {worst['stray']['mass']:.4g} of it outside the reference sampler's image"
        if any(r["nonfinite_pdf"] for r in failing):
            msg += f"; pdf not finite at {sum(r['nonfinite_pdf'] for r in failing)} reference samples"
        status, where = Status.FAILED, {"param_sets": failing}
    elif noisy:
        status, where = Status.UNKNOWN, None
        msg = f"integral not resolved to {resolution} at {len(noisy)} param vector(s) (max se {max_se:.2g})"
    else:
        status, where = Status.VERIFIED, None
        msg = (f"∫ pdf dμ = 1 ± {k * max_se + floor:.2g} ({k:.3g} se + floor) at {len(rows)} param vector(s), "
               f"importance-sampled with the spec's sampler")
    return CheckResult(check=CheckName.NORMALISATION, status=status, method="importance sampling (reference)",
                       message=msg, evidence=evidence, where=where, seconds=time.perf_counter() - t0)


def _masked_reference(spec: Spec, band: float) -> PdfFn:
    """The spec's pdf, 0 off the support (within ``band``)."""
    pdf = compiled(spec).pdf

    def f(x: np.ndarray, P: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            v = np.asarray(pdf(x, P), dtype=float).reshape(len(x))
        return np.where(domains.margin(spec, x, P, band) > 0, v, 0.0)
    return f


def check_or_fallback(spec: Spec, pdf: PdfFn, *, fallback: Callable[[], CheckResult],
                      **kw: Any) -> CheckResult:
    """``check`` when the spec is a reference (``is_reference``), else ``fallback()``."""
    if not is_reference(spec):
        res = fallback()
        res.evidence = dict(res.evidence, estimator="plain RQMC over the support (the spec expects "
                                                    "a failure, so it is no importance sampler)")
        return res
    return check(spec, pdf, **kw)

