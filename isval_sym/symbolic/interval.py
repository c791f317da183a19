"""Rigorous interval arithmetic (python-flint's arb) with branch-and-bound.

Proves **inequalities only**: ``e >= 0`` (or a condition true/false) on a box of
inputs and params.  An expression is compiled once into an evaluator on closed
extended-real intervals ``[lo, hi]`` (endpoints are exact arb points or ±inf);
every finite endpoint operation is done in arb ball arithmetic and the lower
(upper) end of the resulting ball is taken, so each enclosure contains the true
range (outward rounding).  Infinite endpoints follow the monotone limits
(``log 0 = -oo``, ``exp(-oo) = 0``, ``erfinv(1) = oo``; ``0·oo = 0`` in bound
products).  A function is evaluated only where it is real: a square root or log of
an interval reaching below its domain makes the box undecided (never clamped).

Conditions are decided almost everywhere: where ``d = lhs - rhs`` is analytic (no
|.|, sign, Min, Max, floor, Piecewise), ``d <= 0`` on a box and ``d < 0`` at its centre
(so ``d`` is not identically 0 and ``{d = 0}`` is a null set), ``d >= 0`` is false on the
box up to that null set.  Results therefore hold almost everywhere on a cell, which is
what the identity and the sign of a density need (cell boundaries are null sets).

Branch-and-bound bisects the box (widest side first) until every sub-box is
decided: the enclosure of ``e`` has lower end >= 0, or the box's condition is false
on it.  The result "PROVED (interval arithmetic, N boxes)" is a proof under the
declared ranges; nothing is concluded from a box left undecided, and equalities are
never proved (an enclosure of ``1 - 1e-20`` contains no proof of ``>= 1``).
"""
from __future__ import annotations

import math
from typing import Any, Callable, Optional, Union

import sympy as sp
from flint import arb, ctx as _flint_ctx

INF = math.inf
End = Union[arb, float]          # an exact arb point, or ±inf (Python float)
Iv = tuple[End, End]
PREC = 96                        # bits of arb working precision
MAX_BOXES = 20000
MAX_DEPTH = 60


class Undefined(Exception):
    """The expression is not (provably) real on the box."""


# ----------------------------------------------------------------------------
# endpoint arithmetic
# ----------------------------------------------------------------------------

def _isinf(a: End) -> bool:
    return isinstance(a, float) and math.isinf(a)


def _lo(b: arb) -> End:
    if not b.is_finite():
        raise Undefined("non-finite ball")
    return b.lower()


def _hi(b: arb) -> End:
    if not b.is_finite():
        raise Undefined("non-finite ball")
    return b.upper()


def _lt(a: End, b: End) -> bool:
    """a < b, for endpoints (exact points or ±inf, so the comparison is decided)."""
    if _isinf(a):
        return a < 0 and not (_isinf(b) and b < 0)
    if _isinf(b):
        return b > 0
    return bool(a < b)


def _min(*xs: End) -> End:
    m = xs[0]
    for x in xs[1:]:
        if _lt(x, m):
            m = x
    return m


def _max(*xs: End) -> End:
    m = xs[0]
    for x in xs[1:]:
        if _lt(m, x):
            m = x
    return m


def _sign(a: End) -> int:
    if _isinf(a):
        return 1 if a > 0 else -1
    return 1 if a > 0 else (-1 if a < 0 else 0)


def _add_end(a: End, b: End, lower: bool) -> End:
    if _isinf(a) or _isinf(b):
        if _isinf(a) and _isinf(b) and a != b:
            raise Undefined("oo - oo")
        return a if _isinf(a) else b
    s = arb(a) + arb(b)
    return _lo(s) if lower else _hi(s)


def _mul_end(a: End, b: End, lower: bool) -> End:
    if _isinf(a) or _isinf(b):
        sa, sb = _sign(a), _sign(b)
        return arb(0) if sa * sb == 0 else (INF if sa * sb > 0 else -INF)
    p = arb(a) * arb(b)
    return _lo(p) if lower else _hi(p)


def _norm(e: End) -> End:
    return arb(0) if isinstance(e, float) and e == 0 else e


# ----------------------------------------------------------------------------
# interval operations
# ----------------------------------------------------------------------------

def iv_add(x: Iv, y: Iv) -> Iv:
    return (_add_end(x[0], y[0], True), _add_end(x[1], y[1], False))


def iv_neg(x: Iv) -> Iv:
    return (-x[1], -x[0])


def iv_mul(x: Iv, y: Iv) -> Iv:
    los = [_norm(_mul_end(a, b, True)) for a in x for b in y]
    his = [_norm(_mul_end(a, b, False)) for a in x for b in y]
    return (_min(*los), _max(*his))


def iv_inv(x: Iv) -> Iv:
    lo, hi = x
    if _sign(lo) > 0 or _sign(hi) < 0:
        return (_inv_end(hi, True), _inv_end(lo, False))
    if _sign(lo) == 0 and _sign(hi) > 0:
        return (_inv_end(hi, True), INF)
    if _sign(hi) == 0 and _sign(lo) < 0:
        return (-INF, _inv_end(lo, False))
    raise Undefined("division by an interval containing 0")


def _inv_end(a: End, lower: bool) -> End:
    if _isinf(a):
        return arb(0)
    b = 1 / arb(a)
    return _lo(b) if lower else _hi(b)


def _mono(f: Callable[[arb], arb], at_lo: dict, x: Iv, dom: tuple[Optional[float], Optional[float]],
          increasing: bool = True) -> Iv:
    """Monotone f on [lo, hi] within its closed domain [dom0, dom1]; ``at_lo`` maps special
    endpoint values (±inf, domain ends) to the limit of f there."""
    lo, hi = x
    d0, d1 = dom
    if d0 is not None and _lt(lo, arb(d0) if not _isinf(d0) else d0):
        raise Undefined(f"argument below {d0}")
    if d1 is not None and _lt(arb(d1) if not _isinf(d1) else d1, hi):
        raise Undefined(f"argument above {d1}")

    def ev(a: End, lower: bool) -> End:
        if _isinf(a):
            if a not in at_lo:
                raise Undefined("no limit at infinity")
            return at_lo[a]
        for d in (d0, d1):
            if d is not None and not _isinf(d) and a == d and float(d) in at_lo:
                return at_lo[float(d)]
        v = f(arb(a))
        return _lo(v) if lower else _hi(v)
    if increasing:
        return (ev(lo, True), ev(hi, False))
    return (ev(hi, True), ev(lo, False))


def _ball(x: Iv) -> arb:
    lo, hi = x
    if _isinf(lo) or _isinf(hi):
        raise Undefined("unbounded argument")
    return arb(lo).union(arb(hi))


def _from_ball(b: arb) -> Iv:
    return (_lo(b), _hi(b))


def iv_pow_int(x: Iv, n: int) -> Iv:
    if n == 0:
        return (arb(1), arb(1))
    if n < 0:
        return iv_inv(iv_pow_int(x, -n))
    lo, hi = x

    def pw(a: End, lower: bool) -> End:
        if _isinf(a):
            return INF if (a > 0 or n % 2 == 0) else -INF
        v = arb(a) ** n
        return _lo(v) if lower else _hi(v)
    if n % 2 == 1 or _sign(lo) >= 0:
        return (pw(lo, True), pw(hi, False))
    if _sign(hi) <= 0:
        return (pw(hi, True), pw(lo, False))
    return (arb(0), _max(pw(lo, False), pw(hi, False)))


def iv_abs(x: Iv) -> Iv:
    lo, hi = x
    if _sign(lo) >= 0:
        return x
    if _sign(hi) <= 0:
        return iv_neg(x)
    return (arb(0), _max(-lo, hi))


def iv_hull(a: Iv, b: Iv) -> Iv:
    return (_min(a[0], b[0]), _max(a[1], b[1]))


def _exp(x: Iv) -> Iv:
    return _mono(lambda a: a.exp(), {-INF: arb(0), INF: INF}, x, (None, None))


def _log(x: Iv) -> Iv:
    return _mono(lambda a: a.log(), {0.0: -INF, INF: INF}, x, (0.0, None))


# ----------------------------------------------------------------------------
# compiling sympy expressions to interval evaluators
# ----------------------------------------------------------------------------

Ev = Callable[[dict], Iv]
Tri = Callable[[dict], Optional[bool]]


def _const(c: sp.Expr) -> Iv:
    if c.is_Rational:
        b = arb(int(c.p)) / arb(int(c.q))
        return _from_ball(b)
    if c is sp.pi:
        return _from_ball(arb.pi())
    if c is sp.E:
        return _from_ball(arb(1).exp())
    if c.is_Float:
        return _const(sp.Rational(c))
    raise Undefined(f"constant {c}")


_MONO: dict[Any, tuple[Callable[[arb], arb], dict, tuple, bool]] = {
    sp.exp: (lambda a: a.exp(), {-INF: arb(0), INF: INF}, (None, None), True),
    sp.log: (lambda a: a.log(), {0.0: -INF, INF: INF}, (0.0, None), True),
    sp.atan: (lambda a: a.atan(), {-INF: None, INF: None}, (None, None), True),
    sp.erf: (lambda a: a.erf(), {-INF: arb(-1), INF: arb(1)}, (None, None), True),
    sp.erfinv: (lambda a: a.erfinv(), {-1.0: -INF, 1.0: INF}, (-1.0, 1.0), True),
    sp.asin: (lambda a: a.asin(), {}, (-1.0, 1.0), True),
    sp.acos: (lambda a: a.acos(), {}, (-1.0, 1.0), False),
    sp.tanh: (lambda a: a.tanh(), {-INF: arb(-1), INF: arb(1)}, (None, None), True),
    sp.sinh: (lambda a: a.sinh(), {-INF: -INF, INF: INF}, (None, None), True),
    sp.asinh: (lambda a: a.asinh(), {-INF: -INF, INF: INF}, (None, None), True),
    sp.atanh: (lambda a: a.atanh(), {-1.0: -INF, 1.0: INF}, (-1.0, 1.0), True),
    sp.acosh: (lambda a: a.acosh(), {1.0: arb(0), INF: INF}, (1.0, None), True),
}
_BALL: dict[Any, Callable[[arb], arb]] = {sp.sin: lambda a: a.sin(), sp.cos: lambda a: a.cos(),
                                          sp.tan: lambda a: a.tan(), sp.cosh: lambda a: a.cosh()}


def compile_expr(e: sp.Basic) -> Ev:
    """An evaluator box -> enclosure of ``e`` (raises :class:`Undefined` where undecided)."""
    if e.is_Symbol:
        return lambda box, s=e: box[s]
    if e.is_number and not e.has(sp.I):
        if e.is_Rational or e in (sp.pi, sp.E) or e.is_Float:
            c = _const(e)
            return lambda box: c
    if e.is_Add:
        fs = [compile_expr(a) for a in e.args]

        def add(box: dict) -> Iv:
            v = fs[0](box)
            for f in fs[1:]:
                v = iv_add(v, f(box))
            return v
        return add
    if e.is_Mul:
        fs = [compile_expr(a) for a in e.args]

        def mul(box: dict) -> Iv:
            v = fs[0](box)
            for f in fs[1:]:
                v = iv_mul(v, f(box))
            return v
        return mul
    if e.is_Pow:
        fb, ex = compile_expr(e.base), e.exp
        if ex.is_Integer:
            n = int(ex)
            return lambda box: iv_pow_int(fb(box), n)
        if ex == sp.Rational(1, 2):
            return lambda box: _mono(lambda a: a.sqrt(), {0.0: arb(0), INF: INF}, fb(box), (0.0, None))
        if ex == sp.Rational(-1, 2):
            return lambda box: iv_inv(_mono(lambda a: a.sqrt(), {0.0: arb(0), INF: INF}, fb(box), (0.0, None)))
        fe = compile_expr(ex)
        return lambda box: _exp(iv_mul(fe(box), _log(fb(box))))
    if isinstance(e, sp.Abs):
        f = compile_expr(e.args[0])
        return lambda box: iv_abs(f(box))
    if isinstance(e, sp.sign):
        f = compile_expr(e.args[0])

        def sgn(box: dict) -> Iv:
            lo, hi = f(box)
            a, b = _sign(lo), _sign(hi)
            return (arb(a if a != 0 or b == 0 else 0), arb(b if b != 0 or a == 0 else 0)) if a == b or a >= 0 or b <= 0 \
                else (arb(-1), arb(1))
        return sgn
    if isinstance(e, (sp.Min, sp.Max)):
        fs = [compile_expr(a) for a in e.args]
        pick = _min if isinstance(e, sp.Min) else _max

        def mm(box: dict) -> Iv:
            vs = [f(box) for f in fs]
            return (pick(*[v[0] for v in vs]), pick(*[v[1] for v in vs]))
        return mm
    if isinstance(e, sp.Piecewise):
        brs = [(compile_expr(x), compile_cond(c)) for x, c in e.args]

        def pw(box: dict) -> Iv:
            out: Optional[Iv] = None
            for f, c in brs:
                t = c(box)
                if t is False:
                    continue
                v = f(box)
                out = v if out is None else iv_hull(out, v)
                if t is True:
                    return out
            if out is None:
                raise Undefined("no Piecewise branch applies")
            return out
        return pw
    if type(e) in _MONO:
        f, lim, dom, inc = _MONO[type(e)]
        g = compile_expr(e.args[0])
        if type(e) is sp.atan:
            lim = {-INF: _from_ball(-arb.pi() / 2)[0], INF: _from_ball(arb.pi() / 2)[1]}
        return lambda box: _mono(f, lim, g(box), dom, inc)
    if type(e) in _BALL:
        f = _BALL[type(e)]
        g = compile_expr(e.args[0])

        def ball(box: dict) -> Iv:
            x = g(box)
            if (_isinf(x[0]) or _isinf(x[1])) and type(e) in (sp.sin, sp.cos):
                return (arb(-1), arb(1))
            return _from_ball(f(_ball(x)))
        return ball
    if isinstance(e, (sp.re, sp.im)):            # every compiled value is real
        g = compile_expr(e.args[0])
        is_re = isinstance(e, sp.re)
        return lambda box: g(box) if is_re else (g(box), (arb(0), arb(0)))[1]
    if isinstance(e, sp.atan2):
        fy, fx = compile_expr(e.args[0]), compile_expr(e.args[1])
        return lambda box: _from_ball(arb.atan2(_ball(fy(box)), _ball(fx(box))))
    raise Undefined(f"no interval rule for {type(e).__name__}")


_NONANALYTIC = (sp.Abs, sp.sign, sp.Min, sp.Max, sp.floor, sp.ceiling, sp.Mod, sp.Piecewise, sp.atan2)


def _centre_sign(d: Ev, box: dict) -> int:
    """Sign of d at the centre of the box, 0 if undecided (rigorous ball evaluation)."""
    pt = {}
    for k, (lo, hi) in box.items():
        if _isinf(lo) or _isinf(hi):
            return 0
        pt[k] = ((arb(lo) + arb(hi)) / 2).mid()
        pt[k] = (pt[k], pt[k])
    try:
        lo, hi = d(pt)
    except Undefined:
        return 0
    return 1 if _sign(lo) > 0 else (-1 if _sign(hi) < 0 else 0)


def compile_cond(c: sp.Basic) -> Tri:
    """Three-valued evaluator of a condition on a box: True, False or None (undecided)."""
    if c is sp.true:
        return lambda box: True
    if c is sp.false:
        return lambda box: False
    if isinstance(c, (sp.And, sp.Or)):
        fs = [compile_cond(a) for a in c.args]
        is_and = isinstance(c, sp.And)

        def junction(box: dict) -> Optional[bool]:
            vals = [f(box) for f in fs]
            if is_and:
                return False if False in vals else (True if all(v is True for v in vals) else None)
            return True if True in vals else (False if all(v is False for v in vals) else None)
        return junction
    if isinstance(c, sp.Not):
        f = compile_cond(c.args[0])

        def neg(box: dict) -> Optional[bool]:
            v = f(box)
            return None if v is None else not v
        return neg
    if isinstance(c, sp.core.relational.Relational):
        dexpr = c.lhs - c.rhs
        d = compile_expr(dexpr)
        op = c.rel_op
        analytic = bool(dexpr.free_symbols) and not dexpr.has(*_NONANALYTIC)

        mono: dict[int, Any] = {}

        def touching(box: dict) -> Optional[bool]:
            """An enclosure that straddles 0 only by round-off at an exact zero on the box's
            boundary (``sqrt(2)*sqrt(u) - 1`` at ``u = 1/2``): the monotone reduction of
            :class:`_Monotone` proves ``d >= 0`` (or ``<= 0``) on the box, and the centre's sign
            makes ``d`` not identically 0 (so the strict relation holds almost everywhere)."""
            mid = _centre_sign(d, box)
            if mid == 0:
                return None
            if mid not in mono:
                try:
                    mono[mid] = _Monotone(dexpr if mid > 0 else -dexpr, sorted(dexpr.free_symbols, key=str))
                except Undefined:
                    mono[mid] = None
            m = mono[mid]
            if m is None or not m.min_nonneg(box):
                return None
            return op in (">", ">=") if mid > 0 else op in ("<", "<=")

        def rel(box: dict) -> Optional[bool]:
            try:
                lo, hi = d(box)
            except Undefined:
                return None
            slo, shi = _sign(lo), _sign(hi)
            if analytic and op in ("<", "<=", ">", ">=") and slo < 0 < shi:
                got = touching(box)
                if got is not None:
                    return got
            if analytic and op in ("<", "<=", ">", ">=") and ((shi == 0 and slo < 0) or (slo == 0 and shi > 0)):
                # d <= 0 (or >= 0) on the box and d != 0 at its centre: d is analytic and not
                # identically 0, so {d = 0} is a null set and the condition is decided almost everywhere
                mid = _centre_sign(d, box)
                if shi == 0 and mid < 0:
                    return op in ("<", "<=")
                if slo == 0 and mid > 0:
                    return op in (">", ">=")
            if op == ">":
                return True if slo > 0 else (False if shi <= 0 else None)
            if op == ">=":
                return True if slo >= 0 else (False if shi < 0 else None)
            if op == "<":
                return True if shi < 0 else (False if slo >= 0 else None)
            if op == "<=":
                return True if shi <= 0 else (False if slo > 0 else None)
            if op == "!=":
                return True if (slo > 0 or shi < 0) else None
            if op == "==":
                return False if (slo > 0 or shi < 0) else None
            return None
        return rel
    raise Undefined(f"no interval rule for condition {type(c).__name__}")


# ----------------------------------------------------------------------------
# branch-and-bound
# ----------------------------------------------------------------------------

Box = dict[sp.Symbol, Iv]


def _split(box: Box, widths: dict[sp.Symbol, float]) -> tuple[Box, Box]:
    """Bisect the side that is widest relative to its starting width."""
    def rel(s: sp.Symbol) -> float:
        lo, hi = box[s]
        if _isinf(lo) or _isinf(hi):
            return INF
        return float(hi - lo) / widths[s]
    s = max(sorted(box, key=str), key=rel)
    lo, hi = box[s]
    if _isinf(hi):
        mid: End = arb(2) * lo + 1 if not _isinf(lo) else arb(0)
        if not _isinf(lo) and _sign(lo) < 0:
            mid = arb(0)
    elif _isinf(lo):
        mid = arb(2) * hi - 1 if _sign(hi) <= 0 else arb(0)
    else:
        mid = (arb(lo) + arb(hi)) / 2
        mid = mid.mid()
    a, b = dict(box), dict(box)
    a[s], b[s] = (lo, mid), (mid, hi)
    return a, b


def initial_box(inputs: tuple, ranges: dict[sp.Symbol, tuple[sp.Expr, sp.Expr]]) -> Box:
    """Inputs on [0, 1], params on their declared closed ranges (±oo allowed)."""
    box: Box = {u: (arb(0), arb(1)) for u in inputs}
    for p, (lo, hi) in ranges.items():
        box[p] = (_const_end(lo, True), _const_end(hi, False))
    return box


def _const_end(c: sp.Expr, lower: bool) -> End:
    if c == sp.oo:
        return INF
    if c == -sp.oo:
        return -INF
    lo, hi = compile_expr(sp.sympify(c))({})
    return lo if lower else hi


def nonneg_boxes(e: sp.Expr, cond: sp.Basic, box: Box, max_boxes: int = MAX_BOXES,
                 strict: bool = False) -> Optional[int]:
    """Number of boxes of a branch-and-bound proof that ``e >= 0`` (``> 0`` if strict)
    wherever ``cond`` holds on ``box``; None if not proved (undecided or a refutation)."""
    old = _flint_ctx.prec
    _flint_ctx.prec = PREC
    try:
        used = e.free_symbols | (cond.free_symbols if isinstance(cond, sp.Basic) else set())
        if not used <= set(box):
            return None                            # a symbol without a declared range
        box = {s: v for s, v in box.items() if s in used}
        try:
            f = compile_expr(e)
            c = compile_cond(cond)
        except Undefined:
            return None
        widths = {s: (float(hi - lo) if not (_isinf(lo) or _isinf(hi)) else 1.0) or 1.0 for s, (lo, hi) in box.items()}
        mono = _Monotone(e, sorted(box, key=str)) if not e.has(*_JUMPS) else None
        stack: list[tuple[Box, int]] = [(box, 0)]
        done = 0
        while stack:
            b, depth = stack.pop()
            done += 1
            if done > max_boxes:
                return None
            t = c(b)
            if t is False:
                continue
            try:
                lo, hi = f(b)
                s = _sign(lo)
                if (s > 0) or (s == 0 and not strict):
                    continue
                if t is True and _sign(hi) < 0:
                    return None                    # refuted on a whole box
            except Undefined:
                pass
            if mono is not None and not strict and depth >= _MONO_DEPTH and mono.min_nonneg(b):
                continue
            if depth >= MAX_DEPTH:
                return None
            x, y = _split(b, widths)
            stack.append((y, depth + 1))
            stack.append((x, depth + 1))
        return done
    finally:
        _flint_ctx.prec = old


_MONO_DEPTH = 8
# functions with jumps: the monotonicity argument needs e continuous on the box
_JUMPS = (sp.Piecewise, sp.sign, sp.floor, sp.ceiling, sp.Mod, sp.atan2, sp.Heaviside, sp.frac)
_MAX_EXACT = 12        # exact (sympy) vertex evaluations per search


class _Monotone:
    """Monotonicity reduction for a box where the enclosure touches 0 (an exact zero of
    ``e`` on the box, e.g. at a branch boundary), for ``e`` continuous on the box (no
    jumps: Piecewise, sign, floor, ... excluded): if ``∂e/∂s`` has a constant sign on the
    box (interval arithmetic), min e is attained on the face s = lo (or hi); fix s there
    and recurse.  At a vertex (all coordinates exact rationals) ``e`` is evaluated
    exactly by sympy and must be provably >= 0."""

    def __init__(self, e: sp.Expr, syms: list[sp.Symbol]) -> None:
        self.e = e
        self.syms = syms
        self.d: dict[sp.Symbol, Optional[Ev]] = {}
        self.f = compile_expr(e)
        self.exact: dict[tuple, bool] = {}

    def _deriv(self, s: sp.Symbol) -> Optional[Ev]:
        if s not in self.d:
            try:
                self.d[s] = compile_expr(sp.diff(self.e, s)) if self.e.has(s) else None
            except Undefined:
                self.d[s] = None
        return self.d[s]

    def min_nonneg(self, box: Box) -> bool:
        try:
            lo, _ = self.f(box)
            if _sign(lo) >= 0:
                return True
        except Undefined:
            pass
        free = [s for s in self.syms if self.e.has(s) and (_isinf(box[s][0]) or _isinf(box[s][1])
                                                          or box[s][0] != box[s][1])]
        if not free:
            try:
                if _sign(self.f(box)[1]) < 0:
                    return False                   # negative at this vertex
            except Undefined:
                return False
            key = tuple(sorted((str(k), str(_to_rational(v[0]))) for k, v in box.items() if self.e.has(k)))
            if key not in self.exact:
                if len(self.exact) >= _MAX_EXACT:
                    return False
                self.exact[key] = _exact_nonneg(self.e, box)
            return self.exact[key]
        for s in free:
            if not self.e.has(s):
                box = dict(box)
                box[s] = (box[s][0], box[s][0])
                return self.min_nonneg(box) if not _isinf(box[s][0]) else False
            d = self._deriv(s)
            if d is None:
                continue
            try:
                dlo, dhi = d(box)
            except Undefined:
                continue
            end = box[s][0] if _sign(dlo) >= 0 else (box[s][1] if _sign(dhi) <= 0 else None)
            if end is None or _isinf(end):
                continue
            face = dict(box)
            face[s] = (end, end)
            return self.min_nonneg(face)
        return self._zero_on_face(box)

    def _zero_on_face(self, box: Box) -> bool:
        """On a face where some coordinates are fixed at exact points: ``e`` with them
        substituted is identically 0 by sympy (``r*(sqrt(2)*sqrt(1/2) - 1)``), so its minimum is 0."""
        fixed = {s: _to_rational(v[0]) for s, v in box.items()
                 if self.e.has(s) and not _isinf(v[0]) and v[0] == v[1]}
        if not fixed:
            return False
        # the other coordinates on the open face: s = lo + (hi - lo)·w/(1 + w), w > 0 (exact, so
        # sympy sees lo < s < hi: sqrt((1 - c)**2) = 1 - c where c < 1)
        free = {}
        for s, (lo, hi) in sorted(box.items(), key=lambda kv: str(kv[0])):
            if s in fixed or not self.e.has(s) or _isinf(lo) or _isinf(hi):
                continue
            w = sp.Symbol(f"w_{s}", positive=True)
            a, b = _to_rational(lo), _to_rational(hi)
            free[s] = a + (b - a) * w / (1 + w)
        plain = ("face",) + tuple(sorted((str(k), str(v)) for k, v in fixed.items()))
        if plain not in self.exact:       # an identity in the free symbols (whatever their box)
            try:
                self.exact[plain] = sp.cancel(self.e.xreplace(fixed)) == 0
            except Exception:
                self.exact[plain] = False
        if self.exact[plain]:
            return True
        signed = _signed_roots(self.e.xreplace(fixed), box)
        if signed is not None:
            skey = plain + ("signed", signed[1])
            if skey not in self.exact:    # an identity once each sqrt(Y**2) is ±Y by Y's sign on the box
                try:
                    self.exact[skey] = sp.cancel(signed[0]) == 0
                except Exception:
                    self.exact[skey] = False
            if self.exact[skey]:
                return True
        key = plain + tuple(sorted((str(k), str(v)) for k, v in free.items()))
        if key not in self.exact:
            if len(self.exact) >= _MAX_EXACT:
                return False
            try:
                self.exact[key] = sp.cancel(self.e.xreplace(fixed).xreplace(free)) == 0
            except Exception:
                self.exact[key] = False
        return self.exact[key]


def _signed_roots(e: sp.Expr, box: Box) -> Optional[tuple[sp.Expr, str]]:
    """``e`` with each square root of a product holding ``Y**2`` rewritten as ``±Y·sqrt(rest)``,
    the sign being that of ``Y``'s enclosure on ``box`` (constant there, by interval arithmetic);
    with the signs used as a key.  None if there is no such root or a sign is not constant."""
    roots = sorted({t for t in e.atoms(sp.Pow) if t.exp == sp.Rational(1, 2)}, key=str)
    rep, signs = {}, []
    for t in roots:
        out, rest = [], []
        for f in sp.Mul.make_args(t.base):
            if isinstance(f, sp.Pow) and f.exp == 2 and f.base.free_symbols <= set(box):
                try:
                    lo, hi = compile_expr(f.base)({k: v for k, v in box.items() if k in f.base.free_symbols})
                except Undefined:
                    return None
                if _sign(lo) >= 0:
                    out.append(f.base)
                    signs.append("+")
                elif _sign(hi) <= 0:
                    out.append(-f.base)
                    signs.append("-")
                else:
                    return None
            else:
                rest.append(f)
        if out:
            rep[t] = sp.Mul(*out) * sp.sqrt(sp.Mul(*rest))
    if not rep:
        return None
    return e.xreplace(rep), "".join(signs)


def _exact_nonneg(e: sp.Expr, box: Box) -> bool:
    """e >= 0 at the vertex ``box`` (exact rational coordinates), decided by sympy exactly."""
    pt = {s: _to_rational(v[0]) for s, v in box.items() if e.has(s)}
    try:
        val = sp.simplify(e.xreplace(pt))
    except Exception:
        return False
    return bool(val.is_zero) or bool(val.is_positive)


def _to_rational(a: End) -> sp.Rational:
    m, ex = a.mid().man_exp()
    return sp.Rational(int(m)) * sp.Rational(2) ** int(ex)


def decide_boxes(cond: sp.Basic, box: Box, max_boxes: int = MAX_BOXES) -> Optional[tuple[bool, int]]:
    """(value, boxes) if ``cond`` is proved constantly True or constantly False on ``box``."""
    for val, target in ((False, sp.Not(cond)), (True, cond)):
        n = _all_true(target, box, max_boxes)
        if n is not None:
            return (val, n)
    return None


def _all_true(cond: sp.Basic, box: Box, max_boxes: int) -> Optional[int]:
    old = _flint_ctx.prec
    _flint_ctx.prec = PREC
    try:
        used = cond.free_symbols
        if not used <= set(box):
            return None
        box = {s: v for s, v in box.items() if s in used}
        try:
            c = compile_cond(cond)
        except Undefined:
            return None
        widths = {s: (float(hi - lo) if not (_isinf(lo) or _isinf(hi)) else 1.0) or 1.0 for s, (lo, hi) in box.items()}
        stack: list[tuple[Box, int]] = [(box, 0)]
        done = 0
        while stack:
            b, depth = stack.pop()
            done += 1
            if done > max_boxes:
                return None
            t = c(b)
            if t is True:
                continue
            if t is False or depth >= MAX_DEPTH:
                return None
            x, y = _split(b, widths)
            stack.append((y, depth + 1))
            stack.append((x, depth + 1))
        return done
    finally:
        _flint_ctx.prec = old
