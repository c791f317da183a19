"""The (ζ, φ) chart of the unit sphere, for proofs in x-coordinates on the sphere.

Chart.  ``C(ζ, φ) = (sqrt(1 - ζ²) cos φ, sqrt(1 - ζ²) sin φ, ζ)`` (in the spec's output order,
the third output the polar axis) on the open rectangle ``R = (-1, 1) × (-π, π)``.  C is a
diffeomorphism of R onto the sphere minus the closed null set N = {poles} ∪ {seam y = 0, x <= 0},
and its area element is ``|∂_ζC × ∂_φC| dζ dφ = dζ dφ`` (``J_CᵀJ_C = diag(1/(1-ζ²), 1-ζ²)``).

atan2 on the chart.  An ``atan2(Y, X)`` of a composed expression ``E(C(ζ, φ))`` is replaced by
``α + βφ − 2πk`` when ``(X, Y) = c·(cos θ, sin θ)`` with ``θ = α + βφ``, ``c > 0`` proved
(almost everywhere on R, by interval arithmetic) and ``θ`` staying in one interval
``((2k−1)π, (2k+1)π)`` for φ in (-π, π) (exact comparisons); otherwise the atan2 is left and
the caller's proof does not go through.  On R that replacement is exact.
"""
from __future__ import annotations

from typing import Optional

import sympy as sp

from ..model import Spec
from .core import Context, fresh_namer, sstr
from .interval import Box, initial_box

CHART = "sphere_zeta_phi"


def applies(spec: Spec) -> bool:
    """A map onto the unit sphere (m = 3, n = 2, surface measure)."""
    from .. import domains
    return (spec.m == 3 and spec.n == 2 and spec.measure.kind == "surface"
            and bool(domains.of(spec).on_unit_sphere))


def symbols(spec: Spec) -> tuple[sp.Symbol, sp.Symbol]:
    """The chart coordinates ζ, φ, named apart from every name of the spec."""
    fresh = fresh_namer(spec)
    return sp.Symbol(fresh("zeta_chart"), real=True), sp.Symbol(fresh("phi_chart"), real=True)


def unit(zeta: sp.Expr, phi: sp.Expr) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``C(ζ, φ)``, the point of the unit sphere (module doc)."""
    s = sp.sqrt(1 - zeta ** 2)
    return (s * sp.cos(phi), s * sp.sin(phi), zeta)


def point(spec: Spec, zeta: sp.Symbol, phi: sp.Symbol) -> dict[sp.Symbol, sp.Expr]:
    """The outputs as functions of the chart: x = C(ζ, φ)."""
    return dict(zip(spec.outputs, unit(zeta, phi)))


def box(ctx: Context, zeta: sp.Symbol, phi: sp.Symbol) -> Box:
    """The closed chart rectangle [-1, 1] × [-π, π] and the params on their ranges."""
    b = initial_box((), ctx.ranges)
    b.update(initial_box((), {zeta: (sp.Integer(-1), sp.Integer(1)), phi: (-sp.pi, sp.pi)}))
    return b


def chart_context(ctx: Context, zeta: sp.Symbol, phi: sp.Symbol) -> Context:
    """A context whose 'params' are the chart coordinates on the chart rectangle (no inputs)."""
    from dataclasses import replace
    ranges = dict(ctx.ranges)
    ranges[zeta] = (sp.Integer(-1), sp.Integer(1))
    ranges[phi] = (-sp.pi, sp.pi)
    return replace(ctx, inputs=(), params=tuple(ctx.params) + (zeta, phi), ranges=ranges, probes=[])


def _angle_on_chart(theta: sp.Expr, phi: sp.Symbol) -> Optional[sp.Expr]:
    """``atan2(sin θ, cos θ)`` as a function of φ on (-π, π) when θ = α + βφ stays in one
    ((2k−1)π, (2k+1)π): ``θ − 2πk``; else None."""
    if theta.free_symbols != {phi}:
        return None
    try:
        poly = sp.Poly(sp.expand(theta), phi)
    except sp.PolynomialError:
        return None
    if poly.degree() != 1:
        return None
    beta, alpha = poly.all_coeffs()
    if not (alpha.is_number and beta.is_number and alpha.is_real and beta.is_real and beta != 0):
        return None
    lo, hi = alpha - abs(beta) * sp.pi, alpha + abs(beta) * sp.pi
    k = sp.floor((alpha / sp.pi + 1) / 2)          # the k with α in [(2k−1)π, (2k+1)π)
    if not (bool(lo >= (2 * k - 1) * sp.pi) and bool(hi <= (2 * k + 1) * sp.pi)):
        return None
    return theta - 2 * sp.pi * k


def resolve_atan2(e: sp.Expr, zeta: sp.Symbol, phi: sp.Symbol, cbox: Box) -> tuple[sp.Expr, list[str]]:
    """``e`` with each atan2 that the module doc's rule decides replaced; the unresolved ones named."""
    from .inverse import _atan2_angle
    left = []
    rep = {}
    for at in sorted(e.atoms(sp.atan2), key=sstr):
        info = _atan2_angle(at, (phi,), {}, cbox)
        val = _angle_on_chart(info[0], phi) if info is not None else None
        if val is None:
            left.append(sstr(at))
        else:
            rep[at] = val
    return (e.xreplace(rep) if rep else e), left


def describe() -> str:
    return "chart x = (sqrt(1-ζ²) cos φ, sqrt(1-ζ²) sin φ, ζ) on (-1, 1) × (-π, π), dA = dζ dφ"
