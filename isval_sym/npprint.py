"""Print sympy expressions as vectorised NumPy code (module name ``numpy``).

Subclasses sympy's ``NumPyPrinter`` for the elementwise functions and Python
operator precedence, and fixes what matters for generated modules:

- numbers: floats with 17 significant digits, rationals as ``p/q`` (true division,
  parenthesised by context), ``pi``/``E`` as ``numpy.pi``/``numpy.e``;
- ``Piecewise`` -> nested ``numpy.where`` (NaN where no branch applies);
  relations as plain ``(a < b)``; ``And``/``Or``/``Not`` -> ``numpy.logical_*``;
- ``Min``/``Max`` -> nested ``numpy.minimum``/``numpy.maximum`` (elementwise, unlike
  ``amin``); ``Mod`` -> ``numpy.mod`` (sign of the divisor, as sympy);
  ``Heaviside(x, h0)`` -> ``numpy.heaviside``;
- ``erf``/``erfinv`` -> the module's own ``_erf``/``_erfinv`` (the generated module
  imports numpy only).

Symbols print through the ``names`` map; an unknown symbol is an error.
"""
from __future__ import annotations

from typing import Mapping

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .cprint import NamedSymbols, Unprintable


def py_float(value: float) -> str:
    """A Python float literal with 17 significant digits."""
    text = format(float(value), ".17g")
    if text in ("inf", "-inf", "nan"):
        raise Unprintable(f"non-finite literal {value!r}")
    if "." not in text and "e" not in text:
        text += ".0"
    return text


class NumpyPrinter(NamedSymbols, NumPyPrinter):
    """Vectorised NumPy printer; ``names`` maps each free symbol to its Python name."""

    def __init__(self, names: Mapping[sp.Symbol, str]) -> None:
        super().__init__({"fully_qualified_modules": True, "strict": True})
        self.names = dict(names)
        self.helpers_used: set[str] = set()

    def _print_Integer(self, expr: sp.Integer) -> str:
        return str(int(expr))

    def _print_Rational(self, expr: sp.Rational) -> str:
        return f"{int(expr.p)}/{int(expr.q)}"

    def _print_Float(self, expr: sp.Float) -> str:
        return py_float(float(expr))

    def _print_Pi(self, expr: sp.Basic) -> str:
        return "numpy.pi"

    def _print_Exp1(self, expr: sp.Basic) -> str:
        return "numpy.e"

    def _print_NumberSymbol(self, expr: sp.Basic) -> str:
        return py_float(float(expr))

    def _print_Infinity(self, expr: sp.Basic) -> str:
        return "numpy.inf"

    def _print_NegativeInfinity(self, expr: sp.Basic) -> str:
        return "(-numpy.inf)"

    def _print_NaN(self, expr: sp.Basic) -> str:
        return "numpy.nan"

    def _print_BooleanTrue(self, expr: sp.Basic) -> str:
        return "True"

    def _print_BooleanFalse(self, expr: sp.Basic) -> str:
        return "False"

    def _print_Abs(self, expr: sp.Basic) -> str:
        return f"numpy.abs({self._print(expr.args[0])})"

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, e = expr.base, expr.exp
        if base == sp.E:
            return f"numpy.exp({self._print(e)})"
        b = self.parenthesize(base, 1000, strict=True) if not (base.is_Symbol or base.is_Function) \
            else self._print(base)
        if e == sp.S.Half:
            return f"numpy.sqrt({self._print(base)})"
        if e == -sp.S.Half:
            return f"(1/numpy.sqrt({self._print(base)}))"
        if e == sp.Rational(1, 3):
            return f"numpy.cbrt({self._print(base)})"
        if e == -1:
            return f"(1/{b})"
        if e.is_Integer:
            return f"{b}**{int(e)}" if e > 0 else f"{b}**({int(e)})"
        if e.is_Rational:
            return f"{b}**({int(e.p)}/{int(e.q)})"
        return f"{b}**({self._print(e)})"

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        pieces = list(expr.args)
        out = self._print(pieces.pop().expr) if pieces[-1].cond == sp.true else "numpy.nan"
        for e, c in reversed(pieces):
            out = f"numpy.where({self._print(c)}, {self._print(e)}, {out})"
        return out

    def _print_Relational(self, expr: sp.Basic) -> str:
        op = expr.rel_op
        if op not in ("<", "<=", ">", ">=", "==", "!="):
            raise Unprintable(f"relation {op}")
        return f"({self._print(expr.lhs)} {op} {self._print(expr.rhs)})"

    def _logic(self, fn: str, args: tuple[sp.Basic, ...]) -> str:
        out = self._print(args[-1])
        for a in reversed(args[:-1]):
            out = f"numpy.{fn}({self._print(a)}, {out})"
        return out

    def _print_And(self, expr: sp.Basic) -> str:
        return self._logic("logical_and", expr.args)

    def _print_Or(self, expr: sp.Basic) -> str:
        return self._logic("logical_or", expr.args)

    def _print_Not(self, expr: sp.Basic) -> str:
        return f"numpy.logical_not({self._print(expr.args[0])})"

    def _print_Min(self, expr: sp.Basic) -> str:
        return self._logic("minimum", expr.args)

    def _print_Max(self, expr: sp.Basic) -> str:
        return self._logic("maximum", expr.args)

    def _print_Mod(self, expr: sp.Basic) -> str:
        return f"numpy.mod({self._print(expr.args[0])}, {self._print(expr.args[1])})"

    def _print_Heaviside(self, expr: sp.Basic) -> str:
        h0 = expr.args[1] if len(expr.args) > 1 else sp.S.Half
        return f"numpy.heaviside({self._print(expr.args[0])}, {self._print(h0)})"

    def _print_erf(self, expr: sp.Basic) -> str:
        self.helpers_used.add("erf")
        return f"_erf({self._print(expr.args[0])})"

    def _print_erfinv(self, expr: sp.Basic) -> str:
        self.helpers_used.update(("erf", "erfinv"))
        return f"_erfinv({self._print(expr.args[0])})"

    def _print_not_supported(self, expr: object) -> str:
        raise Unprintable(f"no NumPy translation for {type(expr).__name__}")

    def doprint(self, expr: sp.Basic, assign_to: object = None) -> str:  # type: ignore[override]
        """Print one expression."""
        return self._print(expr)
