"""The identity proved on the inverse side for a map onto the unit sphere, in the (ζ, φ) chart.

Theorem used.  Let ``S`` be the declared inverse, ``C`` the chart of :mod:`.sphere_chart` on
``R = (-1, 1) × (-π, π)`` and ``G = S∘C``.  If

(a) ``S(T(u)) = u`` on the open cube (the inverse check, :mod:`.inverse`, proved symbolically;
    so T is injective): a premise, ``evidence["premises"] = ["inverse"]``, which ``prove``
    checks against the spec's own inverse check,
(b) ``|T(u)|² = 1`` identically on the cube (symbolic), and
(c) ``(w·pdf)(C(ζ, φ))² = det(J_G(ζ, φ))² · p_in(G(ζ, φ))²`` identically on R, per branch of
    G's Piecewise (atan2 of the chart point resolved by the rule of :mod:`.sphere_chart`;
    a branch false on R by interval arithmetic is vacuous),

then for a.e. u, with ``V = C⁻¹∘T`` (smooth where T(u) avoids the chart's null set N and V(u)
avoids G's branch boundaries): ``T = C∘V`` so ``det(J_TᵀJ_T) = det(J_V)²·det(J_CᵀJ_C) = det(J_V)²``,
and ``G∘V = S∘T = id`` gives ``det J_G(V(u))·det J_V(u) = 1``; (c) at ``(ζ, φ) = V(u)`` is then
``det(J_TᵀJ_T)·pdf(T(u))² = p_in(u)²``, the squared identity of :mod:`.identity` (the sign
check completes it).  The excluded u are null: they are where an analytic function of u (the
pieces of T composed with the poles' ``z = ±1``, the seam's ``y = 0`` or a branch boundary of
G) vanishes; vanishing on an open set would put T's image of that set inside a curve or a
point, which no injective continuous map of an open set of R² does (invariance of domain).

Recorded in the certificate as the form ``inverse_side`` with ``chart`` set, the variant that
proved (b) and the steps of (c); a replay re-executes (b) and (c) by their recorded steps (an
older record also carries (a)'s steps, which replay with it).
"""
from __future__ import annotations

from typing import Any, Optional

import sympy as sp

from ..derive import det_explicit, jacobian
from ..model import CheckResult, Spec
from . import sphere_chart
from .core import Context, Runner, canon, is_zero, piecewise_branches, sstr, variant_sub
from .inverse_side import _branch_job, proved, replay_branches

_UNIT_VARIANTS = ("raw", "interval")


def applies(spec: Spec) -> bool:
    return spec.inverse is not None and sphere_chart.applies(spec)


def _unit(spec: Spec, ctx: Context, variant: str) -> bool:
    """(b): Σ T_i(u)² − 1 canonicalises to 0 (after the variant's interval substitution)."""
    T = [t.xreplace(ctx.base) for t in spec.transform]
    sub = variant_sub(variant, ctx.interval, ctx.inputs)
    return is_zero(canon(sum(t ** 2 for t in T).xreplace(sub) - 1))


def _x_residual(spec: Spec, ctx: Context) -> tuple[Optional[str], sp.Expr, Context]:
    """(None, (w·pdf)(C)² − det(J_G)²·p_in(G)², the chart context), or (why, 0, ctx)."""
    zeta, phi = sphere_chart.symbols(spec)
    cpt = sphere_chart.point(spec, zeta, phi)
    cbox = sphere_chart.box(ctx, zeta, phi)
    G = []
    for u, e in zip(spec.inputs, spec.inverse):
        g, left = sphere_chart.resolve_atan2(e.xreplace(ctx.base).xreplace(cpt), zeta, phi, cbox)
        if left:
            return (f"{u}: atan2 on the chart not resolved: {left[0][:120]}", sp.Integer(0), ctx)
        G.append(g)
    Gm = sp.Matrix(G)
    d = det_explicit(jacobian(Gm, sp.Matrix([zeta, phi])))
    pin = spec.input_pdf.xreplace(ctx.base).xreplace(dict(zip(spec.inputs, G)))
    pdf = spec.pdf.xreplace(ctx.base).xreplace(cpt)
    return (None, pdf ** 2 - d ** 2 * pin ** 2, sphere_chart.chart_context(ctx, zeta, phi))


def x_job(spec: Spec, ctx: Context) -> tuple[Optional[str], Any]:
    """(None, record without the inverse's steps) if (b) and (c) hold, else (why, None)."""
    unit = next((v for v in _UNIT_VARIANTS if _unit(spec, ctx, v)), None)
    if unit is None:
        return ("|T| = 1 not proved", None)
    why, r, cctx = _x_residual(spec, ctx)
    if why is not None:
        return (why, None)
    steps = []
    for rb, cond in piecewise_branches(r):
        st = _branch_job(rb, cond, cctx)
        if st is None:
            return (f"chart residual not 0 on branch {sstr(cond)[:120]}", None)
        steps.append(st)
    return (None, {"chart": sphere_chart.CHART, "unit": unit, "steps": steps})


def replay_x_job(spec: Spec, ctx: Context, rec: dict) -> Optional[str]:
    """None if (b) and (c) reproduce by their recorded steps, else why not."""
    if rec.get("chart") != sphere_chart.CHART:
        return f"unknown chart {rec.get('chart')!r}"
    unit = rec.get("unit")
    if unit not in _UNIT_VARIANTS or not _unit(spec, ctx, unit):
        return f"|T| = 1 is not proved by the recorded variant {unit!r}"
    why, r, cctx = _x_residual(spec, ctx)
    if why is not None:
        return why
    return replay_branches(r, cctx, rec.get("steps") or [])


def result(spec: Spec, ctx: Context, run: Runner, t0: float, method: str, rec: dict) -> CheckResult:
    assumptions = list(ctx.assumptions) + [sphere_chart.describe()]
    if rec.get("unit") == "interval":
        assumptions += ctx.variant_assumptions("interval")
    return proved(run, t0, method, "inverse side on the sphere: (w·pdf)² = det(J_{T⁻¹∘C})²·p_in(T⁻¹∘C)² "
                  "in the (ζ, φ) chart C, |T| = 1 proved", "sphere chart", assumptions, rec)



