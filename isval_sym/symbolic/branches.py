"""Branch resolution by interval arithmetic: per-cell rewriting of |a|, sign(a), Max, Min.

On a branch cell ``{cond} ∩ box`` of a piecewise residual, ``Abs(a)`` is ``a`` where
``a >= 0`` holds on the cell and ``-a`` where ``a <= 0`` does; ``sign(a)`` is ``±1``
likewise (the null set ``a = 0`` is printed as excluded); ``Max(a, b)`` is ``a`` where
``a - b >= 0``, and ``Min`` symmetrically.  Each such fact is proved by the interval
branch-and-bound of :mod:`.interval` (inequalities only).  The rewritten residual is
then an ordinary elementary expression, simplified by the sound strategies of
:mod:`.core`; it is PROVED only when a strategy returns the literal 0.  A cell
condition that interval arithmetic proves false on the whole box makes the branch
vacuous.  A term not decided on the whole cell is replaced by its definition as branches
(``|a| = a`` on ``a >= 0``, ...), which cuts the cell into sub-cells proved one by one.
Replays recompute the resolutions (deterministic) and re-run the strategy.
"""
from __future__ import annotations

from typing import Any, Optional

import sympy as sp

from .core import Context, apply_strategy, is_zero, piecewise_branches, sstr
from .interval import decide_boxes, initial_box, nonneg_boxes

PLAN: tuple[tuple[str, str], ...] = (("raw", "cancel"), ("raw", "canon"), ("interval", "canon"),
                                     ("raw", "simplify"), ("interval", "simplify"))
_KINDS = (sp.Abs, sp.sign, sp.Max, sp.Min)
RESOLVE_BOXES = 2000       # per sign decision (a decision that needs more is left to sub-cells)


def applies(e: sp.Expr) -> bool:
    """Whether ``e`` has a term this module can resolve."""
    return any(e.has(k) for k in _KINDS)


def _resolve_one(x: sp.Expr, cond: sp.Basic, box: dict) -> Optional[tuple[sp.Expr, str]]:
    def ge0(a: sp.Expr) -> bool:
        return nonneg_boxes(a, cond, box, RESOLVE_BOXES) is not None
    if isinstance(x, (sp.Abs, sp.sign)):
        a = x.args[0]
        if ge0(a):
            return (a if isinstance(x, sp.Abs) else sp.Integer(1)), f"{sstr(a)} >= 0"
        if ge0(-a):
            return (-a if isinstance(x, sp.Abs) else sp.Integer(-1)), f"{sstr(a)} <= 0"
        return None
    if isinstance(x, (sp.Max, sp.Min)) and len(x.args) == 2:
        a, b = sorted(x.args, key=sstr)
        is_max = isinstance(x, sp.Max)
        if ge0(a - b):
            return (a if is_max else b), f"{sstr(a)} >= {sstr(b)}"
        if ge0(b - a):
            return (b if is_max else a), f"{sstr(b)} >= {sstr(a)}"
    return None


def resolve(e: sp.Expr, cond: sp.Basic, ctx: Context) -> Optional[tuple[sp.Expr, list[str]]]:
    """``e`` with every Abs/sign/Max/Min resolved on the cell, and the facts used; None if
    some term is not resolved.  Innermost terms first."""
    box = initial_box(ctx.inputs, ctx.ranges)
    facts: list[str] = []
    for _ in range(64):
        terms = [t for t in sp.preorder_traversal(e) if isinstance(t, _KINDS)
                 and not any(s.has(*_KINDS) for s in t.args)]
        if not terms:
            return e, facts
        t = sorted(set(terms), key=sstr)[0]
        got = _resolve_one(t, cond, box)
        if got is None:
            return None
        e = e.xreplace({t: got[0]})
        facts.append(got[1])
    return None


def resolve_on_box(e: sp.Basic, box: dict) -> sp.Basic:
    """``e`` with each |.|, sign, Max, Min whose argument's sign interval arithmetic decides on
    the whole ``box`` rewritten (innermost first); undecided terms are left as they are."""
    for _ in range(64):
        terms = sorted({t for t in sp.preorder_traversal(e) if isinstance(t, _KINDS)
                        and not any(a.has(*_KINDS) for a in t.args) and t.free_symbols <= set(box)}, key=sstr)
        done = False
        for t in terms:
            got = _resolve_one(t, sp.true, box)
            if got is not None:
                e = e.xreplace({t: got[0]})
                done = True
                break
        if not done:
            return e
    return e


def vacuous_job(cond: sp.Basic, ctx: Context) -> Optional[int]:
    """Boxes of an interval proof that ``cond`` is false on the whole box (None if not proved)."""
    got = decide_boxes(cond, initial_box(ctx.inputs, ctx.ranges))
    return got[1] if got is not None and got[0] is False else None


def _as_piecewise(e: sp.Expr) -> sp.Expr:
    """|a| = a on a >= 0 else -a; sign(a) = 1 on a > 0 else -1 (a = 0 excluded as a null set);
    Max, Min of two arguments likewise: the definitions, written as branches."""
    def pw(x: sp.Expr) -> sp.Expr:
        if isinstance(x, sp.Abs):
            a = x.args[0]
            return sp.Piecewise((a, a >= 0), (-a, True))
        if isinstance(x, sp.sign):
            a = x.args[0]
            return sp.Piecewise((1, a > 0), (-1, True))
        if isinstance(x, (sp.Max, sp.Min)) and len(x.args) == 2:
            a, b = sorted(x.args, key=sstr)
            return sp.Piecewise((a, a >= b), (b, True)) if isinstance(x, sp.Max) else sp.Piecewise((a, a <= b), (b, True))
        return x
    return e.replace(lambda x: isinstance(x, _KINDS), pw)


def _zero_step(e: sp.Expr, ctx: Context) -> Optional[tuple[str, str]]:
    for variant, strat in PLAN:
        try:
            val = apply_strategy(e, variant, strat, ctx.interval, ctx.inputs)
        except Exception:
            continue
        if is_zero(val):
            return variant, strat
    return None


def _split_pieces(r: sp.Expr, cond: sp.Basic) -> list[tuple[sp.Expr, sp.Basic]]:
    """The sub-cells of the branch ``cond`` that the unresolved |.|, sign, Max, Min define."""
    return [(e, sp.And(cond, c)) for e, c in piecewise_branches(_as_piecewise(r))]


def resolved_job(r: sp.Expr, cond: sp.Basic, ctx: Context) -> Optional[dict[str, Any]]:
    """The step of a proof of ``r ≡ 0`` on the cell: after resolving the |.|, sign, Max, Min
    that interval arithmetic decides on the whole cell; else on each sub-cell that their
    definitions as branches cut the cell into (a sub-cell shown empty by interval
    arithmetic is vacuous).  None if not proved."""
    got = resolve(r, cond, ctx)
    if got is not None:
        found = _zero_step(got[0], ctx)
        if found is not None:
            return {"kind": "resolved", "variant": found[0], "strategy": found[1], "facts": got[1]}
    pieces = []
    for e, c in _split_pieces(r, cond):
        if vacuous_job(c, ctx) is not None:
            pieces.append(["vacuous"])
            continue
        found = _zero_step(e, ctx)
        if found is None:
            return None
        pieces.append(list(found))
    return {"kind": "resolved", "variant": "raw", "strategy": "split", "pieces": pieces}


def replay_step(step: dict, r: sp.Expr, cond: sp.Basic, ctx: Context) -> Optional[str]:
    """None if a recorded ``resolved``/``vacuous_interval`` step proves the branch again, else why not."""
    if step.get("kind") == "vacuous_interval":
        return None if vacuous_job(cond, ctx) is not None else "interval arithmetic does not show the cell empty"
    if step.get("strategy") == "split":
        pieces = _split_pieces(r, cond)
        rec = step.get("pieces") or []
        if len(pieces) != len(rec):
            return f"{len(pieces)} sub-cells, the certificate records {len(rec)}"
        for (e, c), how in zip(pieces, rec):
            if how == ["vacuous"]:
                if vacuous_job(c, ctx) is None:
                    return f"sub-cell {sstr(c)[:120]} is not shown empty"
                continue
            if len(how) != 2 or tuple(how) not in PLAN or not is_zero(apply_strategy(e, how[0], how[1], ctx.interval,
                                                                                      ctx.inputs)):
                return f"sub-cell {sstr(c)[:120]}: {how} does not give 0"
        return None
    got = resolve(r, cond, ctx)
    if got is None:
        return "interval arithmetic does not resolve the branch's |.|, sign, Max, Min"
    variant, strat = step.get("variant"), step.get("strategy")
    if (variant, strat) not in PLAN:
        return f"unknown resolved strategy {variant}+{strat}"
    val = apply_strategy(got[0], variant, strat, ctx.interval, ctx.inputs)
    return None if is_zero(val) else f"resolved {variant}+{strat} gives {sstr(val)[:120]}, not 0"


# ----------------------------------------------------------------------------
# inverse-trig compositions: atan(tan t), asin(sin t), acos(cos t)
# ----------------------------------------------------------------------------

def _in_range(t: sp.Expr, lo: sp.Expr, hi: sp.Expr, box: dict) -> bool:
    """lo <= t <= hi on the whole closed box (interval arithmetic).  Closed is enough:
    asin(sin t) = t and acos(cos t) = t hold on the closed ranges, and atan(tan t) = t on
    the open one, tan t being undefined at its ends."""
    return (nonneg_boxes(t - lo, sp.true, box) is not None
            and nonneg_boxes(hi - t, sp.true, box) is not None)


def _reduce_one(x: sp.Expr, box: dict) -> Optional[sp.Expr]:
    inner = x.args[0]
    t = inner.args[0]
    pi = sp.pi
    if isinstance(x, sp.atan) and isinstance(inner, sp.tan):
        for k in range(-2, 3):                     # atan(tan t) = t - k pi on (k pi - pi/2, k pi + pi/2)
            if _in_range(t, k * pi - pi / 2, k * pi + pi / 2, box):
                return t - k * pi
    if isinstance(x, sp.asin) and isinstance(inner, sp.sin):
        if _in_range(t, -pi / 2, pi / 2, box):
            return t
        if _in_range(t, pi / 2, 3 * pi / 2, box):
            return pi - t
    if isinstance(x, sp.acos) and isinstance(inner, sp.cos):
        if _in_range(t, sp.Integer(0), pi, box):
            return t
        if _in_range(t, -pi, sp.Integer(0), box):
            return -t
    return None


def reduce_inverse_trig(exprs: list[sp.Expr], ctx: Context) -> list[sp.Expr]:
    """Each ``atan(tan t)`` (``asin(sin t)``, ``acos(cos t)``) whose argument ``t`` lies in one
    branch interval on the whole box, by interval arithmetic, replaced by ``t - kπ`` (resp.
    ``t``, ``π - t``, ``±t``); terms not so proved are left as they are."""
    box = initial_box(ctx.inputs, ctx.ranges)
    out = []
    for e in exprs:
        terms = sorted({a for a in sp.preorder_traversal(e)
                        if isinstance(a, (sp.atan, sp.asin, sp.acos)) and isinstance(a.args[0], (sp.tan, sp.sin, sp.cos))},
                       key=sstr)
        repl = {}
        for a in terms:
            r = _reduce_one(a, box)
            if r is not None:
                repl[a] = r
        out.append(e.xreplace(repl) if repl else e)
    return out
