"""Sign proofs by interval arithmetic (:mod:`.interval`), as a strategy of :mod:`.sign`.

A branch ``(e, cond)`` of a quantity is nonnegative on the box when branch-and-bound
over inputs in [0, 1] and params in their declared ranges shows, on every sub-box,
``cond`` false or the enclosure of ``e`` >= 0.  The recorded method is
``interval arithmetic (N boxes)``.  Else, when the branch has |.|, sign, Max or Min,
they are resolved on the cell by interval arithmetic (:mod:`.branches`) and the
structural sign rules of :mod:`.sign` are applied to the result (recorded as
``resolved by interval arithmetic, then <method>``).  A replay re-runs the (deterministic) search and
needs the proof again (the box count is informative, not trusted).
"""
from __future__ import annotations

import re
from typing import Callable, Optional

import sympy as sp

from . import branches
from .core import Context
from .interval import MAX_BOXES, initial_box, nonneg_boxes

_PREFIX = "interval arithmetic"
_RE = re.compile(r"^interval arithmetic \((\d+) boxes\)$")


def method_name(n: int) -> str:
    """The recorded method of a proof with ``n`` boxes."""
    return f"{_PREFIX} ({n} boxes)"


def is_method(method: str) -> bool:
    return bool(_RE.match(method)) or method.startswith(_RESOLVED)


_RESOLVED = "resolved by interval arithmetic, then "


def nonneg_job(e: sp.Expr, cond: sp.Basic, ctx: Context, structural: Optional[Callable] = None) -> Optional[str]:
    """The method name if interval branch-and-bound proves ``e >= 0`` where ``cond`` holds, or,
    after resolving |.|, sign, Max, Min on the cell (:mod:`.branches`), ``structural``
    (a job ``(e, sub, inputs) -> method or None`` of :mod:`.sign`) proves it."""
    n = nonneg_boxes(e, cond, initial_box(ctx.inputs, ctx.ranges), MAX_BOXES)
    if n is not None:
        return method_name(n)
    if structural is not None and branches.applies(e):
        got = branches.resolve(e, cond, ctx)
        if got is not None:
            how = structural(got[0], ctx.interval, ctx.inputs)
            if how:
                return _RESOLVED + how
    return None


def replay(e: sp.Expr, cond: sp.Basic, method: str, ctx: Context, structural_by: Callable) -> bool:
    """Re-run a recorded interval proof (the search is deterministic; the box count is
    informative); True only if it proves ``e >= 0`` again."""
    if method.startswith(_RESOLVED):
        got = branches.resolve(e, cond, ctx)
        return got is not None and structural_by(got[0], method[len(_RESOLVED):], ctx.interval, ctx.inputs)
    return bool(_RE.match(method)) and nonneg_boxes(e, cond, initial_box(ctx.inputs, ctx.ranges), MAX_BOXES) is not None


def summary(parts: dict) -> str:
    """' (interval arithmetic, N boxes)' when some branch of ``parts`` was proved that way."""
    n = 0
    for v in parts.values():
        for how in v.get("by", []):
            m = _RE.match(str(how))
            if m:
                n += int(m.group(1))
    return f" (interval arithmetic, {n} boxes)" if n else ""
