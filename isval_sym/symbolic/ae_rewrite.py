"""Rewrites that hold on a box by interval arithmetic, for compositions sympy will not undo.

* ``log(exp(a)) = a`` where ``a`` is real on the whole box: its interval enclosure
  (:mod:`.interval`) exists, which it does only where every operation is real (``erfinv(2u - 1)``
  on u ∈ [0, 1], ``sqrt(1 - rho**2)`` with |rho| < 1);
* ``(w**p)**q = w**(p*q)`` where ``w > 0`` almost everywhere on the box (``w >= 0`` by interval
  arithmetic, ``w`` analytic and > 0 at the box's centre, so its zero set is null) and ``p``, ``q``
  are real there;
* ``|a| = ±a``, ``sign(a) = ±1``, ``Max``/``Min`` resolved where interval arithmetic decides the
  sign of the argument on the whole box (:func:`.branches.resolve_on_box`).

All are identities of real analysis under those facts, so a residual they reduce to the
literal 0 is 0 almost everywhere on the box.  Nothing else is rewritten; a fact that interval
arithmetic does not prove leaves the term as it is.
"""
from __future__ import annotations

import sympy as sp

from .interval import _NONANALYTIC, _centre_sign, Box, Undefined, compile_expr, nonneg_boxes

BOXES = 4000


def _real_on(a: sp.Expr, box: Box) -> bool:
    if not a.free_symbols <= set(box):
        return False
    try:
        compile_expr(a)({k: v for k, v in box.items() if k in a.free_symbols})
    except (Undefined, TypeError, ValueError, ZeroDivisionError):
        return False
    return True


def positive_ae(w: sp.Expr, box: Box) -> bool:
    """w > 0 almost everywhere on the box (see the module doc)."""
    if w.is_positive:
        return True
    if w.has(*_NONANALYTIC) or not w.free_symbols or not w.free_symbols <= set(box):
        return False
    used = {k: v for k, v in box.items() if k in w.free_symbols}
    try:
        if _centre_sign(compile_expr(w), used) <= 0:
            return False
    except Exception:
        return False
    return nonneg_boxes(w, sp.true, box, BOXES) is not None


def rewrite(e: sp.Expr, box: Box) -> sp.Expr:
    """``e`` with the two rewrites of the module doc applied where interval arithmetic proves
    their conditions (innermost first)."""
    def logexp(x: sp.Expr) -> sp.Expr:
        a = x.args[0].args[0]
        return a if _real_on(a, box) else x

    def denest(x: sp.Expr) -> sp.Expr:
        w, p, q = x.base.base, x.base.exp, x.exp
        if _real_on(p, box) and _real_on(q, box) and positive_ae(w, box):
            return sp.Pow(w, p * q)
        return x
    e = e.replace(lambda x: isinstance(x, sp.log) and isinstance(x.args[0], sp.exp), logexp)
    e = e.replace(lambda x: isinstance(x, sp.Pow) and isinstance(x.base, sp.Pow), denest)
    from .branches import resolve_on_box
    return resolve_on_box(e, box)
