"""Support domains: one module per domain, a registry, and the operations every check uses.

A support is a domain (``box``, ``sphere``, ``triangle``, or any registered
:class:`~isval_sym.domains.base.Domain`) intersected with the ``where`` relations.
Everything here dispatches through ``of(spec)``; nothing outside this package asks
which domain a spec has.

- ``sample_support(spec, params, n, seed, k, warp=)``: quadrature points ``x`` with
  weights such that ``sum(weight * f(x) * inside) ≈ ∫_support f dμ`` (μ the spec's
  measure), from ``pow2_at_least(n)`` scrambled Sobol points t through the domain's
  map, weight = Jacobian(t)/N (times the measure density for ``measure: {density: w}``);
  ``support_replicates`` the same for many independent scrambles at once;
- ``cell_of``, ``unit_coords``: cells and unit coordinates (coverage regions);
- ``where_mask``: x finite and every ``where`` relation holds;
- ``margin(spec, x, P, band)``: relative signed margin to the support (> 0 inside), the
  minimum of the domain's and of (a - b)/(1 + |a| + |b|) over ``where`` relations a > b;
- ``support_condition(spec)``: the support test as a sympy boolean (codegen prints it).

With ``warp=True`` the unit coordinates are t = s(v) for Sobol v, s the septic
smoothstep 35v⁴ - 84v⁵ + 70v⁶ - 20v⁷ (weight factor 140 v³(1-v)³): an integrable
boundary singularity t^-α of the integrand becomes v^(4(1-α)-1), of finite variance for
α < 7/8, so randomised-QMC error bars stay honest there.  Cells are defined in t.
"""
from __future__ import annotations

import functools
from typing import Any

import numpy as np
import sympy as sp

from ..compiled import compiled, vectorise
from ..model import Spec
from ..qmc import lms_replicates, sobol
from .base import Axis, Domain, Integration, SupportSample
from .box import Box
from .sphere import Sphere
from .triangle import TriangleDomain

__all__ = ["Axis", "Domain", "Integration", "SupportSample", "register", "get", "names", "of",
           "sample_support", "support_replicates", "cell_of", "unit_coords", "where_mask", "margin",
           "support_condition"]

_REGISTRY: dict[str, Domain] = {}


def register(domain: Domain) -> Domain:
    """Make ``domain`` available to specs as ``support: {domain: <domain.name>}``."""
    _REGISTRY[domain.name] = domain
    return domain


def get(name: Any) -> Domain | None:
    """The registered domain called ``name``, or None."""
    return _REGISTRY.get(name) if isinstance(name, str) else None


def names() -> tuple[str, ...]:
    """Registered domain names, in registration order."""
    return tuple(_REGISTRY)


def of(spec: Spec) -> Domain:
    """The domain of ``spec``'s support."""
    return _REGISTRY[spec.support.domain]


for _d in (Box(), Sphere(), TriangleDomain()):
    register(_d)


# ----------------------------------------------------------------------------- quadrature

def _warp(v: np.ndarray, on: bool) -> tuple[np.ndarray, np.ndarray]:
    """(t, dt/dv): t = v, or the septic smoothstep (computed as 1 - t(1-v) for v > ½)."""
    if not on:
        return v, np.ones_like(v)
    a = np.minimum(v, 1.0 - v)
    ta = a ** 4 * (35.0 + a * (-84.0 + a * (70.0 - 20.0 * a)))
    t = np.where(v <= 0.5, ta, 1.0 - ta)
    return t, 140.0 * (a * (1.0 - a)) ** 3


def _from_unit(spec: Spec, params: np.ndarray, v: np.ndarray, k: int, warp: bool,
               cells: bool = True) -> SupportSample:
    dom = of(spec)
    t, dt = _warp(v, warp)
    N = len(t)
    x, jac = dom.from_unit(spec, params, t)
    weight = jac / N * np.prod(dt, axis=1)
    dens = compiled(spec).density
    if dens is not None:
        weight = weight * dens(x, params)
    if not cells:
        return SupportSample(x=x, weight=weight, inside=where_mask(spec, x, params),
                             cell=np.full(N, -1), n_cells=0, cell_names=[])
    return SupportSample(x=x, weight=weight, inside=where_mask(spec, x, params),
                         cell=cell_of(spec, x, params, k), n_cells=dom.n_cells(spec, k),
                         cell_names=dom.cell_names(spec, params, k))


def sample_support(spec: Spec, params: np.ndarray, n: int, seed: int,
                   cells_per_axis: int = 4, *, warp: bool = False, cells: bool = True) -> SupportSample:
    """Quadrature points of the support at ``params`` (p,) (module doc).  ``cells=False``:
    the same x, weight and inside without the cell ids (``cell`` all -1, no names), for
    integrals that do not need them (a third of the cost on the sphere)."""
    params = np.asarray(params, dtype=float).reshape(len(spec.params))
    return _from_unit(spec, params, sobol(of(spec).dim(spec), n, seed), int(cells_per_axis), warp, cells)


def support_replicates(spec: Spec, params: np.ndarray, n: int, seed: int, replicates: int,
                       cells_per_axis: int = 4, *, cells: bool = True) -> SupportSample:
    """``replicates`` independent randomised-QMC quadratures of the support at once: the
    ``qmc.lms_replicates`` sets (each ``pow2_at_least(n)`` points) through the domain map,
    stacked replicate after replicate; each replicate's weights sum as in ``sample_support``
    (so replicate r is rows ``r·N .. (r+1)·N - 1``); ``cells=False`` as in ``sample_support``."""
    params = np.asarray(params, dtype=float).reshape(len(spec.params))
    V = lms_replicates(of(spec).dim(spec), n, seed, replicates)
    R, N = V.shape[0], V.shape[1]
    out = _from_unit(spec, params, V.reshape(R * N, -1), int(cells_per_axis), False, cells)
    out.weight = out.weight * R              # _from_unit normalised by all R·N points
    return out


# ----------------------------------------------------------------------------- cells, coordinates

def cell_of(spec: Spec, x: np.ndarray, params: np.ndarray, cells_per_axis: int = 4) -> np.ndarray:
    """(N,) int cell index (as in ``sample_support``) of points x (N, m) at ``params`` (p,);
    -1 outside the domain or non-finite."""
    x = np.asarray(x, dtype=float).reshape(-1, spec.m)
    return of(spec).cell_of(spec, x, params, int(cells_per_axis))


def unit_coords(spec: Spec, x: np.ndarray, params: np.ndarray,
                cell: np.ndarray | None = None) -> tuple[np.ndarray, tuple[Axis, ...], int]:
    """Coordinates of points x (N, m) in [0, 1] in which the domain's cells are boxes, plus
    derived ones: ``(t (N, d'), axes (d',), d)``, nan off the domain (as ``cell_of``).

    The first d columns are the domain's own coordinates (products of their intervals are
    regions of the domain); the derived ones are sectors or strips (see each domain).
    ``cell``: the points' ``cell_of`` at any k, if already known.
    """
    x = np.asarray(x, dtype=float).reshape(-1, spec.m)
    ok = (cell_of(spec, x, params, 1) if cell is None else np.asarray(cell)) >= 0
    t, axes, d = of(spec).unit_coords(spec, x, params, ok)
    return np.where(ok[:, None], t, np.nan), axes, d


# ----------------------------------------------------------------------------- membership

def where_mask(spec: Spec, x: np.ndarray, params: np.ndarray) -> np.ndarray:
    """(N,) bool: x (N, m) is finite and satisfies every ``where`` relation at ``params``
    ((p,) or (N, p))."""
    return compiled(spec).where(x, params)


@functools.lru_cache(maxsize=64)
def _where_margins(spec: Spec) -> list[tuple[Any, Any]]:
    """Per where relation a (op) b: (g, s) with g > 0 inside and s = 1 + |a| + |b|, or
    (None, test) for a relation that is not an inequality."""
    xs = tuple(spec.outputs) + spec.param_symbols
    rels = []
    for rel in spec.support.where:
        if not isinstance(rel, sp.core.relational.Relational) or isinstance(rel, (sp.Eq, sp.Ne)):
            rels.append((None, vectorise(rel, xs, dtype=bool)))
            continue
        a, b = rel.lhs, rel.rhs
        g = a - b if isinstance(rel, (sp.StrictGreaterThan, sp.GreaterThan)) else b - a
        rels.append((vectorise(g, xs), vectorise(1 + sp.Abs(a) + sp.Abs(b), xs)))
    return rels


def margin(spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
    """(N,) relative signed margin of x to the support (> 0 inside; module doc).
    Non-finite x: -inf; a relation that is not an inequality: ±1."""
    x = np.asarray(x, dtype=float)
    N = len(x)
    P = np.asarray(P, dtype=float).reshape(N, -1)
    cols = np.hstack([x, P])
    marg = np.full(N, np.inf)
    with np.errstate(all="ignore"):
        for g, s in _where_margins(spec):
            if g is None:
                marg = np.minimum(marg, np.where(s(cols), 1.0, -1.0))
            else:
                marg = np.minimum(marg, g(cols) / s(cols))
        marg = np.minimum(marg, of(spec).margin(spec, x, P, band))
    marg[~np.all(np.isfinite(x), axis=1)] = -np.inf
    return np.where(np.isnan(marg), -np.inf, marg)


def support_condition(spec: Spec) -> sp.Basic:
    """The support test in outputs and params: the domain's condition and every ``where``
    relation (a manifold domain's "x lies on it" is taken for granted)."""
    return sp.And(*spec.support.where, of(spec).condition(spec))
