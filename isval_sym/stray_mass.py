"""Mass of a pdf on the support outside a sampler's image, and the image test.

For a sampler T that holds (local identity, injective), the change of variables gives
``∫_{T(U)} pdf dμ = ∫_U p_in du = 1``; what a normalisation check still has to find is

    stray = ∫_{support \\ T(U)} pdf dμ,

the mass of a pdf where T never goes (which breaks MIS).  ``outside_image`` decides, for
points x of the support, whether x lies outside T(U):

- with a declared inverse: ``u = T⁻¹(x)`` is not finite, lies outside [0,1]^n (by more
  than ``ROUND_TRIP``), or ``T(u)`` does not return to x (relative ``ROUND_TRIP``) — for
  a proved or verified left inverse this is exactly ``x ∉ T(U)``;
- with a reference pdf (``pdf_ref``, masked to the support): ``pdf_ref(x) = 0`` — for a
  spec that holds, ``{pdf_ref > 0}`` and T(U) agree up to a null set.

``estimate`` integrates ``pdf·1[outside]`` by randomised QMC over the support
(``domains.sample_support``, independent scrambles): mean and standard error of the
replicates.  For a correct pdf every term is 0, so the estimate is exactly 0 with se 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from . import domains
from .compiled import compiled
from .model import Spec

ROUND_TRIP = 1e-6
"""Relative tolerance of ``T(T⁻¹(x)) = x`` and of ``T⁻¹(x) ∈ [0,1]^n``.  Generous on purpose:
stray mass is mass at a finite distance from the image, so a loose test loses only mass
within 1e-6 of T(U), and round-off of a correct inverse is never counted as stray."""

PdfFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Stray:
    """Replicate estimate of the stray mass at one param vector."""

    mass: float
    se: float
    points: int            # support points per replicate
    outside_points: int    # support points (all replicates) found outside the image with pdf > 0
    example: Optional[list[float]]   # one such point, for the report


def outside_image(spec: Spec, x: np.ndarray, pv: np.ndarray,
                  pdf_ref: Optional[PdfFn] = None) -> np.ndarray:
    """(N,) bool: support points ``x`` (N, m) at params ``pv`` (p,) outside T's image (module doc).
    Uses the spec's inverse when it declares one, else (or also) ``pdf_ref(x) == 0``."""
    N = len(x)
    P = np.broadcast_to(np.asarray(pv, dtype=float), (N, len(spec.params)))
    out = np.zeros(N, dtype=bool)
    c = compiled(spec)
    with np.errstate(all="ignore"):
        if c.inverse is not None:
            u = np.asarray(c.inverse(x, P), dtype=float).reshape(N, spec.n)
            fin = np.all(np.isfinite(u), axis=1)
            in_cube = fin & np.all((u >= -ROUND_TRIP) & (u <= 1 + ROUND_TRIP), axis=1)
            back = np.asarray(c.T(np.clip(np.where(fin[:, None], u, 0.5), 0.0, 1.0), P), dtype=float)
            scale = 1.0 + np.max(np.abs(x), axis=1)
            returns = np.max(np.abs(back - x), axis=1) <= ROUND_TRIP * scale
            out |= ~(in_cube & returns)
        if pdf_ref is not None:
            f = np.asarray(pdf_ref(x, P), dtype=float).reshape(N)
            out |= ~(np.isfinite(f) & (f > 0))
    return out


def estimate(spec: Spec, pdf: PdfFn, pv: np.ndarray, points: int, seeds: Sequence[int],
             pdf_ref: Optional[PdfFn] = None) -> Stray:
    """RQMC estimate of ``∫_support pdf·1[x ∉ T(U)] dμ`` at ``pv`` (module doc).  ``pdf`` is
    counted only inside the support and where finite and positive (a negative or non-finite
    pdf is another check's finding)."""
    vals, count, N, example = [], 0, 0, None
    for s in seeds:
        S = domains.sample_support(spec, pv, points, s)
        N = len(S.x)
        P = np.broadcast_to(np.asarray(pv, dtype=float), (N, len(spec.params)))
        with np.errstate(all="ignore"):
            f = np.asarray(pdf(S.x, P), dtype=float).reshape(N)
        f = np.where(S.inside & np.isfinite(f) & (f > 0), f, 0.0)
        idx = np.flatnonzero(f > 0)
        hit = np.zeros(N, dtype=bool)
        if len(idx):
            hit[idx] = outside_image(spec, S.x[idx], pv, pdf_ref)
        count += int(hit.sum())
        if example is None and hit.any():
            example = [float(f"{v:.8g}") for v in S.x[np.flatnonzero(hit)[0]]]
        vals.append(float(np.sum(np.where(hit, f, 0.0) * S.weight)))
    mass = float(np.mean(vals))
    se = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.inf
    return Stray(mass=mass, se=se, points=N, outside_points=count, example=example)
