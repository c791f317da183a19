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
The points outside the image (``candidates``) do not depend on the pdf, so they are found
once per spec and param vector (``candidates``, or ``candidates_replicates`` with the
replicates built at once) and the pdf is evaluated at those only (``mass``): the estimate
is the same sum, without the terms that are 0 by construction.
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


@dataclass(frozen=True)
class Candidates:
    """The spec side of a stray-mass estimate at one param vector: the support quadrature
    points (all replicates) that lie outside T's image, with their weights.  Only these can
    carry stray mass, so a pdf need be evaluated nowhere else; they do not depend on the pdf."""

    x: np.ndarray          # (K, m) support points inside the support and outside T(U)
    weight: np.ndarray     # (K,) their quadrature weights (each replicate's weights sum to the support's measure)
    replicate: np.ndarray  # (K,) int: the replicate each point belongs to (non-decreasing)
    points: int            # support points per replicate
    replicates: int


def candidates(spec: Spec, pv: np.ndarray, points: int, seeds: Sequence[int],
               pdf_ref: Optional[PdfFn] = None) -> Candidates:
    """The :class:`Candidates` of ``spec`` at ``pv``: ``domains.sample_support`` per seed,
    kept where inside the support and ``outside_image``."""
    xs, ws, ins, N = [], [], [], 0
    for s in seeds:
        S = domains.sample_support(spec, pv, points, s, cells=False)
        N = len(S.x)
        xs.append(S.x)
        ws.append(np.asarray(S.weight, dtype=float).reshape(N))
        ins.append(S.inside)
    if not xs:
        return _keep(spec, pv, np.zeros((0, spec.m)), np.zeros(0), np.zeros(0, dtype=bool), 0, 0, pdf_ref)
    return _keep(spec, pv, np.vstack(xs), np.concatenate(ws), np.concatenate(ins), N, len(seeds), pdf_ref)


def candidates_replicates(spec: Spec, pv: np.ndarray, points: int, seed: int, replicates: int,
                          pdf_ref: Optional[PdfFn] = None) -> Candidates:
    """As :func:`candidates`, with the ``replicates`` support quadratures of
    ``domains.support_replicates`` (independent LMS scrambles from ``seed``, built at once)."""
    S = domains.support_replicates(spec, pv, points, seed, replicates, cells=False)
    R = max(1, int(replicates))
    N = len(S.x) // R
    return _keep(spec, pv, S.x, np.asarray(S.weight, dtype=float).reshape(len(S.x)), S.inside, N, R, pdf_ref)


def _keep(spec: Spec, pv: np.ndarray, x: np.ndarray, weight: np.ndarray, inside: np.ndarray,
          N: int, R: int, pdf_ref: Optional[PdfFn]) -> Candidates:
    """The rows (replicate-major, N per replicate) inside the support and outside the image."""
    idx = np.flatnonzero(inside)
    if len(idx):
        idx = idx[outside_image(spec, x[idx], pv, pdf_ref)]
    return Candidates(x=x[idx].reshape(len(idx), spec.m), weight=weight[idx],
                      replicate=(idx // max(N, 1)).astype(np.int64), points=N, replicates=R)


def mass(c: Candidates, f: np.ndarray) -> Stray:
    """The stray-mass estimate from a pdf's values ``f`` (K,) at the candidates ``c``; ``f``
    counts only where finite and positive (a negative or non-finite pdf is another check's
    finding).  Replicate r's term is the weighted sum over its candidates."""
    f = np.asarray(f, dtype=float).reshape(len(c.x))
    with np.errstate(all="ignore"):
        f = np.where(np.isfinite(f) & (f > 0), f, 0.0)
    hit = f > 0
    vals = np.zeros(c.replicates)
    for r in range(c.replicates):
        sel = c.replicate == r
        vals[r] = float(np.sum(f[sel] * c.weight[sel]))
    example = None
    if hit.any():
        example = [float(f"{v:.8g}") for v in c.x[np.flatnonzero(hit)[0]]]
    m = float(np.mean(vals)) if c.replicates else 0.0
    se = float(np.std(vals, ddof=1) / math.sqrt(c.replicates)) if c.replicates > 1 else math.inf
    return Stray(mass=m, se=se, points=c.points, outside_points=int(hit.sum()), example=example)


def estimate(spec: Spec, pdf: PdfFn, pv: np.ndarray, points: int, seeds: Sequence[int],
             pdf_ref: Optional[PdfFn] = None) -> Stray:
    """RQMC estimate of ``∫_support pdf·1[x ∉ T(U)] dμ`` at ``pv`` (module doc): ``pdf`` at
    the :func:`candidates` only, then :func:`mass`."""
    c = candidates(spec, pv, points, seeds, pdf_ref)
    f = np.zeros(0)
    if len(c.x):
        P = np.broadcast_to(np.asarray(pv, dtype=float), (len(c.x), len(spec.params)))
        with np.errstate(all="ignore"):
            f = np.asarray(pdf(c.x, P), dtype=float).reshape(len(c.x))
    return mass(c, f)
