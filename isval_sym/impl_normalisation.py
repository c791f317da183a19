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

Everything but the implementation's pdf values (reference samples, p_in/pdf_ref there, the
support points outside the image) is the spec side, ``prepare``d once per spec and options
(shared by a batch run, cached on disk by ``cache``); ``check`` then sends the pdf one call
per param vector with the usable reference samples and the stray candidates only (the other rows contribute
0 by construction, so the estimate is unchanged).

A spec that is expected to fail (``expect: FAILED``) is no reference: the plain RQMC check
(``numeric.check_normalisation``) is used for it instead.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Optional

import numpy as np

from . import domains, stray_mass
from .compiled import compiled
from .localise import name_constant
from .model import CheckResult, Spec
from .qmc import band_factor, param_grid, replicate_seeds, sobol
from .results import CheckName, Status

GENERATOR = "scrambled Sobol (scipy.stats.qmc), independent scrambles"
STRAY_GENERATOR = "scrambled Sobol over the support (qmc.lms_replicates: independent LMS + digital shift)"
PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def is_reference(spec: Spec) -> bool:
    """The spec can serve as the importance sampler (it is not a showcase of a failure)."""
    return spec.expect is None or str(spec.expect.verdict) != "FAILED"


IMAGE_POINTS = 2 ** 12
"""Sobol points per replicate of the image term (16 replicates: 2^16 pdf rows per param vector).
For a correct pdf every term is 1 up to round-off, so the estimate has (near) zero variance
at any point count; a pdf off by a constant factor c gives c at every point.  A pdf wrong
only in a small part of the image is the pointwise ``pdf-vs-reference`` check's finding
(65536 reference samples, each compared), not an integral's."""

STRAY_POINTS = 2 ** 12
"""Support points per replicate of the stray mass (16 replicates: 2^16 per param vector, 8x
denser than pdf-vs-reference's own points over the support, which compares the pdf with the
masked reference pointwise).  Only the points outside the image reach the pdf."""


@dataclasses.dataclass(frozen=True)
class Prepared:
    """The spec side of ``check`` (independent of the implementation's pdf), for S param
    vectors, R replicates, N image points per replicate: the reference samples x = T(u)
    (S·R·N rows, param vector-major, then replicate), their coefficient p_in/pdf_ref (0 where
    unusable: ``use`` False) and the stray-mass candidates of every param vector.
    Deterministic in (spec, points, image points, seed, replicates, param sets, band), so a
    batch run shares it and ``cache`` stores it (numpy arrays only: ``FIELDS``)."""

    params: np.ndarray         # (S, p)
    img_x: np.ndarray          # (S·R·N, m)
    img_coef: np.ndarray       # (S·R·N,)
    img_use: np.ndarray        # (S·R·N,) bool: pdf_ref finite > 0, p_in finite, x inside the support
    img_counts: np.ndarray     # (S, 2) int: reference degenerate, reference outside the support
    stray_x: np.ndarray        # (K, m) candidates of all param vectors
    stray_w: np.ndarray        # (K,)
    stray_at: np.ndarray       # (K, 2) int: param vector, replicate
    sizes: np.ndarray          # [R, N, stray points per replicate]

    FIELDS = ("params", "img_x", "img_coef", "img_use", "img_counts", "stray_x", "stray_w", "stray_at", "sizes")
    VERSION = 1

    def rows(self) -> int:
        """pdf rows one ``check`` sends to the implementation (one call per param vector)."""
        return int(self.img_use.sum()) + len(self.stray_x)


def prepare(spec: Spec, *, points: int = 2 ** 14, image_points: int = IMAGE_POINTS,
            stray_points: int = STRAY_POINTS, seed: int = 0, replicates: int = 16, param_sets: int = 4,
            band: float = 64 * 2.0 ** -52) -> Prepared:
    """The :class:`Prepared` spec side of ``check`` with these options: ``min(image_points,
    points)`` Sobol points per replicate for the image term, ``min(stray_points, points)``
    support points per replicate for the stray mass (the same point sets at every param
    vector)."""
    c = compiled(spec)
    seeds = replicate_seeds(seed, replicates)
    ref_masked = _masked_reference(spec, band)
    grid = param_grid(spec, param_sets, seed)
    R = len(seeds)
    U = np.vstack([sobol(spec.n, min(image_points, points), s) for s in seeds])   # replicate-major
    N = len(U) // R
    xs, coefs, uses, counts, sx, sw, sat = [], [], [], [], [], [], []
    stray_n = 0
    for j, pv in enumerate(grid):
        P = np.broadcast_to(np.asarray(pv, dtype=float), (len(U), len(spec.params)))
        with np.errstate(all="ignore"):
            x = np.asarray(c.T(U, P), dtype=float).reshape(len(U), spec.m)
            ref = np.asarray(c.pdf(x, P), dtype=float).reshape(len(U))
            w = np.ones(len(U)) if c.input_pdf is None else \
                np.asarray(c.input_pdf(U, P), dtype=float).reshape(len(U))
            inside = domains.margin(spec, x, P, band) > 0
            good = np.isfinite(ref) & (ref > 0) & np.isfinite(w)
            use = good & inside
            coef = np.where(use, w / np.where(good, ref, 1.0), 0.0)
        counts.append([int((~good).sum()), int((good & ~inside).sum())])
        xs.append(np.where(np.isfinite(x), x, 0.0))
        coefs.append(coef)
        uses.append(use)
        cand = stray_mass.candidates_replicates(spec, pv, min(stray_points, points), seed + 1, replicates,
                                                ref_masked)
        sx.append(cand.x)
        sw.append(cand.weight)
        sat.append(np.column_stack([np.full(len(cand.x), j, dtype=np.int64), cand.replicate]))
        stray_n = cand.points
    return Prepared(params=np.asarray(grid, dtype=float).reshape(len(grid), len(spec.params)),
                    img_x=np.vstack(xs), img_coef=np.concatenate(coefs), img_use=np.concatenate(uses),
                    img_counts=np.asarray(counts, dtype=np.int64).reshape(len(grid), 2),
                    stray_x=np.vstack(sx).reshape(-1, spec.m), stray_w=np.concatenate(sw),
                    stray_at=np.vstack(sat).reshape(-1, 2).astype(np.int64),
                    sizes=np.array([R, N, stray_n], dtype=np.int64))


def _image_term(prep: Prepared, j: int, f: np.ndarray) -> dict[str, Any]:
    """Replicates of E_u[p_in · pdf_impl(T(u)) / pdf_ref(T(u))] at param vector ``j`` from
    the pdf's values ``f`` at its reference samples (R·N,)."""
    R, N = int(prep.sizes[0]), int(prep.sizes[1])
    sl = slice(j * R * N, (j + 1) * R * N)
    coef, use = prep.img_coef[sl], prep.img_use[sl]
    fin = np.isfinite(f)
    with np.errstate(all="ignore"):
        r = np.where(use & fin, coef * np.where(fin, f, 0.0), 0.0)
    dev = np.abs(r[use] - 1.0)
    worst = float(dev.max()) if dev.size else 0.0
    vals = r.reshape(R, N).mean(axis=1)
    I = float(np.mean(vals))
    se = float(np.std(vals, ddof=1) / math.sqrt(R)) if R > 1 else math.inf
    return {"I": I, "se": se, "N": N, "reference_degenerate": int(prep.img_counts[j, 0]),
            "reference_outside_support": int(prep.img_counts[j, 1]), "nonfinite_pdf": int((use & ~fin).sum()),
            "max_ratio_deviation": float(f"{worst:.3g}")}


def _evaluate(prep: Prepared, pdf: PdfFn) -> tuple[np.ndarray, np.ndarray]:
    """The pdf at every usable reference sample and every stray candidate: one call per param
    vector (as large as the other checks' calls, within the user time limit per call); the
    other rows contribute 0 to either term."""
    R, N = int(prep.sizes[0]), int(prep.sizes[1])
    f_img = np.zeros(len(prep.img_x))      # unused rows (the reference is degenerate there) count 0
    f_st = np.zeros(len(prep.stray_x))
    for j, pv in enumerate(prep.params):
        sl = slice(j * R * N, (j + 1) * R * N)
        use = np.flatnonzero(prep.img_use[sl]) + j * R * N
        st = np.flatnonzero(prep.stray_at[:, 0] == j)
        x = np.vstack([prep.img_x[use], prep.stray_x[st]])
        if not len(x):
            continue
        with np.errstate(all="ignore"):
            f = np.asarray(pdf(x, np.broadcast_to(pv, (len(x), len(pv)))), dtype=float).reshape(len(x))
        f_img[use] = f[:len(use)]
        f_st[st] = f[len(use):]
    return f_img, f_st


def check(spec: Spec, pdf: PdfFn, *, points: int = 2 ** 14, image_points: int = IMAGE_POINTS,
          stray_points: int = STRAY_POINTS, seed: int = 0, replicates: int = 16, param_sets: int = 4,
          z: float = 5.0, resolution: float = 2e-2,
          eps: float = 2.0 ** -52, band: float = 64 * 2.0 ** -52, precision: str = "float64",
          prepared: Optional[Prepared] = None) -> CheckResult:
    """∫_support pdf dμ = 1 for ``pdf`` (the implementation's), by importance sampling with
    the spec's T (``min(image_points, points)`` Sobol points per replicate) plus the stray
    mass (``min(stray_points, points)`` support points per replicate), at
    ``param_grid(spec, param_sets, seed)``.
    ``prepared``: the spec side, ``prepare`` with the same options (computed when None).

    FAILED if the band excludes 1 at some param vector or the pdf is not finite at a
    reference sample; VERIFIED if it includes 1 with k·se <= ``resolution`` everywhere;
    else UNKNOWN.
    """
    t0 = time.perf_counter()
    prep = prepared if prepared is not None else prepare(
        spec, points=points, image_points=image_points, stray_points=stray_points, seed=seed,
        replicates=replicates, param_sets=param_sets, band=band)
    R, N, M = (int(v) for v in prep.sizes)
    k = band_factor(z, R)
    floor = max(1e-9, 64.0 * eps)
    f_img, f_st = _evaluate(prep, pdf)
    rows, failing, noisy = [], [], []
    for j, pv in enumerate(prep.params):
        img = _image_term(prep, j, f_img[j * R * N:(j + 1) * R * N])
        sel = prep.stray_at[:, 0] == j
        st = stray_mass.mass(stray_mass.Candidates(x=prep.stray_x[sel], weight=prep.stray_w[sel],
                                                   replicate=prep.stray_at[sel, 1], points=M, replicates=R),
                             f_st[sel])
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
        "points": N, "stray_points": M, "replicates": R, "pdf_rows": prep.rows(), "generator": GENERATOR,
        "stray_generator": STRAY_GENERATOR,
        "seed": seed,
        "z": z, "t_quantile": float(f"{k:.4g}"), "floor": floor,
        "tolerance": (f"|I-1| <= {k:.4g}*se + {floor:.3g} (Student-t, {R - 1} dof, tail of "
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

