"""Pearson χ² goodness of fit of a sampler's output against its claimed pdf (informational).

Samples: ``x = T(u)`` with ``u`` i.i.d. (numpy ``default_rng(seed)``; χ² assumes a
multinomial, so no QMC here), u drawn from ``input_pdf`` by rejection when it is not 1.
Cells: the equal-measure cells of the support's domain (``domains.cell_of``, ``k`` per
axis).  Expected counts ``N · ∫_cell pdf dμ / ∫ pdf dμ`` from ``domains.sample_support``
(scrambled Sobol, ``support_points`` points); the χ² test is of shape, normalisation
is a separate check.  Cells with expected count < ``min_expected`` are pooled (in
increasing order of expected count) into bins of at least ``min_expected``; a last
pooled bin that stays short joins the smallest regular bin.  dof = bins - 1.
A sample outside the support (expected 0) makes the statistic infinite (p = 0).
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np
from scipy import special

from . import domains, qmc
from .compiled import compiled
from .coverage import PdfFn, SampleFn
from .model import Spec
from .results import CheckName, CheckResult, Status


def _params(spec: Spec, params: Optional[Sequence[float]], seed: int) -> np.ndarray:
    if params is None:
        return qmc.param_grid(spec, 1, seed)[0]
    return np.asarray(params, dtype=float).reshape(len(spec.params))


def expected_probabilities(spec: Spec, pdf_fn: PdfFn, theta: np.ndarray, *, cells_per_axis: int,
                           support_points: int, seed: int) -> np.ndarray:
    """∫_cell pdf dμ for every cell, normalised to sum 1, shape (n_cells,)."""
    S = domains.sample_support(spec, theta, support_points, seed, cells_per_axis)
    pdf = np.asarray(pdf_fn(S.x, np.broadcast_to(theta, (len(S.x), len(theta))).copy()), dtype=float)
    ok = S.inside & (S.cell >= 0) & np.isfinite(pdf)
    mass = np.bincount(S.cell[ok], weights=(S.weight * pdf)[ok], minlength=S.n_cells)
    mass = np.maximum(mass, 0.0)
    total = mass.sum()
    return mass / total if total > 0 else mass


def draw_inputs(spec: Spec, n: int, rng: np.random.Generator, theta: np.ndarray) -> np.ndarray:
    """n i.i.d. draws from the input density at params ``theta`` on [0,1)^n (rejection when p_in != 1)."""
    p_in = compiled(spec).input_pdf
    if p_in is None:
        return rng.random((n, spec.n))
    bound = 1.25 * float(np.max(p_in(qmc.sobol(spec.n, 4096, 0), theta)))
    out: list[np.ndarray] = []
    have = 0
    while have < n:
        u = rng.random((2 * (n - have) + 64, spec.n))
        keep = u[rng.random(len(u)) * bound < p_in(u, theta)]
        out.append(keep)
        have += len(keep)
    return np.vstack(out)[:n]


def pool(expected: np.ndarray, observed: np.ndarray,
         min_expected: float) -> tuple[np.ndarray, np.ndarray]:
    """Pool cells with expected count < min_expected (see module doc); returns (E, O) per bin."""
    big = expected >= min_expected
    E, O = list(map(float, expected[big])), list(map(float, observed[big]))
    accE = accO = 0.0
    for i in np.flatnonzero(~big)[np.argsort(expected[~big], kind="stable")]:
        accE += float(expected[i])
        accO += float(observed[i])
        if accE >= min_expected:
            E.append(accE)
            O.append(accO)
            accE = accO = 0.0
    if accE > 0 or accO > 0:
        if E:
            j = int(np.argmin(E))
            E[j] += accE
            O[j] += accO
        else:
            E.append(accE)
            O.append(accO)
    return np.array(E), np.array(O)


def chi2_test(spec: Spec, sample_fn: Optional[SampleFn] = None, pdf_fn: Optional[PdfFn] = None, *,
              samples: int, seed: int = 0, cells_per_axis: int = 8, min_expected: float = 5.0,
              params: Optional[Sequence[float]] = None, support_points: int = 2 ** 18,
              probabilities: Optional[np.ndarray] = None) -> dict[str, Any]:
    """Pearson χ² of ``samples`` i.i.d. sampler outputs against the pdf's cell masses.

    Returns ``{"samples", "cells", "dof", "statistic", "p_value", "outside", "params",
    "seed", "cells_per_axis", "min_expected", "support_points"}`` (module doc).
    """
    sample_fn = sample_fn or compiled(spec).T
    pdf_fn = pdf_fn or compiled(spec).pdf
    theta = _params(spec, params, seed)
    k = int(cells_per_axis)
    probs = probabilities if probabilities is not None else expected_probabilities(
        spec, pdf_fn, theta, cells_per_axis=k, support_points=support_points, seed=seed)
    N = int(samples)
    rng = np.random.default_rng(seed)
    u = draw_inputs(spec, N, rng, theta)
    P = np.broadcast_to(theta, (N, len(theta))).copy()
    x = np.asarray(sample_fn(u, P), dtype=float).reshape(N, spec.m)
    finite = np.all(np.isfinite(x), axis=1)
    xc = np.where(finite[:, None], x, np.nan)
    cell = domains.cell_of(spec, xc, theta, k)
    inside = finite & (cell >= 0) & domains.where_mask(spec, xc, theta)
    observed = np.bincount(cell[inside], minlength=len(probs)).astype(float)
    outside = int((~inside).sum())
    E, O = pool(N * probs, observed, min_expected)
    dof = max(len(E) - 1, 1)
    if outside > 0 or np.any((E <= 0) & (O > 0)):
        stat, pval = math.inf, 0.0
    else:
        keep = E > 0
        stat = float(np.sum((O[keep] - E[keep]) ** 2 / E[keep]))
        pval = float(special.chdtrc(dof, stat))   # = scipy.stats.chi2.sf(stat, dof)
    return {"samples": N, "cells": int(len(E)), "dof": int(dof), "statistic": stat, "p_value": pval,
            "outside": outside, "params": [float(v) for v in theta], "seed": seed,
            "cells_per_axis": k, "min_expected": min_expected, "support_points": int(support_points),
            "generator": "numpy default_rng (iid)"}


def chi2_check(spec: Spec, sample_fn: Optional[SampleFn] = None, pdf_fn: Optional[PdfFn] = None, *,
               samples: int = 2 ** 16, seed: int = 0) -> CheckResult:
    """``chi2_test`` as an informational check result (it never changes a verdict)."""
    res = chi2_test(spec, sample_fn, pdf_fn, samples=samples, seed=seed)
    return CheckResult(CheckName.CHI2, Status.INFO,
                       "Pearson chi-square (informational, does not affect the verdict)",
                       f"{res['samples']} samples, {res.get('cells', '?')} pooled cells, "
                       f"p-value {res['p_value']:.3g}", res)
