"""Symbolic proof of normalisation: ∫_support pdf dμ = 1 for all params in range.

dμ includes a measure density.  Rules: sympy ``integrate`` must return a closed
form (an unevaluated Integral is not a value).  On the sphere the axis
coordinates ``a ∈ (lo, hi)``, ``b, c = sqrt(1−a²)·(cos φ, sin φ)``,
``dA = da dφ`` are used; on a box a disk condition x² + y² < R² proved inside
the box goes polar (``dA = r dr dφ``); conditions linear in one coordinate
become integration bounds only when proved to lie within the box.  On a triangle
with corners v0, v1, v2 (e1 = v1 - v0, e2 = v2 - v0, params positive/nonnegative per
their ranges): ∫ f dA = ∫_0^1 ∫_0^(1-s) f(v0 + s e1 + t e2) |e1 × e2| dt ds, with the
``where`` relations as a Piecewise indicator of the integrand.  Piecewise
values are decided from the parameter ranges (interval substitution of
:mod:`.core`); PROVED only when every branch is the literal 1.  A value that is
a number ≠ 1, or ≠ 1 at the parameter midpoint, is FAILED.
"""
from __future__ import annotations

import itertools
import time
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..localise import name_constant
from .. import domains
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from . import branches, image_norm
from .interval import initial_box
from .core import (REPLAY_METHOD, Context, Runner, Undecided, decide_rel, exact, factor_sums, make_context, mid_params,
                   num_at, replay, replay_failure, resolve_piecewise, sstr)


def _linear_bound(cond: sp.Basic, a: sp.Symbol, sub: dict) -> Optional[tuple[str, sp.Expr]]:
    """A relation linear in ``a`` alone as ('lo'|'hi', bound), else None."""
    if not isinstance(cond, (sp.StrictGreaterThan, sp.GreaterThan, sp.StrictLessThan, sp.LessThan)):
        return None
    d = sp.expand(cond.lhs - cond.rhs)
    try:
        poly = sp.Poly(d, a)
    except sp.PolynomialError:
        return None
    if poly.degree() != 1:
        return None
    c1, c0 = poly.all_coeffs()
    if c1.free_symbols & {a}:
        return None
    s1 = True if factor_sums(c1.xreplace(sub)).is_positive else \
        (False if factor_sums(c1.xreplace(sub)).is_negative else None)
    if s1 is None:
        return None
    bound = sp.cancel(-c0 / c1)
    greater = isinstance(cond, (sp.StrictGreaterThan, sp.GreaterThan))
    return ("lo" if greater == s1 else "hi", bound)


def _tighten(lo: sp.Expr, hi: sp.Expr, conds: list, a: sp.Symbol, sub: dict,
             outs: set) -> tuple[sp.Expr, sp.Expr, list]:
    """Turn conditions linear in ``a`` alone into bounds proved to lie in [lo, hi]; return the rest.

    A condition that provably always holds on [lo, hi] is dropped.
    """
    rest = []
    for c in conds:
        lb = _linear_bound(c, a, sub) if (c.free_symbols & outs) == {a} else None
        if lb is None:
            rest.append(c)
            continue
        side, b = lb
        above_lo = decide_rel(sp.GreaterThan(b, lo, evaluate=False), sub)
        below_hi = decide_rel(sp.LessThan(b, hi, evaluate=False), sub)
        if side == "lo" and decide_rel(sp.LessThan(b, lo, evaluate=False), sub) is True:
            continue
        if side == "hi" and decide_rel(sp.GreaterThan(b, hi, evaluate=False), sub) is True:
            continue
        if above_lo is True and below_hi is True:
            if side == "lo":
                lo = b
            else:
                hi = b
        else:
            rest.append(c)
    return lo, hi, rest


def _is_disk(cond: sp.Basic, x: sp.Symbol, y: sp.Symbol) -> Optional[sp.Expr]:
    """R² if cond is x² + y² < R² (any orientation/strictness), else None."""
    if isinstance(cond, (sp.StrictLessThan, sp.LessThan)):
        d = sp.expand(cond.lhs - cond.rhs)
    elif isinstance(cond, (sp.StrictGreaterThan, sp.GreaterThan)):
        d = sp.expand(cond.rhs - cond.lhs)
    else:
        return None
    c = sp.expand(d - x ** 2 - y ** 2)
    if c.free_symbols & {x, y}:
        return None
    return -c


def _integrate(f: sp.Expr, *lims: tuple) -> sp.Expr:
    val = sp.integrate(f, *lims)
    if val.has(sp.Integral):
        raise ValueError("integral left unevaluated")
    return val


def _sphere_job(f: sp.Expr, outs: tuple, where: tuple, sub: dict) -> tuple[sp.Expr, str]:
    """∫_{S²∩where} f dA with the axis a chosen so univariate conditions become bounds."""
    axis = 2
    uni = {tuple(sorted((c.free_symbols & set(outs)), key=str)) for c in where}
    if len(uni) == 1 and len(next(iter(uni))) == 1:
        axis = outs.index(next(iter(uni))[0])
    a, b, c = outs[axis], outs[(axis + 1) % 3], outs[(axis + 2) % 3]
    phi = sp.Symbol("phi_", real=True)
    lo, hi, rest = _tighten(sp.Integer(-1), sp.Integer(1), list(where), a, sub, set(outs))
    rho = sp.sqrt(1 - a ** 2)
    g = f.xreplace({b: rho * sp.cos(phi), c: rho * sp.sin(phi)})
    arc = _arc(rest, b, c) if rest else None
    if arc is not None:
        desc = (f"{a} in ({sstr(lo)}, {sstr(hi)}), {b} = sqrt(1-{a}**2)*cos(phi), {c} = sqrt(1-{a}**2)*sin(phi), "
                f"phi in ({sstr(arc[0])}, {sstr(arc[1])}), dA = d{a} dphi")
        if arc[0] == arc[1]:
            return sp.Integer(0), desc
        return _integrate(g, (phi, arc[0], arc[1]), (a, lo, hi)), desc
    if rest:
        g = sp.Piecewise((g, sp.And(*[r.xreplace({b: rho * sp.cos(phi), c: rho * sp.sin(phi)}) for r in rest])),
                         (0, True))
    desc = f"{a} in ({sstr(lo)}, {sstr(hi)}), {b} = sqrt(1-{a}**2)*cos(phi), {c} = sqrt(1-{a}**2)*sin(phi), dA = d{a} dphi"
    if not g.has(phi):
        return 2 * sp.pi * _integrate(g, (a, lo, hi)), desc
    return _integrate(g, (phi, 0, 2 * sp.pi), (a, lo, hi)), desc


def _half_plane(cond: sp.Basic, b: sp.Symbol, c: sp.Symbol) -> Optional[sp.Expr]:
    """θ₀ if ``cond`` is ``p·b + q·c > 0`` (or ≥, <, ≤ rewritten so) with real numbers p, q not
    both 0: on the chart (b, c) = ρ(cos φ, sin φ), ρ > 0, it is cos(φ − θ₀) > 0 (up to the null
    set of equality), θ₀ = atan2(q, p)."""
    if isinstance(cond, (sp.StrictGreaterThan, sp.GreaterThan)):
        d = cond.lhs - cond.rhs
    elif isinstance(cond, (sp.StrictLessThan, sp.LessThan)):
        d = cond.rhs - cond.lhs
    else:
        return None
    d = sp.expand(d)
    if d.free_symbols - {b, c}:
        return None
    try:
        poly = sp.Poly(d, b, c)
    except sp.PolynomialError:
        return None
    if not poly.is_homogeneous or poly.total_degree() != 1:
        return None
    p, q = poly.coeff_monomial(b), poly.coeff_monomial(c)
    if not (p.is_real and q.is_real and p.is_number and q.is_number) or (p == 0 and q == 0):
        return None
    return sp.atan2(q, p)


def _arc(conds: list, b: sp.Symbol, c: sp.Symbol) -> Optional[tuple[sp.Expr, sp.Expr]]:
    """The arc (L, H) of φ where every half-plane condition of ``conds`` holds (L = H: empty), or
    None unless all of them are half-planes.  Each is the open half circle (θ₀ − π/2, θ₀ + π/2)
    mod 2π; an arc of length <= π meets at most one of a half circle's copies, so the
    intersection stays one arc (exact comparisons of numbers)."""
    thetas = [_half_plane(w, b, c) for w in conds]
    if any(t is None for t in thetas):
        return None
    half = sp.pi / 2
    lo, hi = thetas[0] - half, thetas[0] + half
    for t in thetas[1:]:
        hits = []
        for k in range(-2, 3):
            a, z = sp.Max(lo, t - half + 2 * sp.pi * k), sp.Min(hi, t + half + 2 * sp.pi * k)
            if bool(a < z):
                hits.append((a, z))
        if len(hits) > 1:
            return None
        if not hits:
            return (lo, lo)
        lo, hi = hits[0]
    return (lo, hi)


def _triangle_job(f: sp.Expr, outs: tuple, verts: tuple, where: tuple) -> tuple[sp.Expr, str]:
    """∫_triangle f dA over the barycentric parametrisation x = v0 + s e1 + t e2, s, t >= 0, s + t <= 1."""
    s_, t_ = sp.Symbol("s_", nonnegative=True), sp.Symbol("t_", nonnegative=True)
    v0, v1, v2 = (sp.Matrix(v) for v in verts)
    e1, e2 = v1 - v0, v2 - v0
    cross = e1.cross(e2)
    jac = sp.sqrt(sp.factor(sp.expand(cross.dot(cross))))
    point = v0 + s_ * e1 + t_ * e2
    sub = dict(zip(outs, point))
    g = f.xreplace(sub) * jac
    if where:
        g = sp.Piecewise((g, sp.And(*[w.xreplace(sub) for w in where])), (0, True))
    desc = (f"triangle: x = v0 + s*e1 + t*e2, s in (0, 1), t in (0, 1 - s), "
            f"dA = |e1 x e2| ds dt = {sstr(jac)} ds dt")
    return _integrate(g, (t_, 0, 1 - s_), (s_, 0, 1)), desc


def _box_job(f: sp.Expr, box: tuple, where: tuple, sub: dict) -> tuple[sp.Expr, str]:
    """∫ over the box ∩ where; a disk condition x²+y² < R² inside the box goes polar."""
    lims = {v: (lo, hi) for v, lo, hi in box}
    outs = [v for v, _, _ in box]
    where = list(where)
    for c in where:
        for x, y in itertools.combinations(outs, 2):
            R2 = _is_disk(c, x, y)
            if R2 is None or not factor_sums(R2.xreplace(sub)).is_positive:
                continue
            R = sp.sqrt(R2)
            inside = all(decide_rel(sp.LessThan(lims[v][0], -R, evaluate=False), sub) is True and
                         decide_rel(sp.GreaterThan(lims[v][1], R, evaluate=False), sub) is True for v in (x, y))
            if not inside:
                continue
            r, phi = sp.Symbol("r_", positive=True), sp.Symbol("phi_", real=True)
            pol = {x: r * sp.cos(phi), y: r * sp.sin(phi)}
            rest = [w.xreplace(pol) for w in where if w is not c]
            g = f.xreplace(pol) * r
            if rest:
                g = sp.Piecewise((g, sp.And(*rest)), (0, True))
            others = [(v, *lims[v]) for v in outs if v not in (x, y)]
            val = _integrate(g, (phi, 0, 2 * sp.pi), (r, 0, R), *others)
            return val, f"polar: {x} = r*cos(phi), {y} = r*sin(phi), r in (0, {sstr(R)}), dA = r dr dphi"
    order = list(reversed(outs))
    rest = where
    bounds = []
    for i, v in enumerate(order):
        lo, hi, rest = _tighten(lims[v][0], lims[v][1], rest, v, sub, set(outs))
        bounds.append((v, lo, hi))
    g = f if not rest else sp.Piecewise((f, sp.And(*rest)), (0, True))
    return _integrate(g, *bounds), "iterated over the box: " + ", ".join(f"{v} in ({sstr(a)}, {sstr(b)})" for v, a, b in bounds)


def _all_branches_one(val: sp.Expr) -> bool:
    if val == 1:
        return True
    if isinstance(val, sp.Piecewise):
        return val.args[-1][1] is sp.true and all(_all_branches_one(sp.simplify(e)) for e, _ in val.args)
    return False


def _norm_value_job(val: sp.Expr, sub: dict, pbox: Optional[dict] = None) -> sp.Expr:
    """Simplify an integral value; Piecewise conditions on params are decided from their
    ranges where possible; 1 (proved) if every remaining branch is 1.  Last, with the param
    box, Min/Max/|.|/sign of params are resolved by interval arithmetic (``Min(1, c) = c`` for
    c <= 9/10)."""
    v = sp.simplify(val)
    if _all_branches_one(v):
        return sp.Integer(1)
    for s in ({}, sub):
        try:
            v2 = sp.simplify(resolve_piecewise(v, s))
        except Undecided:
            continue
        if _all_branches_one(v2):
            return sp.Integer(1)
        v = v2
    if pbox and branches.applies(v):
        v2 = sp.simplify(branches.resolve_on_box(v, pbox))
        if _all_branches_one(v2):
            return sp.Integer(1)
    if pbox:
        v2 = _root_of_squares(v)
        if v2 != v:
            v2 = sp.simplify(branches.resolve_on_box(v2, pbox)) if branches.applies(v2) else sp.simplify(v2)
            if _all_branches_one(v2):
                return sp.Integer(1)
    return v


def _root_of_squares(v: sp.Expr) -> sp.Expr:
    """Each ``b^(k/2)`` (k odd) whose base factors as ``c·Π q_i^(2 m_i)`` (c > 0, real q_i)
    written ``c^(k/2)·Π |q_i|^(m_i k)``, which :func:`branches.resolve_on_box` then decides by the sign of q on the param
    box: ``sqrt(g² - 2g + 1) = |g - 1| = 1 - g`` for g in [0.1, 0.9]."""
    def square_root(x: sp.Expr) -> sp.Expr:
        if not all(s.is_real for s in x.base.free_symbols):
            return x
        try:
            c, fs = sp.factor_list(x.base)
        except sp.PolynomialError:
            return x
        if not (c.is_number and c > 0) or not fs or any(k % 2 for _, k in fs):
            return x
        return c ** x.exp * sp.Mul(*[sp.Abs(q.as_expr()) ** (k * x.exp) for q, k in fs])
    return v.replace(lambda x: isinstance(x, sp.Pow) and x.exp.is_Rational and x.exp.q == 2
                     and x.base.free_symbols and isinstance(x.base, sp.Add), square_root)


def _integration(spec: Spec, ctx: Context) -> Optional[tuple[str, Any, tuple, dict]]:
    """(label, job, args, param substitution) of the integral ∫_support pdf dμ for ``spec``'s domain."""
    b = ctx.base
    f = spec.pdf
    if spec.measure.kind == "density" and spec.measure.density is not None:
        f = f * spec.measure.density
    f = f.xreplace(b)
    where = tuple(w.xreplace(b) for w in spec.support.where)
    psub = {p: ctx.interval[p] for p in ctx.params if p in ctx.interval}
    coords = domains.of(spec).integration(spec)
    where = where + tuple(w.xreplace(b) for w in coords.where)
    if coords.kind == "sphere":
        return "integrate (sphere, axis coordinates)", _sphere_job, (f, tuple(spec.outputs), where, psub), psub
    if coords.kind == "triangle":
        verts = tuple(tuple(exact(c).xreplace(b) for c in v) for v in coords.vertices)
        return ("integrate (triangle, barycentric coordinates)", _triangle_job,
                (f, tuple(spec.outputs), verts, where), psub)
    if coords.kind == "box":
        box = tuple((v, exact(lo).xreplace(b), exact(hi).xreplace(b)) for v, lo, hi in coords.box)
        return "integrate (box)", _box_job, (f, box, where, psub), psub
    return None


def prove_normalisation(spec: Spec, budget: Budget) -> CheckResult:
    """Prove ∫_support pdf dμ = 1 for all params in range (dμ includes a measure density):
    by the image (:mod:`.image_norm`, conditional on the identity, sign and inverse; tried first,
    within IMAGE_SHARE of the budget), else by sympy ``integrate``."""
    t0 = time.monotonic()
    ctx = make_context(spec)
    run = Runner(budget)
    plan = _integration(spec, ctx)
    ev: dict[str, Any] = {"assumptions": ctx.assumptions, "tried": run.tried}

    def result(status: str, msg: str, **extra: Any) -> CheckResult:
        ev.update(extra)
        return CheckResult(check=CheckName.NORMALISATION, status=status, method="symbolic (sympy integrate)",
                           message=msg, evidence=ev, seconds=time.monotonic() - t0)

    if image_norm.applies(spec):
        st2, got = run.run("normalisation by the image (interval arithmetic, T(T⁻¹(x)) = x)",
                           IMAGE_SHARE * budget.total / budget.scale, image_norm.search_job, spec, ctx)
        if st2 == "ok" and got[0] is None:
            run.note("proved (premises: identity, sign, inverse)")
            return _image_result(ctx, run, t0, "symbolic (sympy)", got[1])
        if st2 == "ok":
            run.note(f"not proved: {got[0]}")
    if plan is None:
        st, val, psub = (f"no symbolic integration in {domains.of(spec).integration(spec).kind!r} "
                         "coordinates"), None, {}
    else:
        label, job, args, psub = plan
        st, val = run.run(label, 5.0, job, *args)

    if st != "ok":
        return result(Status.UNKNOWN, f"integral not evaluated within budget ({st})")
    value, coords = val
    run.note("evaluated")
    ev["steps"] = {"coordinates": coords, "integral": sp.srepr(value), "simplified": value != 1}
    if value != 1:
        st, v2 = run.run("simplify integral", 3.0, _norm_value_job, value, psub, initial_box((), ctx.ranges))
        if st == "ok":
            value = v2
    ev["coordinates"] = coords
    ev["integral"] = sstr(value)
    if value == 1:
        return result(Status.PROVED, "∫ pdf dμ = 1 over the support, for all params in range",
                      strategy="sympy integrate + simplify")
    if value.is_number:
        v = complex(sp.N(value, 30))
        return result(Status.FAILED, f"∫ pdf dμ = {sstr(value)} ≈ {v.real:.12g}, not 1",
                      strategy="sympy integrate", value=v.real, named=name_constant(v.real))
    if not value.has(sp.Piecewise):
        mid = mid_params(ctx)
        v = num_at(value, mid, 30)
        if v is not None and abs(v - 1) > 1e-9:
            return result(Status.FAILED, f"∫ pdf dμ = {sstr(value)}, which is {v.real:.12g} at "
                          + ", ".join(f"{k}={x}" for k, x in mid.items()),
                          strategy="sympy integrate", value=v.real, at={str(k): sstr(x) for k, x in mid.items()})
    return result(Status.UNKNOWN, f"integral {sstr(value)[:200]} not simplified to 1")


IMAGE_SHARE = 0.5


def _image_result(ctx: Context, run: Runner, t0: float, method: str, record: dict[str, Any]) -> CheckResult:
    """PROVED by the image, conditional on the identity, sign and inverse (``requires``)."""
    ev: dict[str, Any] = {"assumptions": ctx.assumptions, "tried": run.tried, "strategy": image_norm.describe(),
                          "requires": list(image_norm.REQUIRES), "steps": dict(record),
                          "integral": "1 (change of variables over T's image)"}
    return CheckResult(check=CheckName.NORMALISATION, status=Status.PROVED, method=method,
                       message=("∫ pdf dμ = 1 by the change of variables: the support is T's image up to a "
                                "null set (requires the identity, sign and inverse PROVED)"),
                       evidence=ev, seconds=time.monotonic() - t0)


def normalisation_steps(result: CheckResult) -> Optional[dict[str, Any]]:
    """The replayable record of a PROVED normalisation: coordinates, the integral (srepr), whether
    simplified; or the image route's record (``kind: image``)."""
    return dict(result.evidence["steps"]) if result.status == Status.PROVED and "steps" in result.evidence else None


def _replay_job(job: Any, args: tuple, psub: dict, record: dict[str, Any],
                pbox: Optional[dict] = None) -> tuple[Optional[str], None]:
    """None if the integral is reproduced (same coordinates, same value) and simplifies to 1, else why not."""
    value, coords = job(*args)
    if coords != record.get("coordinates"):
        return (f"coordinates {coords!r} differ from the recorded {record.get('coordinates')!r}", None)
    if sp.srepr(value) != record.get("integral"):
        return (f"integral {sstr(value)[:120]} differs from the recorded one", None)
    if value != 1 and _norm_value_job(value, psub, pbox) != 1:
        return (f"integral {sstr(value)[:120]} does not simplify to 1", None)
    return (None, None)


def replay_normalisation(spec: Spec, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-execute a certificate's integration and simplification (no search) under ``limit`` seconds."""
    t0 = time.monotonic()
    ctx = make_context(spec)
    if record.get("kind") == image_norm.KIND:
        if not image_norm.applies(spec):
            return replay_failure(CheckName.NORMALISATION, "the image route does not apply to this spec",
                                  {"assumptions": ctx.assumptions}, t0)
        run, why, _ = replay("certificate replay: normalisation by the image", limit, image_norm.replay_job,
                             spec, ctx, record)
        if why is not None:
            return replay_failure(CheckName.NORMALISATION, why, {"assumptions": ctx.assumptions, "tried": run.tried},
                                  t0)
        return _image_result(ctx, run, t0, REPLAY_METHOD, record)
    plan = _integration(spec, ctx)
    if plan is None:
        return replay_failure(CheckName.NORMALISATION, "no symbolic integration in this domain's coordinates",
                              {"assumptions": ctx.assumptions}, t0)
    label, job, args, psub = plan
    run, why, _ = replay(f"certificate replay: {label}", limit, _replay_job, job, args, psub, record,
                         initial_box((), ctx.ranges))
    ev: dict[str, Any] = {"assumptions": ctx.assumptions, "tried": run.tried}
    if why is not None:
        return replay_failure(CheckName.NORMALISATION, why, ev, t0)
    ev.update(coordinates=record["coordinates"], integral="1", steps=dict(record),
              strategy="sympy integrate + simplify")
    return CheckResult(check=CheckName.NORMALISATION, status=Status.PROVED, method=REPLAY_METHOD,
                       message="∫ pdf dμ = 1 over the support, for all params in range", evidence=ev,
                       seconds=time.monotonic() - t0)
