"""Normalisation by the image (m = n, Lebesgue measure, box support, declared inverse S).

Theorem used.  Let U = (0,1)^n and let the identity ``|det J_T(u)|·pdf(T(u)) = p_in(u)`` a.e.
on U (the identity and sign checks) and ``S(T(u)) = u`` on U (the inverse check, so T is
injective) be PROVED.  If moreover

(a) ``T(u)`` lies in the support for almost every u: ``lo_i <= T_i(u) <= hi_i`` on the closed
    cube and each ``where`` relation at ``T(u)`` is true a.e. on the cube (interval arithmetic,
    :mod:`.interval`, after a recorded simplification of the relation);
(b) ``S`` maps the support into the closed cube: ``0 <= S_i(x) <= 1`` wherever the ``where``
    relations hold in the box (interval arithmetic; each ``atan2`` may be generalised to a free
    angle in [-π, π], a superset of its values), and
(c) ``T(S(x)) = x`` on the support (symbolic, per branch, a branch shown empty on the
    support by interval arithmetic is vacuous),

then a.e. x in the support is ``T(S(x))`` with ``S(x)`` in the closed cube, whose boundary is
null and whose image under the locally Lipschitz T (S(x) on the boundary is a level set of an
analytic S_i that is not constant, by S(T(u)) = u) adds nothing: the support equals T(U) up to a
null set, and by the change of variables ``∫_support pdf dx = ∫_U |det J_T| pdf(T(u)) du =
∫_U p_in du = 1``.

The result is PROVED with ``requires: identity, sign, inverse`` in its evidence: ``prove``
counts it only when those three are PROVED for the same spec (else it is not used).  The
certificate records the simplification of each relation and the step of each branch of (c);
a replay re-runs the interval searches of (a), (b) and re-executes (c)'s steps.
"""
from __future__ import annotations

from typing import Any, Optional

import sympy as sp

from ..model import Spec
from . import ae_rewrite, inverse_side
from .core import Context, apply_strategy, is_zero, piecewise_branches, sstr
from .interval import INF, compile_expr, decide_boxes, initial_box, nonneg_boxes

KIND = "image"
REQUIRES = ("identity", "sign", "inverse")
BOXES = 20000
_REL_PLAN = ("none", "cancel", "trigsimp", "simplify")
_PLAN = ("cancel", "canon", "trigsimp", "simplify")


def applies(spec: Spec) -> bool:
    return inverse_side.applies(spec)


def _rel_simplify(d: sp.Expr, how: str) -> sp.Expr:
    if how == "none":
        return d
    if how == "cancel":
        return sp.cancel(d)
    if how == "trigsimp":
        return sp.cancel(sp.trigsimp(d))
    return sp.simplify(d)


def _relation(w: sp.Basic, d: sp.Expr) -> sp.Basic:
    """``w`` rewritten as ``d op 0`` (``d`` = lhs - rhs, simplified)."""
    return type(w)(d, 0, evaluate=False) if isinstance(w, sp.core.relational.Relational) else w


def _tmap(spec: Spec, ctx: Context) -> dict:
    return dict(zip(spec.outputs, (t.xreplace(ctx.base) for t in spec.transform)))


def _where_at_T(spec: Spec, ctx: Context, w: sp.Basic, how: str) -> bool:
    """``w(T(u))`` true a.e. on the closed cube × param box after the simplification ``how``."""
    if not isinstance(w, sp.core.relational.Relational):
        return False
    wt = w.xreplace(ctx.base).xreplace(_tmap(spec, ctx))
    if wt is sp.true or wt is sp.false:
        return wt is sp.true            # sympy decided it from the symbols' assumptions
    if not isinstance(wt, sp.core.relational.Relational):
        return False
    d = _rel_simplify(wt.lhs - wt.rhs, how)
    if d.free_symbols - set(ctx.inputs) - set(ctx.params):
        return False
    got = decide_boxes(_relation(w, d), initial_box(ctx.inputs, ctx.ranges), BOXES)
    return got is not None and got[0] is True


def _xbox(spec: Spec, ctx: Context, positive: list) -> tuple[dict, dict, dict]:
    """(x symbol map, interval box over x and params, the x-ranges as sympy ends)."""
    xs = {o: (sp.Symbol(o.name, positive=True) if o in positive else o) for o in spec.outputs}
    box = initial_box((), ctx.ranges)
    pbox = dict(box)
    ranges = {}
    for o, lo, hi in spec.support.box:
        lo_e, hi_e = sp.sympify(lo).xreplace(ctx.base), sp.sympify(hi).xreplace(ctx.base)
        ranges[xs[o]] = (lo_e, hi_e)
        lo_iv = (-INF, -INF) if lo_e == -sp.oo else compile_expr(lo_e)(pbox)
        hi_iv = (INF, INF) if hi_e == sp.oo else compile_expr(hi_e)(pbox)
        box[xs[o]] = (lo_iv[0], hi_iv[1])          # outward: a superset of every param's box
    return xs, box, ranges


def _support_cond(spec: Spec, ctx: Context, xs: dict) -> sp.Basic:
    """The support in x (the box bounds, which may depend on params, and the ``where`` relations)."""
    parts = []
    for o, lo, hi in spec.support.box:
        x = xs[o]
        lo_e, hi_e = sp.sympify(lo).xreplace(ctx.base), sp.sympify(hi).xreplace(ctx.base)
        if lo_e != -sp.oo and lo_e.free_symbols:
            parts.append(sp.GreaterThan(x, lo_e, evaluate=False))
        if hi_e != sp.oo and hi_e.free_symbols:
            parts.append(sp.LessThan(x, hi_e, evaluate=False))
    parts += [w.xreplace(ctx.base).xreplace(xs) for w in spec.support.where]
    return sp.And(*parts) if parts else sp.true


def _generalise_atan2(e: sp.Expr) -> tuple[sp.Expr, dict]:
    """Each atan2(Y, X) replaced by a free angle θ_k ∈ [-π, π] (a superset of its values)."""
    terms = sorted(e.atoms(sp.atan2), key=sstr)
    rep = {a: sp.Symbol(f"theta_{k}", real=True) for k, a in enumerate(terms)}
    return e.xreplace(rep), {t: (-sp.pi, sp.pi) for t in rep.values()}


def _slack(rel: sp.Basic) -> Optional[sp.Expr]:
    """g with ``rel`` equivalent to g > 0 (or g >= 0): lhs - rhs for >, >=, rhs - lhs for <, <=;
    None for anything else."""
    if isinstance(rel, (sp.StrictGreaterThan, sp.GreaterThan)):
        return rel.lhs - rel.rhs
    if isinstance(rel, (sp.StrictLessThan, sp.LessThan)):
        return rel.rhs - rel.lhs
    return None


def _entailed(target: sp.Expr, cond: sp.Basic, box: Optional[dict] = None, outs: frozenset = frozenset()) -> bool:
    """``target >= 0`` follows from one relation ``g > 0`` (or ``g >= 0``) of the conjunction
    ``cond``: ``target - g`` cancels to a number >= 0, or ``target/g`` is a function of the params
    alone (no output among ``outs``) that is > 0 on ``box``."""
    rels = cond.args if isinstance(cond, sp.And) else (cond,)
    for w in rels:
        g = _slack(w)
        if g is None:
            continue
        d = sp.cancel(target - g)
        if d.is_number and d.is_real and d >= 0:
            return True
        q = sp.cancel(target / g)
        params = {k for k in (box or {}) if not str(k) in outs}
        if box is not None and q.free_symbols <= params and \
                nonneg_boxes(q, sp.true, box, BOXES, strict=True) is not None:
            return True                 # target = q·g with q > 0
    return False


def _bound(target: sp.Expr, cond: sp.Basic, box: dict, outs: frozenset = frozenset()) -> bool:
    """target >= 0 wherever ``cond`` holds on ``box``: entailed by a relation of ``cond``, or by
    interval arithmetic."""
    return _entailed(target, cond, box, outs) or nonneg_boxes(target, cond, box, BOXES) is not None


def _in_cube(s: sp.Expr, cond: sp.Basic, box: dict, generalise: bool, outs: frozenset = frozenset()) -> bool:
    """0 <= s <= 1 wherever ``cond`` holds on ``box`` (interval arithmetic); ``outs``: the names
    of the output coordinates."""
    if not generalise:
        return _bound(s, cond, box, outs) and _bound(1 - s, cond, box, outs)
    if generalise:
        s, extra = _generalise_atan2(s)
        if not extra:
            return False
        box = dict(box)
        box.update(initial_box((), extra))
    return (nonneg_boxes(s, cond, box, BOXES) is not None
            and nonneg_boxes(1 - s, cond, box, BOXES) is not None)


def _outs(spec: Spec) -> frozenset:
    return frozenset(o.name for o in spec.outputs)


def _round_trip(spec: Spec, ctx: Context, xs: dict) -> list[sp.Expr]:
    """T_i(S(x)) - x_i."""
    S = {u: e.xreplace(ctx.base).xreplace(xs) for u, e in zip(spec.inputs, spec.inverse)}
    return [t.xreplace(ctx.base).xreplace(S) - xs[o] for o, t in zip(spec.outputs, spec.transform)]


def _cuts(cond: sp.Basic, ranges: dict, box: dict) -> dict:
    """Per output x with a finite range [lo, hi], the points where a relation of ``cond`` linear
    in x alone changes (``x < c``): roots in the params proved strictly inside (lo, hi) over the
    param box, at most one per output (so their order is trivial)."""
    pbox = {k: v for k, v in box.items() if k not in ranges}
    out: dict = {}
    for a in sorted(cond.atoms(sp.core.relational.Relational), key=sstr):
        d = sp.expand(a.lhs - a.rhs)
        xs = d.free_symbols & set(ranges)
        if len(xs) != 1:
            continue
        x = next(iter(xs))
        lo, hi = ranges[x]
        if x in out or lo in (sp.oo, -sp.oo) or hi in (sp.oo, -sp.oo):
            continue
        try:
            poly = sp.Poly(d, x)
        except sp.PolynomialError:
            continue
        if poly.degree() != 1:
            continue
        c1, c0 = poly.all_coeffs()
        root = sp.cancel(-c0 / c1)
        if root.free_symbols - set(pbox) or c1.free_symbols & set(ranges):
            continue
        if (nonneg_boxes(root - lo, sp.true, pbox, BOXES, strict=True) is not None
                and nonneg_boxes(hi - root, sp.true, pbox, BOXES, strict=True) is not None):
            out[x] = root
    return out


def _vacuous_on_cells(cond: sp.Basic, supp: sp.Basic, box: dict, ranges: dict) -> bool:
    """``cond`` ∧ support is empty on each cell that the linear branch points of ``cond`` cut the
    output box into: each cell on the exact chart x = a + (b - a)·τ, τ ∈ [0, 1] (interval
    arithmetic; the cells tile the box up to their null boundaries)."""
    cuts = _cuts(cond, ranges, box)
    if not cuts:
        return False
    cells: list[dict] = [{}]
    for x, r in sorted(cuts.items(), key=lambda kv: str(kv[0])):
        lo, hi = ranges[x]
        cells = [dict(c, **{x.name: (x, a, b)}) for c in cells for a, b in ((lo, r), (r, hi))]
    both = sp.And(cond, supp)
    for cell in cells:
        chart, cbox = {}, {k: v for k, v in box.items() if k not in [x for x, _, _ in cell.values()]}
        for x, a, b in cell.values():
            tau = sp.Symbol(f"tau_{x.name}", positive=True)
            chart[x] = a + (b - a) * tau
            cbox.update(initial_box((tau,), {}))
        c = both.xreplace(chart)
        if c is sp.false:
            continue
        from .branches import resolve_on_box
        c = resolve_on_box(c, cbox)
        got = decide_boxes(c, cbox, BOXES) if c.free_symbols <= set(cbox) else None
        if got is None or got[0] is not False:
            return False
    return True


def _branch_step(r: sp.Expr, cond: sp.Basic, supp: sp.Basic, box: dict, ranges: Optional[dict] = None) -> Optional[str]:
    """'vacuous' if interval arithmetic shows ``cond`` ∧ support empty (on the whole box, or
    'vacuous_cells' on each cell of its linear branch points), else a strategy giving 0."""
    if cond is not sp.true:
        got = decide_boxes(sp.And(cond, supp), box, BOXES)
        if got is not None and got[0] is False:
            return "vacuous"
        if ranges is not None and _vacuous_on_cells(cond, supp, box, ranges):
            return "vacuous_cells"
    rw = ae_rewrite.rewrite(r, box)
    for strat in _PLAN:      # each strategy on the residual, then on its interval rewrite
        for name, e in ((strat, r), (_RW + strat, rw)):
            if name != strat and rw == r:
                continue
            try:
                if is_zero(apply_strategy(e, "raw", strat, {}, ())):
                    return name
            except Exception:
                continue
    return None


_RW = "interval_rewrite+"


def _check_branch(r: sp.Expr, cond: sp.Basic, supp: sp.Basic, box: dict, step: str,
                  ranges: Optional[dict] = None) -> bool:
    if step == "vacuous":
        got = decide_boxes(sp.And(cond, supp), box, BOXES)
        return got is not None and got[0] is False
    if step == "vacuous_cells":
        return cond is not sp.true and ranges is not None and _vacuous_on_cells(cond, supp, box, ranges)
    if step.startswith(_RW):
        step, r = step[len(_RW):], ae_rewrite.rewrite(r, box)
    return step in _PLAN and is_zero(apply_strategy(r, "raw", step, {}, ()))


def _entailed_by_where(spec: Spec, ctx: Context, o: sp.Symbol, lo: sp.Expr, hi: sp.Expr) -> bool:
    """``-R <= o <= R`` follows from a ``where`` relation ``P < Q`` (proved at T(u) separately):
    ``R² - o² - (Q - P) >= 0`` for every real x (interval arithmetic with the outputs on the real
    line), as for the disk ``x² + y² < R²``.  Only for a symmetric box side."""
    R = sp.sympify(hi).xreplace(ctx.base)
    if sp.sympify(lo).xreplace(ctx.base) != -R or R in (sp.oo, -sp.oo):
        return False
    box = initial_box((), ctx.ranges)
    for x in spec.outputs:
        box[x] = (-INF, INF)
    pbox = {k: v for k, v in box.items() if k in ctx.params}
    if not R.free_symbols <= set(pbox) or nonneg_boxes(R, sp.true, pbox, BOXES) is None:
        return False
    for w in spec.support.where:
        gap = _slack(w.xreplace(ctx.base))
        if gap is None:
            continue
        if nonneg_boxes(sp.expand(R ** 2 - o ** 2 - gap), sp.true, box, BOXES) is not None:
            return True
    return False


def _bounds(spec: Spec, ctx: Context) -> tuple[Optional[str], list[sp.Symbol]]:
    """(None, outputs proved >= 0) if T(cube) lies in the support box a.e. (each side by a
    ``where`` relation that entails it, else by interval arithmetic on the cube), else (why, [])."""
    if not spec.support.where:
        return inverse_side.bounds_job(spec, ctx)
    box = initial_box(ctx.inputs, ctx.ranges)
    tmap = _tmap(spec, ctx)
    pbox = {p: v for p, v in box.items() if p in ctx.params}
    positive: list[sp.Symbol] = []
    for o, lo, hi in spec.support.box:
        if not _entailed_by_where(spec, ctx, o, lo, hi):
            t = tmap[o]
            for b, sgn in ((lo, 1), (hi, -1)):
                b = sp.sympify(b).xreplace(ctx.base)
                if b in (sp.oo, -sp.oo):
                    continue
                if nonneg_boxes(sgn * (t - b), sp.true, box) is None:
                    return (f"T maps into {o} in [{sstr(lo)}, {sstr(hi)}] not proved", [])
        lo_e = sp.sympify(lo).xreplace(ctx.base)
        if lo_e not in (sp.oo, -sp.oo) and nonneg_boxes(lo_e, sp.true, pbox) is not None:
            positive.append(o)
    return (None, positive)


def search_job(spec: Spec, ctx: Context) -> tuple[Optional[str], Optional[dict]]:
    """(None, record) if (a), (b), (c) of the module doc hold, else (why, None)."""
    why, positive = _bounds(spec, ctx)
    if why is not None:
        return (why, None)
    rec: dict[str, Any] = {"kind": KIND, "positive": sorted(o.name for o in positive), "where": [], "cube": [],
                           "round_trip": []}
    for w in spec.support.where:
        how = next((h for h in _REL_PLAN if _where_at_T(spec, ctx, w, h)), None)
        if how is None:
            return (f"where relation {sstr(w)} at T(u) not proved on the cube", None)
        rec["where"].append(how)
    xs, box, ranges = _xbox(spec, ctx, positive)
    supp = _support_cond(spec, ctx, xs)
    for u, e in zip(spec.inputs, spec.inverse):
        s = e.xreplace(ctx.base).xreplace(xs)
        how = next((g for g in (False, True) if _in_cube(s, supp, box, g, _outs(spec))), None)
        if how is None:
            return (f"T⁻¹ maps the support into 0 <= {u} <= 1 not proved", None)
        rec["cube"].append("atan2 generalised" if how else "direct")
    for o, r in zip(spec.outputs, _round_trip(spec, ctx, xs)):
        steps = []
        for rb, cond in piecewise_branches(r):
            st = _branch_step(rb, cond, supp, box, ranges)
            if st is None:
                return (f"T(T⁻¹(x)) = x not proved for {o} on {sstr(cond)[:120]}", None)
            steps.append(st)
        rec["round_trip"].append(steps)
    return (None, rec)


def replay_job(spec: Spec, ctx: Context, rec: dict) -> tuple[Optional[str], None]:
    """None if every recorded step reproduces (interval searches re-run, strategies re-executed)."""
    why, positive = _bounds(spec, ctx)
    if why is not None:
        return (why, None)
    if sorted(o.name for o in positive) != sorted(rec.get("positive") or []):
        return ("positivity of the coordinates differs from the certificate", None)
    where = list(rec.get("where") or [])
    if len(where) != len(spec.support.where):
        return (f"{len(spec.support.where)} where relations, the certificate records {len(where)}", None)
    for w, how in zip(spec.support.where, where):
        if how not in _REL_PLAN or not _where_at_T(spec, ctx, w, how):
            return (f"where relation {sstr(w)} at T(u) is not proved by {how!r}", None)
    xs, box, ranges = _xbox(spec, ctx, positive)
    supp = _support_cond(spec, ctx, xs)
    cube = list(rec.get("cube") or [])
    if len(cube) != spec.n:
        return (f"{spec.n} inverse components, the certificate records {len(cube)}", None)
    for e, how in zip(spec.inverse, cube):
        if how not in ("direct", "atan2 generalised") or \
                not _in_cube(e.xreplace(ctx.base).xreplace(xs), supp, box, how != "direct", _outs(spec)):
            return (f"T⁻¹ maps the support into the cube is not proved ({how!r})", None)
    rts = list(rec.get("round_trip") or [])
    res = _round_trip(spec, ctx, xs)
    if len(rts) != len(res):
        return (f"{len(res)} round-trip residuals, the certificate records {len(rts)}", None)
    for o, r, steps in zip(spec.outputs, res, rts):
        brs = piecewise_branches(r)
        if len(brs) != len(steps or []):
            return (f"{o}: {len(brs)} branches, the certificate records {len(steps or [])}", None)
        for (rb, cond), st in zip(brs, steps):
            if not _check_branch(rb, cond, supp, box, str(st), ranges):
                return (f"T(T⁻¹(x)) = x for {o} on {sstr(cond)[:120]}: {st!r} does not reproduce", None)
    return (None, None)


def describe() -> str:
    return ("change of variables over T's image: T(cube) ⊂ support and T⁻¹(support) ⊂ cube by interval "
            "arithmetic, T(T⁻¹(x)) = x proved; with the identity, sign and inverse PROVED, ∫ = ∫_cube p_in = 1")
