"""Symbolic derivation of the change-of-variables quantities, without simplifying.

For ``x = T(u)`` with ``J = dT/du`` (m x n):

- ``gram_det = det(JᵀJ)`` (equal to ``det(J)**2`` when m == n), expanded
  explicitly for n <= 3 (sympy's ``Matrix.det()`` may try to simplify a Gram
  matrix for minutes);
- ``abs_det = |det J|`` when m == n, else ``sqrt(gram_det)``;
- ``weight = w(T(u))``, the measure density (1 unless ``measure: {density: w}``);
- ``ratio = abs_det * weight * pdf(T(u)) / p_in(u)``, which must equal 1;
- ``residual = abs_det * weight * pdf(T(u)) - p_in(u)``;
- ``squared_residual = gram_det * (weight * pdf(T(u)))**2 - p_in(u)**2``, the
  branch-free form the prover prefers (with a separate sign check pdf >= 0).

Derivatives are taken almost everywhere: ``sign``, ``floor``, ``Abs``, ``Mod``,
``Min``/``Max`` and the piecewise functions are differentiated branch by branch
(``Mod(a, b)`` as ``a - b·floor(a/b)``, ``Min``/``Max`` as piecewise), and the
point masses that sympy puts at the jumps (``DiracDelta``, the derivative of a step
function) are dropped: the jumps are branch boundaries, a set of measure zero on
which the identity is not claimed.

Derivatives and substitution only, but on a hostile spec even these can run for
minutes (a long ``let`` chain differentiates an exponentially large tree):
``isval_sym.loading`` runs loading and derivation together under a hard limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .dag import dag_replace
from .model import Spec


def det_explicit(M: sp.Matrix) -> sp.Expr:
    """Determinant by cofactor expansion for size <= 3 (no simplification), else Berkowitz."""
    k = M.shape[0]
    if k == 1:
        return M[0, 0]
    if k == 2:
        return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    if k == 3:
        return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
                - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
                + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
    return M.det(method="berkowitz")


@dataclass(frozen=True)
class Derivation:
    """The unsimplified quantities of the identity for one spec (see module doc)."""

    J: sp.Matrix
    gram: sp.Matrix
    gram_det: sp.Expr
    abs_det: sp.Expr
    weight: sp.Expr
    pdf_at_T: sp.Expr
    p_in: sp.Expr
    ratio: sp.Expr
    residual: sp.Expr
    squared_residual: sp.Expr


_STEPS = (sp.floor, sp.ceiling, sp.sign, sp.frac, sp.Heaviside)


def _piecewise_smooth(expr: sp.Expr) -> sp.Expr:
    """``expr`` with Mod, Min and Max written through floor and Piecewise (same values)."""
    expr = dag_replace(expr, lambda e: isinstance(e, sp.Mod), lambda e: e.args[0] - e.args[1] * sp.floor(e.args[0] / e.args[1]))
    return dag_replace(expr, lambda e: isinstance(e, (sp.Min, sp.Max)), lambda e: e.rewrite(sp.Piecewise))


def _drop_point_masses(expr: sp.Expr) -> sp.Expr:
    """Replace DiracDelta terms and derivatives of step functions by 0 (they live on jumps only).

    The chain rule leaves such a derivative inside ``Subs``; a ``Subs`` of a constant is that constant.
    """
    expr = dag_replace(expr, lambda e: isinstance(e, sp.DiracDelta)
                       or (isinstance(e, sp.Derivative) and isinstance(e.expr, _STEPS)),
                       lambda e: sp.Integer(0))
    return dag_replace(expr, lambda e: isinstance(e, sp.Subs) and not (e.expr.free_symbols & set(e.variables)),
                       lambda e: e.expr)


def jacobian(exprs: sp.Matrix, inputs: sp.Matrix) -> sp.Matrix:
    """``d exprs / d inputs`` almost everywhere (see module doc), one row per expression."""
    smooth = sp.Matrix([_piecewise_smooth(e) for e in exprs])
    return smooth.jacobian(inputs).applyfunc(_drop_point_masses)


def output_substitution(spec: Spec) -> dict[sp.Symbol, sp.Expr]:
    """Map each output coordinate symbol to its transform expression T_i(u)."""
    return dict(zip(spec.outputs, spec.transform))


def derive(spec: Spec) -> Derivation:
    """Derive J, det(JᵀJ), the measure weight and the residual forms for ``spec``."""
    J = jacobian(sp.Matrix(spec.transform), sp.Matrix(spec.inputs))
    gram = J.T * J
    if spec.m == spec.n:
        d = det_explicit(J)
        gram_det = d ** 2
        abs_det = sp.Abs(d)
    else:
        gram_det = det_explicit(gram)
        abs_det = sp.sqrt(gram_det)
    sub = output_substitution(spec)
    weight = sp.Integer(1)
    if spec.measure.kind == "density" and spec.measure.density is not None:
        weight = spec.measure.density.xreplace(sub)
    pdf_at_T = spec.pdf.xreplace(sub)
    p_in = spec.input_pdf
    return Derivation(
        J=J, gram=gram, gram_det=gram_det, abs_det=abs_det, weight=weight,
        pdf_at_T=pdf_at_T, p_in=p_in,
        ratio=abs_det * weight * pdf_at_T / p_in,
        residual=abs_det * weight * pdf_at_T - p_in,
        squared_residual=gram_det * (weight * pdf_at_T) ** 2 - p_in ** 2,
    )
