"""Print sympy expressions as C99 for one floating type (``double`` or ``float``).

Follows sympy's ``C99CodePrinter`` (which it subclasses for Add/Mul precedence
handling) but fixes what matters for reference code; everything that differs between
``double`` and ``float`` (suffixes, digits, exactness, constants) is a row of ``CTYPES``:

- literals: ``double`` numbers with 17 significant digits; ``float`` numbers with
  9 significant digits and an ``f`` suffix, so float code never promotes to double
  (``-Wdouble-promotion`` clean); rationals as ``p.0/q.0 (parenthesised by context)``; ``pi`` and ``E`` as
  the macros ``ISVAL_PI``/``ISVAL_E`` (``..._F`` for float), defined by the header
  (``M_PI`` is not C99 and is a double);
- powers: ``x**k`` for integer ``|k| <= pow_limit`` by repeated multiplication,
  ``x**(1/2)`` -> ``sqrt``, ``x**(k/2)`` -> products of ``sqrt``, ``x**(1/3)`` ->
  ``cbrt``, ``pow`` otherwise;
- functions: the ``f``-suffixed libm names in float code; ``Abs`` -> ``fabs``,
  ``Min``/``Max`` -> nested ``fmin``/``fmax``, ``sign``/``Heaviside`` -> ternaries,
  ``Mod`` -> ``isval_mod`` (fmod with the sympy/Python sign convention: the result
  has the sign of the divisor), ``erfinv`` -> ``isval_erfinv``; ``Piecewise`` ->
  nested ternaries (NaN where no branch applies, as sympy leaves it undefined).

Anything else raises :class:`Unprintable`, which ``codegen`` turns into a SpecError.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal, Mapping

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

Precision = Literal["double", "float"]

# sympy function class name -> libm base name (float code appends "f").
LIBM = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos",
    "atan": "atan", "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh",
    "asinh": "asinh", "acosh": "acosh", "atanh": "atanh", "exp": "exp", "log": "log",
    "floor": "floor", "ceiling": "ceil", "erf": "erf", "erfc": "erfc", "Abs": "fabs",
}



@dataclass(frozen=True)
class CType:
    """How one C floating type spells its literals, constants and libm calls (the role of
    sympy's ``type_func_suffixes``/``type_literal_suffixes``/``type_math_macro_suffixes``)."""

    name: str                         # the C type
    func_suffix: str                  # libm and helper names: sin -> sin<suffix>
    literal_suffix: str               # 1.0 -> 1.0<suffix>
    macro_suffix: str                 # ISVAL_PI -> ISVAL_PI<suffix>
    digits: int                       # significant digits that round-trip a value
    mantissa: int                     # p/q is exact while max(|p|, q) <= 2**mantissa
    huge: str                         # +infinity
    nan: str                          # a NaN of this type
    store: Callable[[float], float]   # a double rounded to this type


#: The C floating types the printer knows; a row here is all a new precision needs.
CTYPES: dict[str, CType] = {
    "double": CType("double", "", "", "", 17, 53, "HUGE_VAL", "((double)NAN)", float),
    "float": CType("float", "f", "f", "_F", 9, 24, "HUGE_VALF", "NAN",
                   lambda v: float(np.float32(v))),
}


class Unprintable(ValueError):
    """An expression node the C (or NumPy) printer cannot express."""


class NamedSymbols:
    """Printer mixin: every free symbol prints as its generated name (``self.names``), never
    as the user's own; a symbol without one cannot be printed."""

    names: dict[sp.Symbol, str]

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr not in self.names:
            raise Unprintable(f"unknown symbol {expr}")
        return self.names[expr]

    _print_Dummy = _print_Symbol


def float_literal(value: float, precision: Precision) -> str:
    """A C literal for ``value``: rounded to the type, with its round-trip digits and
    literal suffix (``CTYPES``: 17 digits for double, 9 and ``f`` for float)."""
    ct = CTYPES[precision]
    text = format(ct.store(float(value)), f".{ct.digits}g")
    if text in ("inf", "-inf", "nan"):
        raise Unprintable(f"non-finite literal {value!r}")
    if "." not in text and "e" not in text:
        text += ".0"
    elif "e" in text and "." not in text.split("e")[0]:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text + ct.literal_suffix


class CPrinter(NamedSymbols, C99CodePrinter):
    """C99 printer for one precision; ``names`` maps each free symbol to its C name."""

    def __init__(self, precision: Precision, names: Mapping[sp.Symbol, str],
                 pow_limit: int = 8) -> None:
        super().__init__({"contract": False, "math_macros": {}})
        self.precision = precision
        self.ctype = CTYPES[precision]
        self.names = dict(names)
        self.pow_limit = pow_limit
        self.helpers_used: set[str] = set()
        self.sfx = self.ctype.func_suffix
        self.lit_sfx = self.ctype.literal_suffix

    # -- atoms ---------------------------------------------------------
    def _lit(self, value: float) -> str:
        return float_literal(value, self.precision)

    def _print_Integer(self, expr: sp.Integer) -> str:
        if abs(int(expr)) > 2 ** 53:
            raise Unprintable(f"integer {expr} is not exactly representable")
        return f"{int(expr)}.0{self.lit_sfx}"

    def _print_Rational(self, expr: sp.Rational) -> str:
        p, q = int(expr.p), int(expr.q)
        if max(abs(p), q) > 2 ** self.ctype.mantissa:
            return self._lit(float(expr))
        return f"{p}.0{self.lit_sfx}/{q}.0{self.lit_sfx}"

    def _print_Float(self, expr: sp.Float) -> str:
        return self._lit(float(expr))

    def _print_Pi(self, expr: sp.Basic) -> str:
        return "ISVAL_PI" + self.ctype.macro_suffix

    def _print_Exp1(self, expr: sp.Basic) -> str:
        return "ISVAL_E" + self.ctype.macro_suffix

    def _print_NumberSymbol(self, expr: sp.Basic) -> str:
        return self._lit(float(expr))

    def _print_Infinity(self, expr: sp.Basic) -> str:
        return self.ctype.huge

    def _print_NegativeInfinity(self, expr: sp.Basic) -> str:
        return f"(-{self.ctype.huge})"

    def _print_NaN(self, expr: sp.Basic) -> str:
        return self.ctype.nan

    def _print_BooleanTrue(self, expr: sp.Basic) -> str:
        return "1"

    def _print_BooleanFalse(self, expr: sp.Basic) -> str:
        return "0"

    # -- arithmetic ----------------------------------------------------
    def _print_Pow(self, expr: sp.Pow) -> str:
        base, e = expr.base, expr.exp
        if base == sp.E:
            return f"exp{self.sfx}({self._print(e)})"
        if e.is_Integer or e.is_Rational and e.q == 2:
            k = abs(int(e.p))
            whole, half = (k, False) if e.is_Integer else (k // 2, True)
            if whole + half <= self.pow_limit:
                unit = self.parenthesize(base, precedence(sp.Mul(2, 3, evaluate=False)), strict=True)
                factors = [unit] * whole + ([f"sqrt{self.sfx}({self._print(base)})"] if half else [])
                if not factors:
                    return self._print(sp.S.One)
                body = factors[0] if len(factors) == 1 else "(" + "*".join(factors) + ")"
                return body if e > 0 else f"({self._print(sp.S.One)}/{body})"
        if e == sp.Rational(1, 3):
            return f"cbrt{self.sfx}({self._print(base)})"
        return f"pow{self.sfx}({self._print(base)}, {self._print(e)})"

    # -- functions -----------------------------------------------------
    def _print_Function(self, expr: sp.Function) -> str:
        name = type(expr).__name__
        if name in LIBM:
            args = ", ".join(self._print(a) for a in expr.args)
            return f"{LIBM[name]}{self.sfx}({args})"
        raise Unprintable(f"no C translation for {name}(...)")

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"fabs{self.sfx}({self._print(expr.args[0])})"


    def _print_minmax(self, expr: sp.Basic, fn: str) -> str:
        args = [self._print(a) for a in expr.args]
        out = args[-1]
        for a in reversed(args[:-1]):
            out = f"{fn}{self.sfx}({a}, {out})"
        return out

    def _print_Min(self, expr: sp.Min) -> str:
        return self._print_minmax(expr, "fmin")

    def _print_Max(self, expr: sp.Max) -> str:
        return self._print_minmax(expr, "fmax")

    def _print_sign(self, expr: sp.sign) -> str:
        arg = expr.args[0]
        a = self._print(arg) if arg.is_Atom else f"({self._print(arg)})"
        z, one = self._print(sp.S.Zero), self._print(sp.S.One)
        return f"({a} > {z} ? {one} : ({a} < {z} ? -{one} : {z}))"

    def _print_Heaviside(self, expr: sp.Heaviside) -> str:
        arg = expr.args[0]
        h0 = expr.args[1] if len(expr.args) > 1 else sp.S.Half
        a = self._print(arg) if arg.is_Atom else f"({self._print(arg)})"
        z, one = self._print(sp.S.Zero), self._print(sp.S.One)
        return f"({a} > {z} ? {one} : ({a} < {z} ? {z} : {self._print(h0)}))"

    def _print_Mod(self, expr: sp.Mod) -> str:
        self.helpers_used.add("isval_mod")
        a, b = (self._print(x) for x in expr.args)
        return f"isval_mod{self.sfx}({a}, {b})"

    def _print_erfinv(self, expr: sp.Function) -> str:
        self.helpers_used.add("isval_erfinv")
        return f"isval_erfinv{self.sfx}({self._print(expr.args[0])})"

    # -- logic ---------------------------------------------------------
    def _print_Relational(self, expr: sp.core.relational.Relational) -> str:
        op = expr.rel_op
        if op not in ("<", "<=", ">", ">=", "==", "!="):
            raise Unprintable(f"relation {op}")
        return f"({self._print(expr.lhs)} {op} {self._print(expr.rhs)})"

    def _print_And(self, expr: sp.And) -> str:
        return "(" + " && ".join(self._print(a) for a in expr.args) + ")"

    def _print_Or(self, expr: sp.Or) -> str:
        return "(" + " || ".join(self._print(a) for a in expr.args) + ")"

    def _print_Not(self, expr: sp.Not) -> str:
        return f"(!{self._print(expr.args[0])})"

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        pieces = list(expr.args)
        if pieces[-1].cond == sp.true:
            out = self._print(pieces.pop().expr)
        else:
            out = self._print(sp.nan)
        for e, c in reversed(pieces):
            out = f"({self._print(c)} ? {self._print(e)} : {out})"
        return out

    def _print_ITE(self, expr: sp.Basic) -> str:
        c, a, b = expr.args
        return f"({self._print(c)} ? {self._print(a)} : {self._print(b)})"

    # -- everything else is an error -----------------------------------
    def emptyPrinter(self, expr: object) -> str:  # noqa: N802 (sympy's name)
        raise Unprintable(f"no C translation for {type(expr).__name__}")

    def _print_not_supported(self, expr: object) -> str:
        raise Unprintable(f"no C translation for {type(expr).__name__}")

    def _print_ImaginaryUnit(self, expr: sp.Basic) -> str:
        raise Unprintable("the imaginary unit I")

    def _print_ComplexInfinity(self, expr: sp.Basic) -> str:
        raise Unprintable("complex infinity (zoo), e.g. a division by zero")

    def _print_Derivative(self, expr: sp.Basic) -> str:
        raise Unprintable(f"unevaluated derivative {expr}")

    def _print_DiracDelta(self, expr: sp.Basic) -> str:
        raise Unprintable(f"distribution {expr}")

    def doprint(self, expr: sp.Basic, assign_to: object = None) -> str:  # type: ignore[override]
        """Print one expression (no statement, no ``;``)."""
        return self._print(expr)


for _name in LIBM:
    # C99CodePrinter installs _print_<func> for libm names; route them through ours.
    setattr(CPrinter, f"_print_{_name}", CPrinter._print_Function)
for _name in ("Sqrt", "Cbrt", "exp2", "expm1", "log10", "log2", "log1p", "hypot", "fma",
              "loggamma", "gamma", "Max", "Min", "sign", "Mod", "Abs"):
    if not hasattr(CPrinter, f"_print_{_name}") or _name in ("Sqrt", "Cbrt", "exp2", "expm1",
                                                          "log10", "log2", "log1p", "hypot",
                                                          "fma", "loggamma", "gamma"):
        setattr(CPrinter, f"_print_{_name}", CPrinter._print_not_supported)
