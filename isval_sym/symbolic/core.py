"""Shared core of the symbolic prover: context, sound substitutions, probe points,
pure helpers, simplification strategies and the budgeted runner.

Soundness: the only facts used are the declared ranges.  Inputs are positive
symbols; the *interval substitution* ``u = t/(1+t)`` with ``t > 0`` is a
bijection (0,∞) → (0,1) that makes ``1 − u = 1/(1+t)`` visibly positive, and a
parameter with finite range [lo, hi] becomes ``lo + (hi−lo)·s/(1+s)``, ``s > 0``
(its open interior; a parameter with lo = 0 is taken positive, i.e. the interior).
No forced rewrite (``force=True``) is ever used; ``sign(a)**2 = 1`` is used only
for real ``a`` with ``a != 0`` printed as an excluded null set.  A residual is PROVED
only when a strategy returns the literal ``0`` (or the ratio the literal ``1``).
Numbers at exact probe points (mpmath, 30 and 50 digits) only steer the search.

Every sympy call runs in :func:`budget.run_limited` (a killed child process)
under a CPU slice of the caller's :class:`Budget` (:class:`Runner`), so each prover
uses at most its budget of CPU time, whatever the machine's load, and returns within
its wall backstop.  Piecewise expressions are folded
(:func:`piecewise_branches`) and proved per branch; a branch whose condition is
provably false on the box (:func:`decide_rel`) is vacuous.
"""
from __future__ import annotations

import functools

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import sympy as sp

from ..budget import Budget, run_limited
from ..compiled import lambdify_exprs
from ..dag import dag_atoms
from ..model import Spec
from ..results import CheckName, CheckResult, Status

MIN_SLICE = 0.05              # CPU seconds: a budget slice below this is not started
_PROBE_DPS = 30


# ----------------------------------------------------------------------------
# context: symbols, sound substitutions, probe points
# ----------------------------------------------------------------------------

def exact(x: sp.Expr) -> sp.Expr:
    """A Float bound becomes the Rational it denotes (0.99 -> 99/100)."""
    x = sp.sympify(x) if not isinstance(x, sp.Basic) else x
    if x.has(sp.Float):
        return sp.nsimplify(x, rational=True)
    return x


@dataclass
class Context:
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


def _spec_names(spec: Spec) -> set[str]:
    """Every symbol name a spec declares or uses (inputs, outputs, params, lets)."""
    names = {s.name for s in spec.inputs} | {s.name for s in spec.outputs}
    names |= {p.name for p in spec.params} | {s.name for s, _ in spec.lets}
    for e in (*spec.transform, spec.pdf, spec.input_pdf, *(spec.inverse or ())):
        if isinstance(e, sp.Basic):
            names |= {s.name for s in e.free_symbols}
    return names


def fresh_namer(spec: Spec) -> Callable[[str], str]:
    """``stem`` made distinct from every spec name and every name given before: the stem
    itself (``t_u1``) unless a user symbol is called so, else ``t_u1_``, ``t_u1__``, ...
    (a user symbol named like an internal one would otherwise be the same sympy Symbol:
    ``u1 = t_u1/(1 + t_u1)`` would tie u1 to a param ``t_u1``)."""
    taken = _spec_names(spec)

    def fresh(stem: str) -> str:
        name = stem
        while name in taken:
            name += "_"
        taken.add(name)
        return name
    return fresh


def make_context(spec: Spec, n_probes: int = 8) -> Context:
    """The :class:`Context` of ``spec``: interior symbols, interval substitutions and
    ``n_probes`` exact rational probe points (shifted Halton) inside the open box."""
    inputs = tuple(spec.inputs)
    fresh_name = fresh_namer(spec)
    base: dict[sp.Symbol, sp.Symbol] = {}
    params, ranges = [], {}
    interval: dict[sp.Symbol, sp.Expr] = {}
    fresh: dict[sp.Symbol, sp.Symbol] = {}
    assumptions = spec.assumptions()
    iv_assume: list[str] = []
    for u in inputs:
        t = sp.Symbol(fresh_name(f"t_{u.name}"), positive=True)
        fresh[u] = t
        interval[u] = t / (1 + t)
        iv_assume.append(f"{u} = {t}/(1 + {t}), {t} > 0")
    for p in spec.params:
        lo, hi = exact(p.lo), exact(p.hi)
        sym = p.symbol
        if not sym.is_positive and lo.is_nonnegative:
            sym = sp.Symbol(p.name, positive=True)
            base[p.symbol] = sym
            assumptions.append(f"0 < {p.name} (interior of [{p.lo}, {p.hi}])")
        params.append(sym)
        ranges[sym] = (lo, hi)
        s = sp.Symbol(fresh_name(f"s_{p.name}"), positive=True)
        if lo.is_finite and hi.is_finite:
            fresh[sym] = s
            interval[sym] = lo + (hi - lo) * s / (1 + s)
            iv_assume.append(f"{p.name} = {lo} + ({hi - lo})*{s}/(1 + {s}), {s} > 0")
        elif lo.is_finite and hi == sp.oo:
            fresh[sym] = s
            interval[sym] = lo + s
            iv_assume.append(f"{p.name} = {lo} + {s}, {s} > 0")
    ctx = Context(inputs, tuple(params), ranges, base, interval, fresh, assumptions, iv_assume)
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

@functools.lru_cache(maxsize=64)
def _mp_function(keys: tuple, expr: sp.Basic) -> Callable[..., Any]:
    """The mpmath function of ``expr`` at ``keys``, compiled once per (keys, expr): the probes
    evaluate one residual at several points (its constants are mpmath's, read at call time,
    so the working precision of each call applies)."""
    return lambdify_exprs(keys, expr, backend="mpmath")


def num_at(expr: sp.Basic, pt: dict[sp.Symbol, sp.Expr], dps: int = _PROBE_DPS) -> Optional[complex]:
    """``expr`` at the exact point ``pt`` to about ``dps`` digits (mpmath), or None."""
    import mpmath
    keys = sorted(pt, key=str)
    try:
        with mpmath.workdps(dps + 10):
            f = _mp_function(tuple(keys), expr)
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


def factor_sums(e: sp.Basic) -> sp.Basic:
    """Bottom-up: every sum becomes factor(together(sum)) (sound rational normal form)."""
    if not isinstance(e, sp.Expr) or e.is_Atom:
        return e
    args = [factor_sums(a) for a in e.args]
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
    if proved_positive(factor_sums(sp.expand((1 - b).xreplace(sub)))):
        return -1
    if proved_positive(factor_sums(sp.expand((b - 1).xreplace(sub)))):
        return 1
    return None


def _exponent_sign(E: sp.Expr, sub: Optional[dict]) -> Optional[int]:
    """Sign of z where E = exp(z), or E = b**x = exp(x log b) with b > 0."""
    if isinstance(E, sp.exp):
        z = E.args[0]
        return 1 if proved_positive(z, sub) else (-1 if proved_positive(-z, sub) else None)
    b, x = E.args
    ls = _log_sign(b, sub)
    xs = 1 if proved_positive(x, sub) else (-1 if proved_positive(-x, sub) else None)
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


def proved_positive(e: sp.Expr, sub: Optional[dict] = None) -> bool:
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
            elif not proved_positive(f, sub):
                return False
        return neg % 2 == 0
    if e.is_Pow:
        return bool(e.exp.is_extended_real) and proved_positive(e.base, sub)
    if isinstance(e, sp.exp):
        return bool(e.args[0].is_extended_real)
    return False


def nonneg_where_real(e: sp.Expr) -> bool:
    """Structural proof that ``e >= 0`` at every point where ``e`` is real: a product of factors
    proved positive, even roots (``a**(k/2m)``: ``>= 0`` or not real) and even powers of reals."""
    if proved_positive(e) or e.is_nonnegative:
        return True
    if e.is_Mul:
        return all(nonneg_where_real(f) for f in e.args)
    if e.is_Pow:
        b, x = e.args
        if x.is_Rational and x.q % 2 == 0:
            return True
        if x.is_integer and x.is_even and b.is_extended_real:
            return True
        return bool(x.is_extended_real) and nonneg_where_real(b)
    return False


def drop_real_max(e: sp.Expr) -> sp.Expr:
    """``Max(0, a) -> a`` where ``a >= 0`` wherever real (:func:`nonneg_where_real`): the same
    value at every point where the expression is real, the identity's domain (a residual
    simplified with sqrt(a)² = a is likewise an identity where its terms are real)."""
    def drop(m: sp.Max) -> sp.Expr:
        rest = [a for a in m.args if a != 0]
        return rest[0] if len(m.args) == 2 and len(rest) == 1 and nonneg_where_real(rest[0]) else m
    return e.replace(lambda x: isinstance(x, sp.Max), drop) if e.has(sp.Max) else e


def pull_max_factors(e: sp.Expr) -> sp.Expr:
    """``Max(0, c·y) -> c·Max(0, y)`` for each factor ``c`` of the argument that is ``>= 0``
    wherever real (:func:`nonneg_where_real`), with ``y`` expanded: the same value at every
    real point, since ``Max(0, c·y) = c·Max(0, y)`` for ``c >= 0`` (the factors as written and
    then those of the rest in :func:`canon` form, or those of the whole argument in canon form,
    whichever leaves the smaller ``y``; canon is exact wherever real).  Two Max terms whose
    arguments differ by such factors (``Max(0, a/|G|)`` and ``Max(0, a/h)``) become the same
    term times their factors, so a residual can cancel them."""
    def pull(m: sp.Max) -> sp.Expr:
        if len(m.args) != 2 or sp.S.Zero not in m.args:
            return m
        a = m.args[0] if m.args[1] == 0 else m.args[1]
        pos, rest = split(sp.together(a))     # factors as written first (the map's own |G|) ...
        more, rest = split(canon(sp.Mul(*rest)))
        pos += more
        if sp.count_ops(sp.Mul(*rest)):       # ... or of the whole argument in canon form
            pos2, rest2 = split(canon(a))
            pos, rest = min(((pos, rest), (pos2, rest2)), key=lambda pr: sp.count_ops(sp.Mul(*pr[1])))
        if not pos:
            return m
        return sp.Mul(*pos) * sp.Max(0, sp.expand(sp.Mul(*rest)))

    def split(a: sp.Expr) -> tuple[list[sp.Expr], list[sp.Expr]]:
        pos, rest = [], []
        for f in sp.Mul.make_args(sp.factor_terms(a)):
            (pos if nonneg_where_real(f) else rest).append(f)
        return pos, rest
    return e.replace(lambda x: isinstance(x, sp.Max), pull) if e.has(sp.Max) else e


def tan_as_ratio(e: sp.Expr, inputs: tuple = ()) -> sp.Expr:
    """``tan(a) -> sin(a)/cos(a)`` for each ``a`` free of ``inputs`` (the same value wherever
    tan is defined): a param's ``tan(th)`` beside its ``sin(th)``, ``cos(th)``, while a map's
    own ``tan(π(u - 1/2))`` keeps the form its derivative has."""
    if not e.has(sp.tan):
        return e
    ins = set(inputs)
    return e.replace(lambda x: isinstance(x, sp.tan) and not (x.free_symbols & ins),
                     lambda x: sp.sin(x.args[0]) / sp.cos(x.args[0]))


def decide_rel(rel: sp.Basic, sub: dict[sp.Symbol, sp.Expr]) -> Optional[bool]:
    """Truth value of a condition on the whole (substituted) box, or None."""
    if rel is sp.true or rel is sp.false:
        return bool(rel)
    if isinstance(rel, sp.And):
        vals = [decide_rel(a, sub) for a in rel.args]
        if any(v is False for v in vals):
            return False
        return True if all(v is True for v in vals) else None
    if isinstance(rel, sp.Or):
        vals = [decide_rel(a, sub) for a in rel.args]
        if any(v is True for v in vals):
            return True
        return False if all(v is False for v in vals) else None
    if isinstance(rel, sp.Not):
        v = decide_rel(rel.args[0], sub)
        return None if v is None else not v
    if isinstance(rel, sp.core.relational.Relational):
        d = factor_sums(sp.expand((rel.lhs - rel.rhs).xreplace(sub)))
        pos, neg, zero = proved_positive(d), proved_positive(-d), d.is_zero is True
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


def piecewise_branches(expr: sp.Expr) -> list[tuple[sp.Expr, sp.Basic]]:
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


def is_zero(e: sp.Basic) -> bool:
    """True only if ``e`` is the literal 0 or sympy proves it zero."""
    return e == 0 or (isinstance(e, sp.Expr) and e.is_zero is True)


class Undecided(Exception):
    """A Piecewise condition whose truth value on a cell is not proved."""


def resolve_piecewise(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr],
                      decide: Optional[Callable[[sp.Basic], Optional[bool]]] = None) -> sp.Expr:
    """Replace each Piecewise (innermost first) by the branch that provably applies on the
    (substituted) cell; ``decide(cond)`` -> True / False / None (undecided), by default
    ``decide_rel(cond, sub)``."""
    decide = decide or (lambda cond: decide_rel(cond, sub))

    def pick(pw: sp.Piecewise) -> sp.Expr:
        for expr, cond in pw.args:
            d = decide(cond)
            if d is True:
                return expr
            if d is None:
                raise Undecided(sstr(cond))
        raise Undecided("no branch applies")
    return e.replace(lambda x: isinstance(x, sp.Piecewise), pick)


def _trig_args(e: sp.Expr) -> sp.Expr:
    """sin(a), cos(a) with a in cancel normal form (so equal angles are equal trees)."""
    return e.replace(lambda x: isinstance(x, (sp.sin, sp.cos)), lambda x: x.func(sp.cancel(x.args[0])))


def _trig_reduce(e: sp.Expr) -> sp.Expr:
    """Expand, then sin(a)**k -> (1 - cos(a)**2)**(k//2) * sin(a)**(k%2) (k >= 2), expand."""
    e = sp.expand(e)
    e = e.replace(lambda x: x.is_Pow and isinstance(x.base, sp.sin) and x.exp.is_Integer and x.exp >= 2,
                  lambda x: (1 - sp.cos(x.base.args[0]) ** 2) ** (int(x.exp) // 2) * x.base ** (int(x.exp) % 2))
    return _drop_sign_powers(sp.expand(e))


def _powsimp_exp_is_identity(e: sp.Expr) -> bool:
    """True when ``powsimp(e, combine="exp", deep=True)`` cannot change ``e``: no exp and only
    rational exponents, whose same-base products sympy's Mul already merged (a property test,
    tests/test_symbolic.py, checks this); the test visits each distinct subtree once
    (``dag_atoms``: a let chain inlined into a Jacobian shares thousands), powsimp does not."""
    return not any(isinstance(x, sp.exp) or not x.exp.is_Rational for x in dag_atoms(e, (sp.exp, sp.Pow)))


def _exp_merge(e: sp.Expr) -> sp.Expr:
    """exp(a)*exp(b) -> exp(a + b) with the exponent in trig-reduced cancel form."""
    if _powsimp_exp_is_identity(e):
        return e
    e = sp.powsimp(e, combine="exp", deep=True)
    return e.replace(lambda x: isinstance(x, sp.exp),
                     lambda x: sp.exp(sp.cancel(_trig_reduce(x.args[0]))))


def _drop_sign_powers(e: sp.Expr) -> sp.Expr:
    """sign(a)**k -> sign(a)**(k mod 2): valid wherever a != 0 (printed as an assumption)."""
    return e.replace(lambda x: x.is_Pow and isinstance(x.base, sp.sign) and x.exp.is_Integer
                     and x.base.args[0].is_extended_real is True,
                     lambda x: x.base ** (int(x.exp) % 2))


def canon(e: sp.Expr) -> sp.Expr:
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


# ----------------------------------------------------------------------------
# strategies and the budgeted runner
# ----------------------------------------------------------------------------

# the strategies: expr -> simplified expr (all sound, none forced)
STRATEGIES: dict[str, Callable[[sp.Expr], sp.Expr]] = {
    "cancel": lambda e: sp.cancel(sp.together(e)),
    "canon": canon,
    "norm": lambda e: sp.cancel(factor_sums(e)),
    "trigsimp": lambda e: sp.cancel(sp.trigsimp(e)),
    "powsimp": lambda e: sp.cancel(sp.powdenest(sp.powsimp(e))),
    "simplify": lambda e: sp.simplify(e),
    "rewrite_exp": lambda e: sp.simplify(e.rewrite(sp.exp)),
}


def variant_sub(variant: str, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> dict:
    """The part of the interval substitution ``sub`` a variant uses: raw (none), interval
    (inputs only) or interval_all (inputs and params)."""
    if variant == "interval_all":
        return sub
    if variant == "interval":
        return {k: v for k, v in sub.items() if k in inputs}
    return {}


def apply_strategy(expr: sp.Expr, variant: str, strategy: str, sub: dict[sp.Symbol, sp.Expr],
                   inputs: tuple = ()) -> sp.Expr:
    """``STRATEGIES[strategy]`` applied to ``expr`` after the variant's substitution."""
    return STRATEGIES[strategy](_substituted(expr, variant, sub, inputs))


def _substituted(expr: sp.Expr, variant: str, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> sp.Expr:
    """``expr`` after the part of ``sub`` the variant uses (``variant_sub``; all of it for a
    non-raw variant when ``inputs`` is not given)."""
    vs = variant_sub(variant, sub, inputs) if inputs else (sub if variant != "raw" else {})
    return expr.xreplace(vs) if vs else expr


# Deterministic budget: a strategy is not started on an input larger than this many
# operations (sympy ``count_ops``), so whether it is tried does not depend on machine
# load; the wall-clock slice stays as the outer safety net.
OPS_LIMITS: dict[str, int] = {"cancel": 4000, "canon": 3000, "norm": 3000, "trigsimp": 600,
                              "powsimp": 2000, "simplify": 800, "rewrite_exp": 500}


def ops(e: Any) -> int:
    """Operation count of a sympy object (0 for anything else)."""
    return int(sp.count_ops(e)) if isinstance(e, sp.Basic) else 0


@dataclass(frozen=True)
class Gated:
    """What a size-gated job (``gated``, ``apply_strategy_gated``) returns from its child: the
    count_ops of its input, the ``OPS_LIMITS`` entry it was held to, and the job's value
    (None when the count was over the limit: the job was not started)."""

    count_ops: int
    limit: int
    value: Any = None

    @property
    def over(self) -> bool:
        return self.count_ops > self.limit


def gated(strategy: str, measured: sp.Expr, sub: dict, fn: Callable[..., Any], *args: Any) -> Gated:
    """In a strategy's child: ``fn(*args)`` unless ``measured.xreplace(sub)`` has more than
    ``OPS_LIMITS[strategy]`` operations.  Measuring there (not in the searching process) puts
    the substitution and the count under the attempt's CPU limit: on a large residual they
    alone take seconds."""
    n, limit = ops(measured.xreplace(sub) if sub else measured), OPS_LIMITS[strategy]
    return Gated(n, limit) if n > limit else Gated(n, limit, fn(*args))


def apply_strategy_gated(expr: sp.Expr, variant: str, strategy: str, sub: dict[sp.Symbol, sp.Expr],
                         inputs: tuple = ()) -> Gated:
    """``apply_strategy`` behind the size gate of ``OPS_LIMITS[strategy]`` (``gated``), the
    substitution made once; ``value`` is (result, its count_ops)."""
    e = _substituted(expr, variant, sub, inputs)
    got = gated(strategy, e, {}, STRATEGIES[strategy], e)
    return got if got.over else Gated(got.count_ops, got.limit, (got.value, ops(got.value)))


INLINE = False
"""True in the one child that replays all of a spec's certificate (``certificate.replay_all``):
each replay job then runs in that process, under the child's CPU limit, instead of a child of
its own."""


class Runner:
    """Runs named attempts under the budget and records them in ``tried``.

    Each record of an attempt that ran holds the CPU seconds it was granted (``cpu_limit_s``,
    min(cap, what the budget had left)) and says which limit ended it: ``ended_by`` is
    "size limit (count_ops N > M)" (deterministic, not started), "cpu time S s" (the
    attempt's CPU slice, load-independent), "wall clock W s (backstop of S s CPU)" (the
    safety net: a child that stopped using CPU) or absent when the attempt returned.
    """

    def __init__(self, budget: Budget) -> None:
        self.budget = budget
        self.tried: list[dict[str, Any]] = []

    def run(self, label: str, cap: float, fn: Callable[..., Any], *args: Any) -> tuple[str, Any]:
        """``run_limited(fn, *args)`` with min(cap, remaining budget) CPU seconds and the
        budget's wall backstop (``Budget.backstop``): (status, value),
        status "ok", "timeout" (either limit), "skipped" or "error".

        A size-gated job (one returning ``Gated``: ``gated``, ``apply_strategy_gated``) whose
        input's ``count_ops`` exceeds ``OPS_LIMITS`` is ("skipped", None); the count is
        recorded either way, and the value is unwrapped.
        """
        limit = self.budget.slice(cap)
        if limit < MIN_SLICE:
            self.tried.append({"strategy": label, "seconds": 0.0, "outcome": "skipped",
                               "ended_by": (f"cpu time (budget of {self.budget.total:g} s spent)"
                                            if self.budget.wall_left() > 0 else
                                            f"wall clock (outer net of the {self.budget.total:g} s CPU budget spent)")})
            return ("timeout", None)
        t0 = time.monotonic()
        if INLINE:   # inside the replay child, whose CPU and wall limits bound this call
            try:
                status, val = "ok", fn(*args)
            except Exception as exc:  # noqa: BLE001 - reported like a child's error
                status, val = "error", f"{type(exc).__name__}: {exc}"
        else:
            wall = self.budget.backstop(limit)
            status, val = run_limited(fn, *args, timeout=wall, cpu_limit=limit)
        rec: dict[str, Any] = {"strategy": label, "seconds": round(time.monotonic() - t0, 3), "outcome": status,
                               "cpu_limit_s": float(f"{limit:.4g}")}
        if status == "ok" and isinstance(val, Gated):
            rec["count_ops"] = val.count_ops
            if val.over:
                rec.update(outcome="skipped", ended_by=f"size limit (count_ops {val.count_ops} > {val.limit})")
                self.tried.append(rec)
                return ("skipped", None)
            val = val.value
        if status == "cpu":   # the CPU limit (load-independent) ended it: reported as a timeout
            status = rec["outcome"] = "timeout"
            rec["ended_by"] = f"cpu time {limit:.3g} s"
        elif status == "timeout":
            rec["ended_by"] = f"wall clock {wall:.3g} s (backstop of {limit:.3g} s CPU)"
        if status == "error":
            rec["outcome"] = "error: " + str(val)[:200]
        self.tried.append(rec)
        return status, val

    def note(self, outcome: str) -> None:
        """Replace the outcome recorded for the last attempt."""
        if self.tried:
            self.tried[-1]["outcome"] = outcome


REPLAY_METHOD = "symbolic (certificate replay)"

def replay(label: str, limit: float, job: Callable[..., tuple[Optional[str], Any]],
           *args: Any) -> tuple[Runner, Optional[str], Any]:
    """Run a certificate replay ``job`` (returning (None, payload) when every recorded step
    reproduced, else (reason, _)): in-process when :data:`INLINE` (the per-spec replay child,
    whose CPU and wall limits bound it), else in a killed child with ``limit`` CPU seconds.
    Returns (runner, reason, payload)."""
    run = Runner(Budget(limit))
    if INLINE:
        t0 = time.monotonic()
        try:
            st, val = "ok", job(*args)
        except Exception as exc:  # noqa: BLE001 - a replay that raises did not reproduce
            st, val = "error", f"{type(exc).__name__}: {exc}"
        run.tried.append({"strategy": label, "seconds": round(time.monotonic() - t0, 3), "outcome": st})
    else:
        st, val = run.run(label, limit, job, *args)
    if st != "ok":
        why, payload = (f"replay {st}: {val}" if st == "error"
                        else f"ended by: {run.tried[-1].get('ended_by', f'cpu time {limit:g} s')}"), None
    else:
        why, payload = val
    run.note("reproduced" if why is None else "failed: " + why)
    return run, why, payload


def replay_failure(check: CheckName, why: str, evidence: dict[str, Any], t0: float) -> CheckResult:
    """The UNKNOWN result of a certificate that did not replay (no search behind it)."""
    evidence["certificate"] = "failed to replay"
    return CheckResult(check=check, status=Status.UNKNOWN, method=REPLAY_METHOD,
                       message=f"certificate failed to replay: {why}", evidence=evidence,
                       seconds=time.monotonic() - t0)


def sstr(e: Any) -> str:
    """Deterministic string of a sympy object (lex order), str() of anything else."""
    return sp.sstr(e, order="lex") if isinstance(e, sp.Basic) else str(e)


def mid_params(ctx: Context) -> dict[sp.Symbol, sp.Expr]:
    """Each param at the midpoint of its range (lo + 1 for an unbounded range)."""
    out = {}
    for p in ctx.params:
        lo, hi = ctx.ranges[p]
        out[p] = (lo + hi) / 2 if hi.is_finite else lo + 1
    return out


def common_factor(T: sp.Matrix) -> sp.Expr:
    """The product of the multiplicative factors shared by every entry of T."""
    sets = []
    for t in T:
        c = {}
        for f in sp.Mul.make_args(t):
            c[f] = c.get(f, 0) + 1
        sets.append(c)
    common = {f: min(c.get(f, 0) for c in sets) for f in sets[0]}
    return sp.Mul(*[f ** k for f, k in common.items() if k and not f.is_number])


def fold_job(expr: sp.Expr) -> list[tuple[sp.Expr, sp.Basic]]:
    """Job for :meth:`Runner.run`: :func:`piecewise_branches` of ``expr``."""
    return piecewise_branches(expr)
