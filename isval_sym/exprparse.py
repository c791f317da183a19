"""Parse untrusted expression text into sympy, through a whitelist.

Spec expressions are user text, so nothing here calls ``eval``, ``sympify`` or
``parse_expr`` (all of which evaluate Python).  Instead the text is parsed with
``ast.parse`` and a walker builds sympy objects from an explicit whitelist of
node types, operators, functions and declared names.

Limits (each breach is a :class:`SpecError` naming the file and field):
``MAX_CHARS`` characters of ASCII text (checked on the raw text, before Python's
NFKC normalisation could map a fullwidth ``ｘ`` to ``x``), bracket/operator
nesting ``MAX_DEPTH``, ``MAX_NODES`` syntax nodes, literals of at most
``MAX_DIGITS`` significant digits and decimal exponents ``|k| <= MAX_DECIMAL_EXP``,
and constant exponents with ``|e| <= MAX_EXPONENT`` (so ``9**9**9**9`` is refused
before any arithmetic happens).

Constant size: every rational number the build can create has numerator and
denominator of at most ``MAX_CONST_BITS`` bits.  The only operations that
multiply sizes are checked *before* sympy builds them: ``a**e`` for a constant
``e`` (size at most ``bits(a)·|e|``) and ``exp(c)`` for a constant ``c``
(``exp(k·log(a))`` folds to ``a**k``; size at most ``|c|/ln 2`` bits).  Sums and
products at most add sizes, so they are built and then measured.  Constant
folding that yields ``zoo``, ``nan`` or an infinity (``log(0)``, ``0**-1``,
``oo - oo``) is refused; only the literal ``oo`` (and ``-oo``) may stand for an
infinite bound.

Decimal literals are read as the exact rational they write (``0.1`` is 1/10),
from the raw text, not through a float.
"""
from __future__ import annotations

import ast
import keyword
import math
import re
from fractions import Fraction
from typing import Callable, Mapping

import sympy as sp
from sympy.logic.boolalg import Boolean, BooleanAtom

from .errors import SpecError
from .names import SPEC_RESERVED

MAX_CHARS = 4000
MAX_DEPTH = 40
MAX_NODES = 2000
MAX_DIGITS = 30
MAX_EXPONENT = 64
MAX_NAME = 64
MAX_DECIMAL_EXP = 400     # 1e-400 .. 1e400: beyond float64 either way, still tiny to hold exactly
MAX_CONST_BITS = 4096     # ~1233 decimal digits: far past float64's range (2**1024), cheap to compute with

_DECIMAL = re.compile(r"(?P<int>[0-9_]*)(?:\.(?P<frac>[0-9_]*))?(?:[eE](?P<exp>[-+]?[0-9_]+))?\Z")
_UNDEFINED = (sp.zoo, sp.nan)
_INFINITE = (sp.oo, -sp.oo)

IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _where(cond: Boolean, a: sp.Expr, b: sp.Expr) -> sp.Expr:
    return sp.Piecewise((a, cond), (b, True))


def _piecewise(*args: sp.Basic) -> sp.Expr:
    """``piecewise(a1, c1, a2, c2, ..., default)``."""
    pairs = [(args[i], args[i + 1]) for i in range(0, len(args) - 1, 2)]
    return sp.Piecewise(*pairs, (args[-1], True))


# name -> (builder, allowed argument counts, which argument positions are conditions)
FUNCTIONS: dict[str, tuple[Callable[..., sp.Basic], tuple[int, ...], tuple[int, ...]]] = {
    "sin": (sp.sin, (1,), ()), "cos": (sp.cos, (1,), ()), "tan": (sp.tan, (1,), ()),
    "asin": (sp.asin, (1,), ()), "acos": (sp.acos, (1,), ()), "atan": (sp.atan, (1,), ()),
    "atan2": (sp.atan2, (2,), ()),
    "sinh": (sp.sinh, (1,), ()), "cosh": (sp.cosh, (1,), ()), "tanh": (sp.tanh, (1,), ()),
    "asinh": (sp.asinh, (1,), ()), "acosh": (sp.acosh, (1,), ()), "atanh": (sp.atanh, (1,), ()),
    "sqrt": (sp.sqrt, (1,), ()), "cbrt": (lambda a: sp.real_root(a, 3), (1,), ()),
    "exp": (sp.exp, (1,), ()), "log": (sp.log, (1,), ()),
    "Abs": (sp.Abs, (1,), ()), "abs": (sp.Abs, (1,), ()), "sign": (sp.sign, (1,), ()),
    "floor": (sp.floor, (1,), ()),
    "Min": (sp.Min, (2, 3, 4), ()), "min": (sp.Min, (2, 3, 4), ()),
    "Max": (sp.Max, (2, 3, 4), ()), "max": (sp.Max, (2, 3, 4), ()),
    "Mod": (sp.Mod, (2,), ()),
    "erf": (sp.erf, (1,), ()), "erfinv": (sp.erfinv, (1,), ()),
    "where": (_where, (3,), (0,)),
    "piecewise": (_piecewise, (3, 5, 7, 9, 11), (1, 3, 5, 7, 9)),
}

CONSTANTS: dict[str, sp.Basic] = {"pi": sp.pi, "E": sp.E, "oo": sp.oo}

# names no spec may declare: target-language keywords, module names (names.py), and the
# expression language's own functions and constants
RESERVED = SPEC_RESERVED | frozenset(FUNCTIONS) | frozenset(CONSTANTS)

_COMPARE = {ast.Lt: sp.Lt, ast.LtE: sp.Le, ast.Gt: sp.Gt, ast.GtE: sp.Ge}


def check_name(name: object, file: str, field: str) -> str:
    """Validate a user-declared symbol name (it flows into generated C)."""
    if not isinstance(name, str) or not IDENT.match(name) or len(name) > MAX_NAME:
        raise SpecError(file, field, f"{name!r} is not a valid name (letters, digits, _; "
                        f"starts with a letter; at most {MAX_NAME} characters)")
    if name in RESERVED or keyword.iskeyword(name):
        raise SpecError(file, field, f"{name!r} is reserved (a function, constant, module name, or C/C++/Python keyword)")
    return name


def _nesting(text: str) -> int:
    """Bracket depth of ``text``, computed without recursion."""
    depth = best = 0
    for ch in text:
        if ch in "([{":
            depth += 1
            best = max(best, depth)
        elif ch in ")]}":
            depth -= 1
    return best


def _tree_shape(tree: ast.AST) -> tuple[int, int]:
    """(node count, depth) of an AST, iteratively (deep trees must not recurse)."""
    count, deepest = 0, 0
    stack = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        count += 1
        deepest = max(deepest, d)
        if count > MAX_NODES or deepest > MAX_DEPTH + 2:
            break
        stack.extend((child, d + 1) for child in ast.iter_child_nodes(node))
    return count, deepest


def _decimal(text: str) -> Fraction | None:
    """The exact value of the decimal literal ``text`` (``1.5e-3``, ``.5``, ``2.``), or None if too big.

    Sizes are checked on the digits and the exponent before any number is built.
    """
    m = _DECIMAL.match(text)
    if m is None or not (m.group("int") or m.group("frac")):
        raise ValueError(text)
    digits = ((m.group("int") or "") + (m.group("frac") or "")).replace("_", "").lstrip("0")
    exp = (m.group("exp") or "0").replace("_", "")
    if len(digits) > MAX_DIGITS or len(exp.lstrip("+-")) > 6 or abs(int(exp)) > MAX_DECIMAL_EXP:
        return None
    return Fraction(text.replace("_", ""))


class _Builder:
    """Build sympy objects from a size-checked AST; every other node is refused."""

    def __init__(self, names: Mapping[str, sp.Basic], file: str, field: str, source: str) -> None:
        self.names = names
        self.file = file
        self.field = field
        self.source = source
        self.memo: dict[sp.Basic, tuple[int, bool, bool]] = {}

    def fail(self, msg: str) -> SpecError:
        return SpecError(self.file, self.field, msg)

    def number(self, node: ast.AST) -> sp.Expr:
        value = node.value  # type: ignore[attr-defined]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"literal {value!r} is not a number")
        if isinstance(value, int):
            if abs(value) >= 10 ** MAX_DIGITS:
                raise self.fail(f"integer literal longer than {MAX_DIGITS} digits")
            return sp.Integer(value)
        text = ast.get_source_segment(self.source, node) or repr(value)
        try:
            exact = _decimal(text)
        except ValueError:
            raise self.fail(f"malformed decimal literal {text[:40]!r}") from None
        if exact is None:
            raise self.fail(f"decimal literal {text[:40]!r} has more than {MAX_DIGITS} significant digits "
                            f"or an exponent beyond 1e±{MAX_DECIMAL_EXP}")
        return sp.Rational(exact.numerator, exact.denominator)  # the decimal the user wrote, exactly

    def measure(self, value: sp.Basic) -> tuple[int, bool, bool]:
        """(bits of the largest rational in ``value``, has zoo/nan, has ±oo), memoised per subtree."""
        got = self.memo.get(value)
        if got is None:
            if isinstance(value, sp.Rational):
                got = (int(value.p).bit_length() + int(value.q).bit_length(), False, False)
            elif value in _UNDEFINED or value in _INFINITE:
                got = (0, value in _UNDEFINED, value in _INFINITE)
            else:
                parts = [self.measure(a) for a in value.args]
                got = (max((p[0] for p in parts), default=0), any(p[1] for p in parts), any(p[2] for p in parts))
            self.memo[value] = got
        return got

    def bits(self, value: sp.Basic) -> int:
        return self.measure(value)[0]

    def folding_bits(self, base: sp.Expr) -> int:
        """Bits of the part of ``base`` that a constant power multiplies out ((2*x)**64 = 2**64*x**64)."""
        if base.is_number:
            return self.bits(base)
        if isinstance(base, sp.Mul):
            return sum(self.bits(a) for a in base.args if a.is_number)
        return 0

    def checked(self, out: sp.Basic) -> sp.Basic:
        """Refuse a folded constant that is undefined, infinite or larger than MAX_CONST_BITS."""
        if isinstance(out, sp.Expr):
            bits, undefined, infinite = self.measure(out)
            if undefined:
                raise self.fail("the expression has no defined value (e.g. log(0), 0**-1 or oo - oo)")
            if infinite:
                raise self.fail("an infinite value (oo is allowed only as a box bound on its own)")
            if bits > MAX_CONST_BITS:
                raise self.fail(f"a constant larger than {MAX_CONST_BITS} bits")
        return out

    def real_constant(self, out: sp.Basic) -> sp.Basic:
        """Refuse a constant that is not real (asin(2), log(-1), sqrt(-1)): every value is real."""
        if isinstance(out, sp.Expr) and not out.free_symbols and out.is_extended_real is False:
            raise self.fail(f"{sp.sstr(out)[:40]} is not a finite real number")
        return out

    def expr(self, node: ast.AST) -> sp.Expr:
        out = self.build(node)
        if isinstance(out, (Boolean, BooleanAtom)) and not isinstance(out, sp.Expr):
            raise self.fail("a condition is used where a number is expected")
        return out

    def cond(self, node: ast.AST) -> sp.Basic:
        out = self.build(node)
        if not isinstance(out, (Boolean, BooleanAtom)) or isinstance(out, sp.Expr):
            raise self.fail("a number is used where a condition (comparison) is expected")
        return out

    def magnitude(self, value: sp.Expr) -> float:
        """|value| for a constant, evaluated at 30 digits (inf when it has no finite value)."""
        try:
            z = complex(sp.N(value, 30))
        except (TypeError, ValueError, OverflowError, ZeroDivisionError):
            return math.inf
        return abs(z) if z == z else math.inf

    def power(self, base: sp.Expr, exp: sp.Expr) -> sp.Expr:
        if base == sp.E:
            return self.exponential(exp)
        if exp.is_number:
            e = self.magnitude(exp) if exp.is_finite is not False else math.inf
            if e > MAX_EXPONENT:
                raise self.fail(f"constant exponent {sp.sstr(exp)[:40]} exceeds |e| <= {MAX_EXPONENT}")
            if self.folding_bits(base) * max(1.0, e) > MAX_CONST_BITS:
                raise self.fail(f"constant power (a {self.folding_bits(base)}-bit number)**{sp.sstr(exp)[:16]} "
                                f"would exceed {MAX_CONST_BITS} bits")
        return sp.Pow(base, exp)

    def exponential(self, arg: sp.Expr) -> sp.Expr:
        """``exp(arg)``.  A constant term ``k*log(a)`` of ``arg`` folds to ``a**k`` (also beside symbolic
        terms: exp(x + k*log(a)) = a**k*exp(x)), so the constant terms ``c*rest`` are bounded by
        ``sum |c|·bits(rest)`` first (this also refuses exp(±3000))."""
        est = sp.Integer(0)
        for term in sp.Add.make_args(arg):
            if term.is_number:
                c, rest = term.as_coeff_Mul()
                est += abs(c) * max(1, self.bits(rest)) if c.is_Rational else self.bits(term)
        if est > MAX_CONST_BITS:
            raise self.fail(f"exp() of this constant would exceed {MAX_CONST_BITS} bits "
                            "(exp(k*log(a)) folds to a**k)")
        return sp.exp(arg)

    def build(self, node: ast.AST) -> sp.Basic:  # noqa: C901 - a flat dispatch on node type
        if isinstance(node, ast.Expression):
            return self.build(node.body)
        if isinstance(node, ast.Constant):
            return self.number(node)
        if isinstance(node, ast.Name):
            if node.id in self.names:
                return self.names[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in FUNCTIONS:
                raise self.fail(f"function {node.id!r} used without arguments")
            raise self.fail(f"unknown name {node.id!r}")
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.expr(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self.expr(node.operand)
            if isinstance(node.op, (ast.Not, ast.Invert)):
                return sp.Not(self.cond(node.operand))
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, (ast.BitAnd, ast.BitOr)):
                a, b = self.cond(node.left), self.cond(node.right)
                return sp.And(a, b) if isinstance(node.op, ast.BitAnd) else sp.Or(a, b)
            a, b = self.expr(node.left), self.expr(node.right)
            if isinstance(node.op, ast.Add):
                return self.checked(a + b)
            if isinstance(node.op, ast.Sub):
                return self.checked(a - b)
            if isinstance(node.op, ast.Mult):
                return self.checked(a * b)
            if isinstance(node.op, ast.Div):
                if b == 0:
                    raise self.fail("division by zero")
                return self.checked(a / b)
            if isinstance(node.op, ast.Pow):
                return self.checked(self.power(a, b))
        if isinstance(node, ast.BoolOp):
            parts = [self.cond(v) for v in node.values]
            return sp.And(*parts) if isinstance(node.op, ast.And) else sp.Or(*parts)
        if isinstance(node, ast.Compare):
            terms = [self.expr(node.left)] + [self.expr(c) for c in node.comparators]
            rels = []
            for op, a, b in zip(node.ops, terms, terms[1:]):
                if type(op) not in _COMPARE:
                    raise self.fail(f"comparison {type(op).__name__} is not allowed (use < <= > >=)")
                try:
                    rels.append(_COMPARE[type(op)](a, b))
                except TypeError:
                    raise self.fail(f"cannot compare {sp.sstr(a)[:30]} with {sp.sstr(b)[:30]} "
                                    "(a comparison needs real values)") from None
            return sp.And(*rels)
        if isinstance(node, ast.IfExp):
            return sp.Piecewise((self.expr(node.body), self.cond(node.test)),
                                (self.expr(node.orelse), True))
        if isinstance(node, ast.Call):
            return self.call(node)
        if isinstance(node, ast.Attribute):
            raise self.fail("attribute access is not allowed")
        if isinstance(node, ast.Subscript):
            raise self.fail("subscripts are not allowed")
        raise self.fail(f"{type(node).__name__} is not allowed in an expression")

    def call(self, node: ast.Call) -> sp.Basic:
        if not isinstance(node.func, ast.Name):
            raise self.fail("only calls of whitelisted functions by name are allowed")
        name = node.func.id
        if name not in FUNCTIONS:
            raise self.fail(f"unknown function {name!r}")
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(f"{name}() takes positional arguments only")
        fn, counts, cond_pos = FUNCTIONS[name]
        if len(node.args) not in counts:
            raise self.fail(f"{name}() takes {' or '.join(map(str, counts))} arguments, "
                            f"got {len(node.args)}")
        args = [self.cond(a) if i in cond_pos else self.expr(a) for i, a in enumerate(node.args)]
        if name == "exp":
            fn = self.exponential
        try:
            return self.checked(fn(*args))
        except (TypeError, ValueError, ZeroDivisionError, ArithmeticError) as err:
            raise self.fail(f"{name}(): {err}") from None


def parse_expression(text: object, names: Mapping[str, sp.Basic], *, file: str, field: str,
                     condition: bool = False, allow_inf: bool = False) -> sp.Basic:
    """Parse ``text`` into a sympy expression (or a condition if ``condition``).

    ``names`` maps every name the expression may use to its sympy object; any
    other name is an error.  Python ints and floats are accepted as literals;
    ``allow_inf`` admits a result that is exactly ``oo`` or ``-oo`` (a bound).
    """
    if isinstance(text, bool) or text is None:
        raise SpecError(file, field, "expected an expression")
    if isinstance(text, int) and abs(text) >= 10 ** MAX_DIGITS:
        raise SpecError(file, field, f"integer literal longer than {MAX_DIGITS} digits")
    if isinstance(text, (int, float)):
        text = repr(text)
    if not isinstance(text, str):
        raise SpecError(file, field, f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_CHARS:
        raise SpecError(file, field, f"expression longer than {MAX_CHARS} characters")
    if not text.isascii():
        col, ch = next((k, c) for k, c in enumerate(text) if not c.isascii())
        raise SpecError(file, field, f"non-ASCII character U+{ord(ch):04X} at column {col + 1} "
                        "(expressions are ASCII only)")
    if not text.strip():
        raise SpecError(file, field, "empty expression")
    if _nesting(text) > MAX_DEPTH:
        raise SpecError(file, field, f"expression nested deeper than {MAX_DEPTH} levels")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise SpecError(file, field, f"syntax error at column {err.offset}: {err.msg}") from None
    except (RecursionError, MemoryError, ValueError):
        raise SpecError(file, field, f"expression nested deeper than {MAX_DEPTH} levels") from None
    count, depth = _tree_shape(tree)
    if count > MAX_NODES:
        raise SpecError(file, field, f"expression larger than {MAX_NODES} syntax nodes")
    if depth > MAX_DEPTH + 2:
        raise SpecError(file, field, f"expression nested deeper than {MAX_DEPTH} levels")
    builder = _Builder(names, file, field, text.strip())
    try:
        out = builder.cond(tree.body) if condition else builder.expr(tree.body)
    except RecursionError:
        raise SpecError(file, field, "expression too deep to build") from None
    except SpecError:
        raise
    except Exception as err:  # noqa: BLE001 - sympy refusing a combination is still bad input
        raise SpecError(file, field, f"the expression cannot be built ({type(err).__name__}: {err})") from None
    if not condition and not (allow_inf and out in _INFINITE):
        builder.real_constant(builder.checked(out))
    return out
