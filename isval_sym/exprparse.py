"""Parse untrusted expression text into sympy, through a whitelist.

Spec expressions are user text, so nothing here calls ``eval``, ``sympify`` or
``parse_expr`` (all of which evaluate Python).  Instead the text is parsed with
``ast.parse`` and a walker builds sympy objects from an explicit whitelist of
node types, operators, functions and declared names.

Limits (each breach is a :class:`SpecError` naming the file and field):
``MAX_CHARS`` characters, bracket/operator nesting ``MAX_DEPTH``, ``MAX_NODES``
syntax nodes, integer literals of at most ``MAX_DIGITS`` digits, and constant
exponents with ``|e| <= MAX_EXPONENT`` (so ``9**9**9**9`` is refused before any
arithmetic happens).
"""
from __future__ import annotations

import ast
import keyword
import re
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


class _Builder:
    """Build sympy objects from a size-checked AST; every other node is refused."""

    def __init__(self, names: Mapping[str, sp.Basic], file: str, field: str) -> None:
        self.names = names
        self.file = file
        self.field = field

    def fail(self, msg: str) -> SpecError:
        return SpecError(self.file, self.field, msg)

    def number(self, node: ast.AST) -> sp.Expr:
        value = node.value  # type: ignore[attr-defined]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"literal {value!r} is not a number")
        if isinstance(value, int):
            if len(str(abs(value))) > MAX_DIGITS:
                raise self.fail(f"integer literal longer than {MAX_DIGITS} digits")
            return sp.Integer(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise self.fail("non-finite literal")
        return sp.Rational(repr(value))  # the decimal the user wrote, exactly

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

    def power(self, base: sp.Expr, exp: sp.Expr) -> sp.Expr:
        if exp.is_number:
            e = complex(sp.N(exp, 30)) if exp.is_finite is not False else None
            if e is None or abs(e) > MAX_EXPONENT:
                raise self.fail(f"constant exponent {sp.sstr(exp)[:40]} exceeds |e| <= {MAX_EXPONENT}")
        return sp.Pow(base, exp)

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
                return a + b
            if isinstance(node.op, ast.Sub):
                return a - b
            if isinstance(node.op, ast.Mult):
                return a * b
            if isinstance(node.op, ast.Div):
                if b == 0:
                    raise self.fail("division by zero")
                return a / b
            if isinstance(node.op, ast.Pow):
                return self.power(a, b)
        if isinstance(node, ast.BoolOp):
            parts = [self.cond(v) for v in node.values]
            return sp.And(*parts) if isinstance(node.op, ast.And) else sp.Or(*parts)
        if isinstance(node, ast.Compare):
            terms = [self.expr(node.left)] + [self.expr(c) for c in node.comparators]
            rels = []
            for op, a, b in zip(node.ops, terms, terms[1:]):
                if type(op) not in _COMPARE:
                    raise self.fail(f"comparison {type(op).__name__} is not allowed (use < <= > >=)")
                rels.append(_COMPARE[type(op)](a, b))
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
        try:
            return fn(*args)
        except (TypeError, ValueError, ZeroDivisionError) as err:
            raise self.fail(f"{name}(): {err}") from None


def parse_expression(text: object, names: Mapping[str, sp.Basic], *, file: str, field: str,
                     condition: bool = False) -> sp.Basic:
    """Parse ``text`` into a sympy expression (or a condition if ``condition``).

    ``names`` maps every name the expression may use to its sympy object; any
    other name is an error.  YAML numbers (int/float) are accepted as literals.
    """
    if isinstance(text, bool) or text is None:
        raise SpecError(file, field, "expected an expression")
    if isinstance(text, (int, float)):
        text = repr(text)
    if not isinstance(text, str):
        raise SpecError(file, field, f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_CHARS:
        raise SpecError(file, field, f"expression longer than {MAX_CHARS} characters")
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
    builder = _Builder(names, file, field)
    try:
        return builder.cond(tree.body) if condition else builder.expr(tree.body)
    except RecursionError:
        raise SpecError(file, field, "expression too deep to build") from None
