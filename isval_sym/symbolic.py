"""Symbolic proofs of the change-of-variables identity and its companions.

Identity (preferred, branch-free form)::

    det(JᵀJ) · (w(T(u)) · pdf(T(u)))² − p_in(u)² ≡ 0          on (0,1)^n × params,

together with the separate sign check ``pdf(T(u)) ≥ 0, w ≥ 0, p_in ≥ 0``; both
give ``sqrt(det JᵀJ) · w · pdf = p_in``.  For m == n the direct form
``|det J| · w · pdf − p_in`` is tried as well.

Soundness: the only facts used are the declared ranges.  Inputs are positive
symbols; the *interval substitution* ``u = t/(1+t)`` with ``t > 0`` is a
bijection (0,∞) → (0,1) that makes ``1 − u = 1/(1+t)`` visibly positive, and a
parameter with finite range [lo, hi] becomes ``lo + (hi−lo)·s/(1+s)``, ``s > 0``
(its open interior; a parameter with lo = 0 is taken positive, i.e. the interior).
No forced rewrite (``force=True``) is ever used; ``sign(a)**2 = 1`` is used only
for real ``a`` with ``a != 0`` printed as an excluded null set.  A residual is PROVED
only when a strategy returns the literal ``0`` (or the ratio the literal ``1``).
Numbers at exact probe points (mpmath, 30 and 50 digits) only steer the search,
except that a value of the wrong sign / a wrong inverse at such a point is reported
as FAILED with that point.

Every sympy call runs in :func:`budget.run_limited` (a killed child process)
under a slice of the caller's :class:`Budget`, so each function returns within the
budget plus a small margin.  Piecewise expressions are folded and proved per
branch; a branch whose condition is provably false on the box is vacuous.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import sympy as sp

from .budget import Budget, run_limited
from .derive import Derivation, det_explicit, output_substitution
from .localise import name_constant
from .model import CheckResult, Spec

_MIN_SLICE = 0.05
_PROBE_DPS = 30
_NONZERO_REL = 1e-12


# ----------------------------------------------------------------------------
# context: symbols, sound substitutions, probe points
# ----------------------------------------------------------------------------

def _exact(x: sp.Expr) -> sp.Expr:
    """A Float bound becomes the Rational it denotes (0.99 -> 99/100)."""
    x = sp.sympify(x) if not isinstance(x, sp.Basic) else x
    if x.has(sp.Float):
        return sp.nsimplify(x, rational=True)
    return x


@dataclass
class _Ctx:
    """Symbols and substitutions of one spec (see module doc)."""

    inputs: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    ranges: dict[sp.Symbol, tuple[sp.Expr, sp.Expr]]
    base: dict[sp.Symbol, sp.Symbol]
    interval: dict[sp.Symbol, sp.Expr]
    fresh: dict[sp.Symbol, sp.Symbol]
    assumptions: list[str]
    interval_assumptions: list[str]
    probes: list[dict[sp.Symbol, sp.Rational]] = field(default_factory=list)

    def variant_assumptions(self, variant: str) -> list[str]:
        """The substitutions a strategy variant rests on (printed with the proof)."""
        if variant == "interval_all":
            return list(self.interval_assumptions)
        if variant == "interval":
            return list(self.interval_assumptions[:len(self.inputs)])
        return []

    @property
    def variables(self) -> tuple[sp.Symbol, ...]:
        return self.inputs + self.params


def _halton(i: int, base: int) -> float:
    f, r = 1.0, 0.0
    while i > 0:
        f /= base
        r += f * (i % base)
        i //= base
    return r


_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29)


def _context(spec: Spec, n_probes: int = 8) -> _Ctx:
    inputs = tuple(spec.inputs)
    base: dict[sp.Symbol, sp.Symbol] = {}
    params, ranges = [], {}
    interval: dict[sp.Symbol, sp.Expr] = {}
    fresh: dict[sp.Symbol, sp.Symbol] = {}
    assumptions = spec.assumptions()
    iv_assume: list[str] = []
    for u in inputs:
        t = sp.Symbol(f"t_{u.name}", positive=True)
        fresh[u] = t
        interval[u] = t / (1 + t)
        iv_assume.append(f"{u} = {t}/(1 + {t}), {t} > 0")
    for p in spec.params:
        lo, hi = _exact(p.lo), _exact(p.hi)
        sym = p.symbol
        if not sym.is_positive and lo.is_nonnegative:
            sym = sp.Symbol(p.name, positive=True)
            base[p.symbol] = sym
            assumptions.append(f"0 < {p.name} (interior of [{p.lo}, {p.hi}])")
        params.append(sym)
        ranges[sym] = (lo, hi)
        s = sp.Symbol(f"s_{p.name}", positive=True)
        if lo.is_finite and hi.is_finite:
            fresh[sym] = s
            interval[sym] = lo + (hi - lo) * s / (1 + s)
            iv_assume.append(f"{p.name} = {lo} + ({hi - lo})*{s}/(1 + {s}), {s} > 0")
        elif lo.is_finite and hi == sp.oo:
            fresh[sym] = s
            interval[sym] = lo + s
            iv_assume.append(f"{p.name} = {lo} + {s}, {s} > 0")
    ctx = _Ctx(inputs, tuple(params), ranges, base, interval, fresh, assumptions, iv_assume)
    for i in range(1, n_probes + 1):
        pt: dict[sp.Symbol, sp.Rational] = {}
        for k, v in enumerate(ctx.variables):
            frac = (_halton(i, _PRIMES[k % len(_PRIMES)]) + 0.137035999) % 1.0
            h = sp.Rational(50000 + int(900000 * frac), 1000000)
            if v in ranges:
                lo, hi = ranges[v]
                pt[v] = (lo + (hi - lo) * h) if hi.is_finite else (lo + 1 + 3 * h)
            else:
                pt[v] = h
        ctx.probes.append(pt)
    return ctx


# ----------------------------------------------------------------------------
# pure helpers (run inside children)
# ----------------------------------------------------------------------------

def _num(expr: sp.Basic, pt: dict[sp.Symbol, sp.Expr], dps: int = _PROBE_DPS) -> Optional[complex]:
    """``expr`` at the exact point ``pt`` to about ``dps`` digits (mpmath), or None."""
    import mpmath
    keys = sorted(pt, key=str)
    try:
        with mpmath.workdps(dps + 10):
            f = sp.lambdify(keys, expr, modules="mpmath")
            args = [mpmath.mpf(sp.Rational(pt[k]).p) / sp.Rational(pt[k]).q if pt[k].is_Rational
                    else mpmath.mpf(str(sp.N(pt[k], dps + 10))) for k in keys]
            v = mpmath.mpc(f(*args))
        if not (mpmath.isfinite(v.real) and mpmath.isfinite(v.imag)):
            return None
        return complex(v)
    except Exception:
        pass
    try:
        val = sp.sympify(expr).xreplace({k: sp.Float(sp.N(v, dps + 10), dps + 10) for k, v in pt.items()})
        val = sp.N(val, dps)
        if not val.is_number or val.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            return None
        return complex(val)
    except Exception:
        return None


def _norm(e: sp.Basic) -> sp.Basic:
    """Bottom-up: every sum becomes factor(together(sum)) (sound rational normal form)."""
    if not isinstance(e, sp.Expr) or e.is_Atom:
        return e
    args = [_norm(a) for a in e.args]
    e2 = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
    if e2.is_Add:
        try:
            return sp.factor(sp.together(e2))
        except Exception:
            return e2
    return e2


def _log_sign(b: sp.Expr, sub: Optional[dict]) -> Optional[int]:
    """Sign of log(b) for b > 0: -1 if b < 1 is proved, +1 if b > 1, else None."""
    sub = sub or {}
    if _positive(_norm(sp.expand((1 - b).xreplace(sub)))):
        return -1
    if _positive(_norm(sp.expand((b - 1).xreplace(sub)))):
        return 1
    return None


def _exponent_sign(E: sp.Expr, sub: Optional[dict]) -> Optional[int]:
    """Sign of z where E = exp(z), or E = b**x = exp(x log b) with b > 0."""
    if isinstance(E, sp.exp):
        z = E.args[0]
        return 1 if _positive(z, sub) else (-1 if _positive(-z, sub) else None)
    b, x = E.args
    ls = _log_sign(b, sub)
    xs = 1 if _positive(x, sub) else (-1 if _positive(-x, sub) else None)
    return None if ls is None or xs is None else ls * xs


def _exp_lemma(e: sp.Expr, sub: Optional[dict] = None) -> bool:
    """e = R + k*E > 0 with E = exp(z) or b**x (b > 0), by monotonicity of exp."""
    if not e.is_Add:
        return False
    def is_E(f: sp.Basic) -> bool:
        return isinstance(f, sp.exp) or (f.is_Pow and not f.exp.is_Integer and f.base.is_positive is True
                                         and not f.exp.is_number)
    terms = [a for a in e.args if any(is_E(f) for f in sp.Mul.make_args(a))]
    if len(terms) != 1:
        return False
    factors = sp.Mul.make_args(terms[0])
    Es = [f for f in factors if is_E(f)]
    k = sp.Mul(*[f for f in factors if not is_E(f)])
    if len(Es) != 1 or not (k.is_number and k.is_real and k != 0):
        return False
    E, R = Es[0], e - terms[0]
    if k > 0 and R.is_nonnegative:
        return True
    target = (-R / k) if k > 0 else (R / -k)
    if not target.is_positive:
        return False
    if target == 1:
        sz = _exponent_sign(E, sub)
        return sz == (1 if k > 0 else -1)
    if isinstance(E, sp.exp):
        z = E.args[0]
        return bool((z - sp.log(target)).is_positive) if k > 0 else bool((sp.log(target) - z).is_positive)
    return False


def _positive(e: sp.Expr, sub: Optional[dict] = None) -> bool:
    """Proof that e > 0 (False = not proved): assumptions, exp/power monotonicity, products.

    ``sub`` (the interval substitution) is used only to prove bases b < 1 or b > 1.
    """
    if e.is_positive:
        return True
    if e.is_Add:
        return _exp_lemma(e, sub)
    if e.is_Mul:
        neg = 0
        for f in e.args:
            if f.is_negative:
                neg += 1
            elif not _positive(f, sub):
                return False
        return neg % 2 == 0
    if e.is_Pow:
        return bool(e.exp.is_extended_real) and _positive(e.base, sub)
    if isinstance(e, sp.exp):
        return bool(e.args[0].is_extended_real)
    return False


def _nonneg(e: sp.Basic) -> bool:
    """Structural proof that ``e >= 0`` (True) — False means 'not proved'."""
    if e.is_nonnegative or _positive(e):
        return True
    if isinstance(e, sp.Piecewise):
        return all(_nonneg(b) for b, _ in e.args)
    if e.is_Mul:
        nonpos = 0
        for f in e.args:
            if f.is_nonpositive:
                nonpos += 1
            elif not _nonneg(f):
                return False
        return nonpos % 2 == 0
    if e.is_Add:
        return all(_nonneg(a) for a in e.args)
    if e.is_Pow:
        b, x = e.args
        if x.is_integer and x.is_even and b.is_extended_real:
            return True
        return bool(x.is_extended_real) and _nonneg(b)
    if isinstance(e, (sp.Abs, sp.exp)):
        return bool(e.args[0].is_extended_real) or isinstance(e, sp.Abs)
    return False


def _decide_rel(rel: sp.Basic, sub: dict[sp.Symbol, sp.Expr]) -> Optional[bool]:
    """Truth value of a condition on the whole (substituted) box, or None."""
    if rel is sp.true or rel is sp.false:
        return bool(rel)
    if isinstance(rel, sp.And):
        vals = [_decide_rel(a, sub) for a in rel.args]
        if any(v is False for v in vals):
            return False
        return True if all(v is True for v in vals) else None
    if isinstance(rel, sp.Or):
        vals = [_decide_rel(a, sub) for a in rel.args]
        if any(v is True for v in vals):
            return True
        return False if all(v is False for v in vals) else None
    if isinstance(rel, sp.Not):
        v = _decide_rel(rel.args[0], sub)
        return None if v is None else not v
    if isinstance(rel, sp.core.relational.Relational):
        d = _norm(sp.expand((rel.lhs - rel.rhs).xreplace(sub)))
        pos, neg, zero = _positive(d), _positive(-d), d.is_zero is True
        if isinstance(rel, sp.StrictGreaterThan):
            return True if pos else (False if (neg or zero) else None)
        if isinstance(rel, sp.GreaterThan):
            return True if (pos or zero) else (False if neg else None)
        if isinstance(rel, sp.StrictLessThan):
            return True if neg else (False if (pos or zero) else None)
        if isinstance(rel, sp.LessThan):
            return True if (neg or zero) else (False if pos else None)
        if isinstance(rel, sp.Ne):
            return True if (pos or neg) else (False if zero else None)
        if isinstance(rel, sp.Eq):
            return True if zero else (False if (pos or neg) else None)
    return None


def _branches(expr: sp.Expr) -> list[tuple[sp.Expr, sp.Basic]]:
    """Fold Piecewise to the top; list (branch, effective condition) in order."""
    if not expr.has(sp.Piecewise):
        return [(expr, sp.true)]
    f = sp.piecewise_fold(expr)
    if not isinstance(f, sp.Piecewise):
        return [(f, sp.true)]
    out, earlier = [], []
    for e, c in f.args:
        eff = sp.And(c, *[sp.Not(p) for p in earlier])
        earlier.append(c)
        if eff is sp.false:
            continue
        out.append((e, eff))
    return out


def _is_zero(e: sp.Basic) -> bool:
    return e == 0 or (isinstance(e, sp.Expr) and e.is_zero is True)


def _trig_args(e: sp.Expr) -> sp.Expr:
    """sin(a), cos(a) with a in cancel normal form (so equal angles are equal trees)."""
    return e.replace(lambda x: isinstance(x, (sp.sin, sp.cos)), lambda x: x.func(sp.cancel(x.args[0])))


def _trig_reduce(e: sp.Expr) -> sp.Expr:
    """Expand, then sin(a)**k -> (1 - cos(a)**2)**(k//2) * sin(a)**(k%2) (k >= 2), expand."""
    e = sp.expand(e)
    e = e.replace(lambda x: x.is_Pow and isinstance(x.base, sp.sin) and x.exp.is_Integer and x.exp >= 2,
                  lambda x: (1 - sp.cos(x.base.args[0]) ** 2) ** (int(x.exp) // 2) * x.base ** (int(x.exp) % 2))
    return _drop_sign_powers(sp.expand(e))


def _exp_merge(e: sp.Expr) -> sp.Expr:
    """exp(a)*exp(b) -> exp(a + b) with the exponent in trig-reduced cancel form."""
    e = sp.powsimp(e, combine="exp", deep=True)
    return e.replace(lambda x: isinstance(x, sp.exp),
                     lambda x: sp.exp(sp.cancel(_trig_reduce(x.args[0]))))


def _drop_sign_powers(e: sp.Expr) -> sp.Expr:
    """sign(a)**k -> sign(a)**(k mod 2): valid wherever a != 0 (printed as an assumption)."""
    return e.replace(lambda x: x.is_Pow and isinstance(x.base, sp.sign) and x.exp.is_Integer
                     and x.base.args[0].is_extended_real is True,
                     lambda x: x.base ** (int(x.exp) % 2))


def _sign_assumptions(e: sp.Basic) -> list[str]:
    """Null sets excluded by sign-power reduction: 'a != 0' for every sign(a) in e."""
    return sorted({f"{_s(a.args[0])} != 0 (null set excluded)" for a in e.atoms(sp.sign)})


def _canon(e: sp.Expr) -> sp.Expr:
    """A sound normal form: b**x = exp(x log b) for b > 0 and symbolic x, log of positive
    products split, exponentials merged, sin² = 1 − cos², then cancel."""
    e = _trig_args(e)
    e = e.replace(lambda x: x.is_Pow and not x.exp.is_Rational and x.base.is_positive and x.base is not sp.E,
                  lambda x: sp.exp(x.exp * sp.log(x.base)))
    e = _exp_merge(sp.expand_log(e))
    e = _drop_sign_powers(e)
    n, d = sp.fraction(sp.together(e))
    n = _trig_reduce(_exp_merge(_trig_reduce(n)))
    d = _trig_reduce(_exp_merge(_trig_reduce(d)))
    return sp.cancel(_exp_merge(n) / _exp_merge(d))


# the strategies: expr -> simplified expr (all sound, none forced)
_STRATEGIES: dict[str, Callable[[sp.Expr], sp.Expr]] = {
    "cancel": lambda e: sp.cancel(sp.together(e)),
    "canon": _canon,
    "norm": lambda e: sp.cancel(_norm(e)),
    "trigsimp": lambda e: sp.cancel(sp.trigsimp(e)),
    "powsimp": lambda e: sp.cancel(sp.powdenest(sp.powsimp(e))),
    "simplify": lambda e: sp.simplify(e),
    "rewrite_exp": lambda e: sp.simplify(e.rewrite(sp.exp)),
}

# (variant, strategy, max seconds), fast first.  Variants: raw; interval (inputs
# u = t/(1+t)); interval_all (inputs and finite-range params)
_ZERO_PLAN: tuple[tuple[str, str, float], ...] = (
    ("raw", "cancel", 1.0), ("raw", "canon", 1.5), ("interval", "canon", 1.5),
    ("raw", "trigsimp", 1.5), ("interval_all", "canon", 1.5), ("raw", "simplify", 2.5),
    ("interval", "simplify", 2.5), ("raw", "rewrite_exp", 2.0),
)
_DIRECT_PLAN = (("raw", "cancel", 1.0), ("interval", "canon", 1.5), ("interval", "simplify", 2.0))
_RATIO_PLAN = (("raw", "cancel", 1.0), ("raw", "canon", 1.5), ("interval", "canon", 1.5),
               ("raw", "simplify", 2.0), ("interval", "simplify", 2.0))


def _variant_sub(variant: str, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> dict:
    if variant == "interval_all":
        return sub
    if variant == "interval":
        return {k: v for k, v in sub.items() if k in inputs}
    return {}


def _apply(expr: sp.Expr, variant: str, strategy: str, sub: dict[sp.Symbol, sp.Expr],
           inputs: tuple = ()) -> sp.Expr:
    vs = _variant_sub(variant, sub, inputs) if inputs else (sub if variant != "raw" else {})
    return _STRATEGIES[strategy](expr.xreplace(vs) if vs else expr)


class _Runner:
    """Runs named attempts under the budget and records them in ``tried``."""

    def __init__(self, budget: Budget) -> None:
        self.budget = budget
        self.tried: list[dict[str, Any]] = []

    def run(self, label: str, cap: float, fn: Callable[..., Any], *args: Any) -> tuple[str, Any]:
        limit = self.budget.slice(cap)
        if limit < _MIN_SLICE:
            return ("timeout", None)
        t0 = time.monotonic()
        status, val = run_limited(fn, *args, timeout=limit)
        rec = {"strategy": label, "seconds": round(time.monotonic() - t0, 3), "outcome": status}
        if status == "error":
            rec["outcome"] = "error: " + str(val)[:200]
        self.tried.append(rec)
        return status, val

    def note(self, outcome: str) -> None:
        if self.tried:
            self.tried[-1]["outcome"] = outcome


def _s(e: Any) -> str:
    return sp.sstr(e, order="lex") if isinstance(e, sp.Basic) else str(e)


def _free_of_inputs(e: sp.Basic, ctx: _Ctx) -> bool:
    ins = set(ctx.inputs) | {ctx.fresh[u] for u in ctx.inputs}
    return not (e.free_symbols & ins)


def _back(e: sp.Expr, ctx: _Ctx) -> sp.Expr:
    """Undo the interval substitution of params in a param-only expression."""
    inv = {}
    for p in ctx.params:
        s = ctx.fresh.get(p)
        if s is None:
            continue
        lo, hi = ctx.ranges[p]
        inv[s] = (p - lo) / (hi - p) if hi.is_finite else p - lo
    return sp.simplify(e.xreplace(inv)) if inv and e.free_symbols & set(inv) else e


def _mid_params(ctx: _Ctx) -> dict[sp.Symbol, sp.Expr]:
    out = {}
    for p in ctx.params:
        lo, hi = ctx.ranges[p]
        out[p] = (lo + hi) / 2 if hi.is_finite else lo + 1
    return out


# ----------------------------------------------------------------------------
# the identity
# ----------------------------------------------------------------------------

def _probe_job(r: sp.Expr, B: sp.Expr, cond: sp.Basic, probes: list[dict]) -> tuple[int, bool, list[str]]:
    """(#probes inside cond, nonzero residual seen, [points where nonzero])."""
    inside, nonzero, where = 0, False, []
    for pt in probes:
        c = cond if cond is sp.true else cond.xreplace({k: sp.Float(sp.N(v, 40), 40) for k, v in pt.items()})
        if c is not sp.true:
            continue
        inside += 1
        rv, bv = _num(r, pt), _num(B, pt)
        if rv is None or bv is None:
            continue
        if abs(rv) > _NONZERO_REL * (abs(rv + bv) + abs(bv) + 1e-300):
            nonzero = True
            where.append(", ".join(f"{k}={v}" for k, v in pt.items()))
    return inside, nonzero, where


def _common_factor(T: sp.Matrix) -> sp.Expr:
    """The product of the multiplicative factors shared by every entry of T."""
    sets = []
    for t in T:
        c = {}
        for f in sp.Mul.make_args(t):
            c[f] = c.get(f, 0) + 1
        sets.append(c)
    common = {f: min(c.get(f, 0) for c in sets) for f in sets[0]}
    return sp.Mul(*[f ** k for f, k in common.items() if k and not f.is_number])


def _stepwise_job(J: sp.Matrix, T: tuple, inputs: tuple, wp: sp.Expr, p_in: sp.Expr, sphere: bool,
                  sub: dict) -> tuple[str, Any, Any, str]:
    """Simplify stepwise: J entrywise, then det(JᵀJ), then w·pdf∘T, then the residual and ratio.

    For a map onto the unit sphere (|T| = 1 proved first) ∂₁T × ∂₂T ∥ T, so
    det(JᵀJ) = det[T, ∂₁T, ∂₂T]²; writing T = h·v (h the factor common to all entries)
    multilinearity gives det[T, ∂T] = h³ det[v, ∂v].  Returns (verdict, residual, ratio, how).
    """
    g, how = None, "gram matrix"
    Tm = sp.Matrix(T)
    if sphere and _is_zero(_canon(sum(x ** 2 for x in Tm.xreplace(sub)) - 1)):
        h = _common_factor(Tm)
        v = Tm / h if h != 1 else Tm
        v = v.applyfunc(lambda e: sp.Mul(*sp.Mul.make_args(e)))
        Jv = v.jacobian(sp.Matrix(inputs))
        M = sp.Matrix.hstack(v, Jv).xreplace(sub).applyfunc(_canon)
        g = (_canon(h.xreplace(sub)) ** 3 * _canon(det_explicit(M))) ** 2
        how = "|T| = 1 proved; det(JᵀJ) = det[T, J]²"
    if g is None:
        Jc = J.xreplace(sub).applyfunc(_canon)
        if Jc.shape[0] == Jc.shape[1]:
            g = _canon(det_explicit(Jc)) ** 2
            how = "det J"
        else:
            g = _canon(det_explicit((Jc.T * Jc).applyfunc(_canon)))
    f = _canon(wp.xreplace(sub))
    pin = p_in.xreplace(sub)
    res = _canon(g * f ** 2 - pin ** 2)
    if _is_zero(res):
        return ("zero", res, sp.Integer(1), how)
    return ("nonzero", res, _canon(g * f ** 2 / pin ** 2), how)


def _prove_branch(r: sp.Expr, B: sp.Expr, cond: sp.Basic, power: int, ctx: _Ctx,
                  run: _Runner, plan: tuple, tag: str, stepwise: Optional[tuple] = None) -> dict[str, Any]:
    """Prove branch residual ``r`` (= A − B) ≡ 0; else diagnose a constant ratio.

    ``stepwise`` = (J, T, w·pdf∘T, p_in, sphere) enables the stepwise strategy.
    """
    out: dict[str, Any] = {"condition": "True" if cond is sp.true else _s(cond),
                           "status": "UNKNOWN", "strategy": None}
    reachable: Optional[bool] = True if cond is sp.true else None
    if cond is not sp.true:
        st, val = run.run(f"{tag}decide condition", 1.0, _decide_rel, cond, ctx.interval)
        if st == "ok" and val is False:
            out.update(status="PROVED", strategy="vacuous: condition false on the input box")
            return out
        reachable = True if (st == "ok" and val is True) else None
    st, val = run.run(f"{tag}probe", 1.5, _probe_job, r, B, cond, ctx.probes)
    nonzero = False
    if st == "ok":
        inside, nonzero, where = val
        if inside:
            reachable = True
        if nonzero:
            run.note(f"nonzero at {len(where)} probe point(s)")
    null_sets = _sign_assumptions(r)
    best: Optional[sp.Expr] = None
    ratios: list[tuple[str, str, sp.Expr]] = []

    def proved(label: str, variant: str) -> dict[str, Any]:
        out.update(status="PROVED", strategy=label, assumptions=ctx.variant_assumptions(variant) + null_sets)
        return out

    for variant in (("raw", "interval") if stepwise else ()):
        if nonzero and variant != "raw":
            break
        label = f"{tag}{variant}+stepwise"
        st, val = run.run(label, 3.0, _stepwise_job, *stepwise, _variant_sub(variant, ctx.interval, ctx.inputs))
        if st != "ok":
            continue
        verdict, res, ratio, how = val
        if verdict == "zero":
            run.note(f"zero ({how})")
            return proved(f"{label} ({how})", variant)
        run.note("nonzero: " + _s(res)[:120])
        best = res if best is None or sp.count_ops(res) < sp.count_ops(best) else best
        ratios.append((label, variant, ratio))
    if not nonzero:
        for variant, strat, cap in plan:
            label = f"{tag}{variant}+{strat}"
            st, val = run.run(label, cap, _apply, r, variant, strat, ctx.interval, ctx.inputs)
            if run.budget.remaining() < _MIN_SLICE and st == "timeout":
                break
            if st != "ok":
                continue
            if _is_zero(val):
                run.note("zero")
                return proved(label, variant)
            run.note("nonzero: " + _s(val)[:120])
            if best is None or sp.count_ops(val) < sp.count_ops(best):
                best = val
            if val.is_number:
                break
    # diagnosis: is the (squared) ratio a constant?
    q = (r + B) / B
    candidates = [(label, variant, ratio) for label, variant, ratio in ratios if _free_of_inputs(ratio, ctx)]
    if not candidates:
        for variant, strat, cap in _RATIO_PLAN[:3] if stepwise else _RATIO_PLAN:
            label = f"{tag}ratio:{variant}+{strat}"
            st, val = run.run(label, cap, _apply, q, variant, strat, ctx.interval, ctx.inputs)
            if st != "ok":
                continue
            if _free_of_inputs(val, ctx):
                candidates.append((label, variant, val))
                break
            run.note("not constant")
    for label, variant, val in candidates[:1]:
        if variant == "interval_all":
            val = _back(val, ctx)
        k = sp.sqrt(val) if power == 2 else val
        out["ratio"] = _s(k)
        if val == 1:
            run.note("ratio == 1")
            return proved(label, variant)
        kv = _num(k, _mid_params(ctx))
        if kv is not None and abs(kv - 1) > 1e-9 and reachable:
            run.note(f"constant ratio {_s(k)}")
            out.update(status="FAILED", strategy=label, ratio_value=float(kv.real),
                       named=name_constant(float(kv.real)) if k.is_number else None)
            if not k.is_number:
                out["ratio_at"] = {str(p): _s(v) for p, v in _mid_params(ctx).items()}
            return out
    if best is not None:
        out["residual"] = _s(best)
    return out


def _fold_job(expr: sp.Expr) -> list[tuple[sp.Expr, sp.Basic]]:
    return _branches(expr)


def _prove_form(A: sp.Expr, B: sp.Expr, power: int, ctx: _Ctx, run: _Runner,
                plan: tuple, stepwise: Optional[tuple] = None) -> dict[str, Any]:
    form = "squared" if power == 2 else "direct"
    tag0 = "" if power == 2 else "direct:"
    r = A - B
    if r.has(sp.Piecewise):
        st, val = run.run(f"{tag0}piecewise_fold", 2.0, _fold_job, r)
        branches = val if st == "ok" else [(r, sp.true)]
    else:
        branches = [(r, sp.true)]
    results = []
    for i, (rb, cond) in enumerate(branches):
        tag = tag0 + (f"branch{i}:" if len(branches) > 1 else "")
        results.append(_prove_branch(rb, B, cond, power, ctx, run, plan, tag,
                                     stepwise if len(branches) == 1 else None))
    stats = [b["status"] for b in results]
    status = "PROVED" if all(s == "PROVED" for s in stats) else \
        ("FAILED" if "FAILED" in stats else "UNKNOWN")
    return {"form": form, "status": status, "branches": results}


def prove_identity(spec: Spec, deriv: Derivation, budget: Budget) -> CheckResult:
    """Prove det(JᵀJ)(w·pdf)² − p_in² ≡ 0 (and, for m == n, |det J|·w·pdf − p_in ≡ 0)."""
    t0 = time.monotonic()
    ctx = _context(spec)
    run = _Runner(budget)
    b = ctx.base
    A = (deriv.gram_det * (deriv.weight * deriv.pdf_at_T) ** 2).xreplace(b)
    B = (deriv.p_in ** 2).xreplace(b)
    stepwise = None
    if not A.has(sp.Piecewise) and not B.has(sp.Piecewise):
        sphere = spec.support.domain == "sphere" and spec.m == 3 and spec.n == 2 and spec.measure.kind == "surface"
        stepwise = (deriv.J.xreplace(b), tuple(t.xreplace(b) for t in spec.transform), ctx.inputs,
                    (deriv.weight * deriv.pdf_at_T).xreplace(b), deriv.p_in.xreplace(b), sphere)
    res = _prove_form(A, B, 2, ctx, run, _ZERO_PLAN, stepwise)
    if res["status"] != "PROVED" and spec.m == spec.n and budget.remaining() > _MIN_SLICE:
        direct = _prove_form((deriv.abs_det * deriv.weight * deriv.pdf_at_T).xreplace(b),
                             deriv.p_in.xreplace(b), 1, ctx, run, _DIRECT_PLAN)
        if direct["status"] == "PROVED" or (direct["status"] == "FAILED" and res["status"] == "UNKNOWN"):
            res = direct
    return _identity_result(spec, ctx, run, res, time.monotonic() - t0)


def _identity_result(spec: Spec, ctx: _Ctx, run: _Runner, res: dict[str, Any],
                     seconds: float) -> CheckResult:
    branches = res["branches"]
    assumptions = list(ctx.assumptions)
    for br in branches:
        for a in br.pop("assumptions", []) or []:
            if a not in assumptions:
                assumptions.append(a)
    status = res["status"]
    strategies = sorted({br["strategy"] for br in branches if br.get("strategy")})
    ev: dict[str, Any] = {
        "strategy": "; ".join(strategies) if strategies else None,
        "form": res["form"],
        "assumptions": assumptions,
        "branches": branches,
        "tried": run.tried,
    }
    if res["form"] == "squared":
        ev["requires"] = "sign check: pdf(T(u)) >= 0, w >= 0, p_in >= 0"
    form = "det(JᵀJ)·(w·pdf)² = p_in²" if res["form"] == "squared" else "|det J|·w·pdf = p_in"
    if status == "PROVED":
        ev["simplified_ratio"] = "1"
        nb = len(branches)
        msg = f"{form} proved identically" + (f" on each of {nb} branches" if nb > 1 else "")
    elif status == "FAILED":
        bad = next(br for br in branches if br["status"] == "FAILED")
        ev["simplified_ratio"] = bad.get("ratio")
        ev["ratio"] = bad.get("ratio_value")
        ev["named"] = bad.get("named")
        where = "" if bad["condition"] == "True" else f" on branch {bad['condition']}"
        msg = (f"|det J|·w·pdf/p_in simplifies to the constant {bad.get('ratio')}"
               + (f" (= {bad['named']})" if bad.get("named") else "") + f"{where}, not 1")
    else:
        res_str = [br.get("residual") for br in branches if br.get("residual")]
        if res_str:
            ev["simplified_residual"] = res_str[0]
        msg = "not proved within budget" + (f"; simplified residual {res_str[0][:200]}" if res_str else "")
    return CheckResult(check="identity", status=status, method="symbolic (sympy)", message=msg,
                       evidence=ev, seconds=seconds)


# ----------------------------------------------------------------------------
# sign
# ----------------------------------------------------------------------------

def _nonneg_job(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> Optional[str]:
    """Which normalisation proves e >= 0 (None if none)."""
    if _nonneg(e):
        return "structural"
    if _nonneg(_norm(e)):
        return "norm"
    for variant in ("interval", "interval_all"):
        ei = e.xreplace(_variant_sub(variant, sub, inputs))
        if _nonneg(ei) or _nonneg(_norm(ei)):
            return f"{variant}+norm"
    return None


def _nonneg_simplify_job(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> Optional[str]:
    for variant in ("interval", "interval_all"):
        if _nonneg(_norm(sp.simplify(e.xreplace(_variant_sub(variant, sub, inputs))))):
            return f"{variant}+simplify"
    return None


def _negative_job(e: sp.Expr, points: list[dict]) -> Optional[tuple[str, str]]:
    """First grid point where e is negative at 30 and at 50 digits: (point, value)."""
    for pt in points:
        v = _num(e, pt, 30)
        if v is None or abs(v.imag) > 1e-25 or v.real >= -1e-20:
            continue
        v2 = _num(e, pt, 50)
        if v2 is not None and abs(v2.imag) <= 1e-40 and v2.real < -1e-20:
            return (", ".join(f"{k}={v}" for k, v in pt.items()), f"{v2.real:.12g}")
    return None


def _grid(ctx: _Ctx, per_axis: int = 5, cap: int = 400) -> list[dict[sp.Symbol, sp.Expr]]:
    """Rational grid over the open box (inputs and params) plus the probe points."""
    axes = []
    fr = [sp.Rational(2 * i + 1, 2 * per_axis) for i in range(per_axis)]
    fr = [sp.Rational(1, 100)] + fr + [sp.Rational(99, 100)]
    for v in ctx.variables:
        if v in ctx.ranges:
            lo, hi = ctx.ranges[v]
            axes.append([lo + (hi - lo) * f if hi.is_finite else lo + 1 + 4 * f for f in (fr[1], fr[len(fr) // 2], fr[-2])])
        else:
            axes.append(fr)
    pts = [dict(zip(ctx.variables, c)) for c in itertools.product(*axes)]
    step = max(1, len(pts) // cap)
    return pts[::step] + list(ctx.probes)


def prove_sign(spec: Spec, deriv: Derivation, budget: Budget) -> CheckResult:
    """Prove pdf(T(u)) >= 0, w(T(u)) >= 0 and p_in(u) >= 0 on the input box."""
    t0 = time.monotonic()
    ctx = _context(spec)
    run = _Runner(budget)
    parts = {"pdf": deriv.pdf_at_T, "weight": deriv.weight, "input_pdf": deriv.p_in}
    details: dict[str, Any] = {}
    status = "PROVED"
    where = None
    for name, q in parts.items():
        q = q.xreplace(ctx.base)
        st, brs = run.run(f"{name}:piecewise_fold", 2.0, _fold_job, q) if q.has(sp.Piecewise) \
            else ("ok", [(q, sp.true)])
        if st != "ok":
            brs = [(q, sp.true)]
        ok = True
        how = []
        for i, (e, cond) in enumerate(brs):
            tag = f"{name}:" + (f"branch{i}:" if len(brs) > 1 else "")
            if cond is not sp.true:
                st, val = run.run(f"{tag}decide condition", 1.0, _decide_rel, cond, ctx.interval)
                if st == "ok" and val is False:
                    how.append("vacuous")
                    continue
            st, val = run.run(f"{tag}nonneg", 1.5, _nonneg_job, e, ctx.interval, ctx.inputs)
            if not (st == "ok" and val):
                st, val = run.run(f"{tag}nonneg simplify", 2.0, _nonneg_simplify_job, e, ctx.interval, ctx.inputs)
            if st == "ok" and val:
                run.note(f"nonnegative ({val})")
                how.append(val)
            else:
                ok = False
                break
        if ok:
            details[name] = {"status": "PROVED", "by": how}
            continue
        st, neg = run.run(f"{name}:negative search", 3.0, _negative_job, q, _grid(ctx))
        if st == "ok" and neg:
            details[name] = {"status": "FAILED", "point": neg[0], "value": neg[1]}
            status = "FAILED"
            where = {"point": neg[0], "value": neg[1], "quantity": name}
            break
        details[name] = {"status": "UNKNOWN"}
        status = "UNKNOWN"
    if status == "PROVED":
        msg = "pdf(T(u)), w and p_in are nonnegative on the input box"
    elif status == "FAILED":
        msg = f"{where['quantity']} is negative at {where['point']} (value {where['value']}, 50-digit evaluation)"
    else:
        msg = "sign not proved within budget"
    ev = {"strategy": "structural sign rules after sound normalisation", "assumptions": ctx.assumptions
          + ctx.interval_assumptions, "parts": details, "tried": run.tried}
    return CheckResult(check="sign", status=status, method="symbolic (sympy)", message=msg,
                       evidence=ev, where=where, seconds=time.monotonic() - t0)


# ----------------------------------------------------------------------------
# inverse
# ----------------------------------------------------------------------------

class _Undecided(Exception):
    """A Piecewise condition whose truth value on a cell is not proved."""


def _resolve(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr]) -> sp.Expr:
    """Replace each Piecewise by the branch that provably applies on the (substituted) cell."""
    def pick(pw: sp.Piecewise) -> sp.Expr:
        for expr, cond in pw.args:
            d = _decide_rel(cond, sub)
            if d is True:
                return expr
            if d is None:
                raise _Undecided(_s(cond))
        raise _Undecided("no branch applies")
    return e.replace(lambda x: isinstance(x, sp.Piecewise), pick)


def _linear_angle(phi: sp.Expr, inputs: tuple[sp.Symbol, ...]) -> Optional[tuple[sp.Symbol, sp.Expr, sp.Expr]]:
    """phi = alpha + beta*u for one input u and real numbers alpha, beta != 0."""
    fs = phi.free_symbols
    if len(fs) != 1 or next(iter(fs)) not in inputs:
        return None
    u = next(iter(fs))
    try:
        poly = sp.Poly(sp.expand(phi), u)
    except sp.PolynomialError:
        return None
    if poly.degree() != 1:
        return None
    beta, alpha = poly.all_coeffs()
    if not (beta.is_number and alpha.is_number and beta.is_real and alpha.is_real and beta != 0):
        return None
    return u, alpha, beta


def _atan2_angle(at: sp.Expr, inputs: tuple[sp.Symbol, ...], sub: dict) -> Optional[tuple]:
    """If atan2(Y, X) = atan2(c sin phi, c cos phi) with c > 0 proved and phi linear in one input."""
    Y, X = at.args
    cands = {c.args[0] for c in X.atoms(sp.cos)} | {s.args[0] for s in Y.atoms(sp.sin)}
    for phi in sorted(cands, key=_s):
        lin = _linear_angle(phi, inputs)
        if lin is None:
            continue
        Z = X * sp.sin(phi) - Y * sp.cos(phi)
        if not (_is_zero(sp.cancel(sp.together(Z))) or _is_zero(sp.trigsimp(Z))):
            continue
        h = _common_factor(sp.Matrix([X, Y]))
        rest = sp.trigsimp(sp.cancel((X * sp.cos(phi) + Y * sp.sin(phi)) / h))
        sub_in = {k: v for k, v in sub.items() if k in inputs}
        if all(_positive(f, sub) or _positive(_norm(f.xreplace(sub_in))) or _positive(_norm(f.xreplace(sub)))
               for f in (h, rest)):
            return (phi,) + lin
    return None


def _inverse_setup(spec_inverse: tuple, out_sub: dict, base: dict, inputs: tuple,
                   sub: dict) -> tuple[list[sp.Expr], list[tuple[sp.Expr, Optional[tuple]]]]:
    """Composed residuals T⁻¹(T(u))_k − u_k and the analysis of each atan2 in them."""
    res = [(e.xreplace(base).xreplace(out_sub) - u) for e, u in zip(spec_inverse, inputs)]
    atans = sorted(set().union(*[r.atoms(sp.atan2) for r in res]), key=_s)
    return res, [(a, _atan2_angle(a, inputs, sub)) for a in atans]


def _cells(angles: list[tuple], inputs: tuple) -> list[dict[sp.Symbol, tuple[sp.Expr, sp.Expr]]]:
    """Split (0,1) for each angle input where alpha + beta*u crosses an odd multiple of pi."""
    cuts: dict[sp.Symbol, set] = {}
    for _, (phi, u, alpha, beta) in angles:
        lo, hi = sorted([float(alpha), float(alpha + beta)])
        for m in range(math.floor((lo - math.pi) / (2 * math.pi)) - 1, math.ceil((hi + math.pi) / (2 * math.pi)) + 1):
            c = sp.nsimplify(((2 * m + 1) * sp.pi - alpha) / beta)
            if 0 < float(c) < 1:
                cuts.setdefault(u, set()).add(c)
    axes = []
    for u in inputs:
        pts = [sp.Integer(0)] + sorted(cuts.get(u, set()), key=float) + [sp.Integer(1)]
        axes.append([(u, (a, b)) for a, b in zip(pts, pts[1:])])
    return [dict(c) for c in itertools.product(*axes)]


def _cell_sub(cell: dict, ctx: _Ctx) -> dict[sp.Symbol, sp.Expr]:
    sub = dict(ctx.interval)
    for u, (a, b) in cell.items():
        t = ctx.fresh[u]
        sub[u] = a + (b - a) * t / (1 + t)
    return sub


def _inverse_cell_job(r: sp.Expr, repl: dict, csub: dict, strategies: tuple[str, ...]) -> tuple[str, str]:
    """('zero', how) | ('nonzero', residual) | ('undecided', cond) for one residual on one cell."""
    e = r.xreplace(repl)
    try:
        pieces = [(_resolve(e, csub), sp.true)]
    except _Undecided:
        pieces = [(b, c) for b, c in _branches(e) if _decide_rel(c, csub) is not False]
    last = ""
    for b, c in pieces:
        ok = False
        for strat in strategies:
            for variant in ("raw", "interval"):
                v = _apply(b, variant, strat, csub)
                if _is_zero(v):
                    ok = True
                    break
                last = _s(v)
            if ok:
                break
        if not ok:
            return ("nonzero", (last if c is sp.true else f"{last} on {_s(c)}")[:300])
    return ("zero", "branches" if len(pieces) > 1 else "resolved")


def _inverse_probe_job(res: list[sp.Expr], probes: list[dict], names: list[str]) -> Optional[dict]:
    for pt in probes:
        for r, name in zip(res, names):
            v = _num(r, pt, 30)
            if v is None or abs(v) <= 1e-9:
                continue
            v2 = _num(r, pt, 50)
            if v2 is not None and abs(v2) > 1e-9:
                return {"point": ", ".join(f"{k}={x}" for k, x in pt.items()), "input": name,
                        "residual": f"{abs(v2):.6g}"}
    return None


def prove_inverse(spec: Spec, budget: Budget) -> Optional[CheckResult]:
    """Prove T⁻¹(T(u)) − u ≡ 0 on (0,1)^n (per cell of the atan2 branch cuts, per branch)."""
    if spec.inverse is None:
        return None
    t0 = time.monotonic()
    ctx = _context(spec)
    run = _Runner(budget)
    ev: dict[str, Any] = {"assumptions": ctx.assumptions + ctx.interval_assumptions, "tried": run.tried}

    def result(status: str, msg: str, where: Optional[dict] = None, **extra: Any) -> CheckResult:
        ev.update(extra)
        return CheckResult(check="inverse", status=status, method="symbolic (sympy)", message=msg,
                           evidence=ev, where=where, seconds=time.monotonic() - t0)

    st, val = run.run("compose", 3.0, _inverse_setup, spec.inverse, output_substitution(spec),
                      ctx.base, ctx.inputs, ctx.interval)
    if st != "ok":
        return result("UNKNOWN", f"could not compose T⁻¹∘T ({st})")
    res, atans = val
    names = [str(u) for u in ctx.inputs]
    st, bad = run.run("probe", 2.0, _inverse_probe_job, res, ctx.probes, names)
    if st == "ok" and bad:
        run.note("nonzero")
        return result("FAILED", f"T⁻¹(T(u)) != u for {bad['input']} at {bad['point']} "
                      f"(|residual| {bad['residual']}, 50-digit evaluation)", where=bad,
                      strategy="exact-point evaluation")
    angles = [(a, info) for a, info in atans if info is not None]
    unhandled = [_s(a) for a, info in atans if info is None]
    cells = _cells(angles, ctx.inputs)
    branches = []
    status = "PROVED"
    for cell in cells:
        csub = _cell_sub(cell, ctx)
        repl = {}
        for a, (phi, u, alpha, beta) in angles:
            lo, hi = cell[u]
            mid = float(alpha + beta * (lo + hi) / 2)
            repl[a] = phi - 2 * sp.pi * round(mid / (2 * math.pi))
        cond = " & ".join(f"{lo} < {u} < {hi}" for u, (lo, hi) in sorted(cell.items(), key=lambda kv: str(kv[0]))
                          if (lo, hi) != (0, 1)) or "True"
        for r, name in zip(res, names):
            if cell is not cells[0] and not r.has(sp.Piecewise) and not (r.atoms(sp.atan2) & set(repl)):
                continue  # cell-independent: proved (or not) once, on the first cell, for the whole box
            if cell is cells[0] and not r.has(sp.Piecewise) and not (r.atoms(sp.atan2) & set(repl)):
                label, bcond, bsub = f"{name} on the whole box", "True", dict(ctx.interval)
            else:
                label, bcond, bsub = f"{name} on {cond}", cond, csub
            st, val = run.run(label, 3.0, _inverse_cell_job, r, repl, bsub, ("cancel", "canon", "trigsimp", "simplify"))
            if st == "ok" and val[0] == "zero":
                run.note("zero")
                branches.append({"condition": bcond, "input": name, "status": "PROVED", "strategy": val[1]})
            else:
                status = "UNKNOWN"
                branches.append({"condition": bcond, "input": name, "status": "UNKNOWN",
                                 "strategy": None, "residual": val[1] if st == "ok" else st})
    extra = {"branches": branches, "strategy": "per-cell resolution of branches; atan2(c sin phi, c cos phi) "
             "= phi - 2 pi k with c > 0 proved and phi in (-pi, pi) + 2 pi k on the cell",
             "unhandled_atan2": unhandled}
    if status == "PROVED":
        return result("PROVED", f"T⁻¹(T(u)) = u proved on {len(cells)} cell(s)", **extra)
    return result("UNKNOWN", "T⁻¹(T(u)) = u not proved symbolically within budget", **extra)


# ----------------------------------------------------------------------------
# normalisation
# ----------------------------------------------------------------------------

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
    s1 = True if _norm(c1.xreplace(sub)).is_positive else (False if _norm(c1.xreplace(sub)).is_negative else None)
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
        above_lo = _decide_rel(sp.GreaterThan(b, lo, evaluate=False), sub)
        below_hi = _decide_rel(sp.LessThan(b, hi, evaluate=False), sub)
        if side == "lo" and _decide_rel(sp.LessThan(b, lo, evaluate=False), sub) is True:
            continue
        if side == "hi" and _decide_rel(sp.GreaterThan(b, hi, evaluate=False), sub) is True:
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
    if rest:
        g = sp.Piecewise((g, sp.And(*[r.xreplace({b: rho * sp.cos(phi), c: rho * sp.sin(phi)}) for r in rest])),
                         (0, True))
    desc = f"{a} in ({_s(lo)}, {_s(hi)}), {b} = sqrt(1-{a}**2)*cos(phi), {c} = sqrt(1-{a}**2)*sin(phi), dA = d{a} dphi"
    if not g.has(phi):
        return 2 * sp.pi * _integrate(g, (a, lo, hi)), desc
    return _integrate(g, (phi, 0, 2 * sp.pi), (a, lo, hi)), desc


def _box_job(f: sp.Expr, box: tuple, where: tuple, sub: dict) -> tuple[sp.Expr, str]:
    """∫ over the box ∩ where; a disk condition x²+y² < R² inside the box goes polar."""
    lims = {v: (lo, hi) for v, lo, hi in box}
    outs = [v for v, _, _ in box]
    where = list(where)
    for c in where:
        for x, y in itertools.combinations(outs, 2):
            R2 = _is_disk(c, x, y)
            if R2 is None or not _norm(R2.xreplace(sub)).is_positive:
                continue
            R = sp.sqrt(R2)
            inside = all(_decide_rel(sp.LessThan(lims[v][0], -R, evaluate=False), sub) is True and
                         _decide_rel(sp.GreaterThan(lims[v][1], R, evaluate=False), sub) is True for v in (x, y))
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
            return val, f"polar: {x} = r*cos(phi), {y} = r*sin(phi), r in (0, {_s(R)}), dA = r dr dphi"
    order = list(reversed(outs))
    rest = where
    bounds = []
    for i, v in enumerate(order):
        lo, hi, rest = _tighten(lims[v][0], lims[v][1], rest, v, sub, set(outs))
        bounds.append((v, lo, hi))
    g = f if not rest else sp.Piecewise((f, sp.And(*rest)), (0, True))
    return _integrate(g, *bounds), "iterated over the box: " + ", ".join(f"{v} in ({_s(a)}, {_s(b)})" for v, a, b in bounds)


def _all_branches_one(val: sp.Expr) -> bool:
    if val == 1:
        return True
    if isinstance(val, sp.Piecewise):
        return val.args[-1][1] is sp.true and all(_all_branches_one(sp.simplify(e)) for e, _ in val.args)
    return False


def _norm_value_job(val: sp.Expr, sub: dict) -> sp.Expr:
    """Simplify an integral value; Piecewise conditions on params are decided from their
    ranges where possible; 1 (proved) if every remaining branch is 1."""
    v = sp.simplify(val)
    if _all_branches_one(v):
        return sp.Integer(1)
    for s in ({}, sub):
        try:
            v2 = sp.simplify(_resolve(v, s))
        except _Undecided:
            continue
        if _all_branches_one(v2):
            return sp.Integer(1)
        v = v2
    return v


def prove_normalisation(spec: Spec, budget: Budget) -> CheckResult:
    """Prove ∫_support pdf dμ = 1 for all params in range (dμ includes a measure density)."""
    t0 = time.monotonic()
    ctx = _context(spec)
    run = _Runner(budget)
    b = ctx.base
    f = spec.pdf
    if spec.measure.kind == "density" and spec.measure.density is not None:
        f = f * spec.measure.density
    f = f.xreplace(b)
    where = tuple(w.xreplace(b) for w in spec.support.where)
    psub = {p: ctx.interval[p] for p in ctx.params if p in ctx.interval}
    if spec.support.domain == "sphere":
        st, val = run.run("integrate (sphere, axis coordinates)", 5.0, _sphere_job, f, tuple(spec.outputs), where, psub)
    else:
        box = tuple((v, _exact(lo).xreplace(b), _exact(hi).xreplace(b)) for v, lo, hi in spec.support.box)
        st, val = run.run("integrate (box)", 5.0, _box_job, f, box, where, psub)
    ev: dict[str, Any] = {"assumptions": ctx.assumptions, "tried": run.tried}

    def result(status: str, msg: str, **extra: Any) -> CheckResult:
        ev.update(extra)
        return CheckResult(check="normalisation", status=status, method="symbolic (sympy integrate)",
                           message=msg, evidence=ev, seconds=time.monotonic() - t0)

    if st != "ok":
        return result("UNKNOWN", f"integral not evaluated within budget ({st})")
    value, coords = val
    run.note("evaluated")
    if value != 1:
        st, v2 = run.run("simplify integral", 3.0, _norm_value_job, value, psub)
        if st == "ok":
            value = v2
    ev["coordinates"] = coords
    ev["integral"] = _s(value)
    if value == 1:
        return result("PROVED", "∫ pdf dμ = 1 over the support, for all params in range",
                      strategy="sympy integrate + simplify")
    if value.is_number:
        v = complex(sp.N(value, 30))
        return result("FAILED", f"∫ pdf dμ = {_s(value)} ≈ {v.real:.12g}, not 1",
                      strategy="sympy integrate", value=v.real, named=name_constant(v.real))
    if not value.has(sp.Piecewise):
        mid = _mid_params(ctx)
        v = _num(value, mid, 30)
        if v is not None and abs(v - 1) > 1e-9:
            return result("FAILED", f"∫ pdf dμ = {_s(value)}, which is {v.real:.12g} at "
                          + ", ".join(f"{k}={x}" for k, x in mid.items()),
                          strategy="sympy integrate", value=v.real, at={str(k): _s(x) for k, x in mid.items()})
    return result("UNKNOWN", f"integral {_s(value)[:200]} not simplified to 1")


# ----------------------------------------------------------------------------
# explain
# ----------------------------------------------------------------------------

def _explain_job(J: sp.Matrix, g: sp.Expr) -> tuple[str, str]:
    return _s(sp.simplify(J)), _s(sp.simplify(g))


def explain(spec: Spec, deriv: Derivation, identity: CheckResult) -> dict[str, str]:
    """J, det(JᵀJ) and the simplified product sqrt(det JᵀJ)·w·pdf/p_in, as sstr strings."""
    st, val = run_limited(_explain_job, deriv.J, deriv.gram_det, timeout=2.0)
    J, g = val if st == "ok" else (_s(deriv.J), _s(deriv.gram_det))
    prod = identity.evidence.get("simplified_ratio") if identity.evidence else None
    return {"J": J, "gram_det": g,
            "product": prod if prod is not None else _s(deriv.ratio),
            "identity": f"{identity.status} ({identity.evidence.get('form', '?')} form)"}
