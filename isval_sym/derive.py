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

Everything here is cheap: derivatives and substitution only.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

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


def output_substitution(spec: Spec) -> dict[sp.Symbol, sp.Expr]:
    """Map each output coordinate symbol to its transform expression T_i(u)."""
    return dict(zip(spec.outputs, spec.transform))


def derive(spec: Spec) -> Derivation:
    """Derive J, det(JᵀJ), the measure weight and the residual forms for ``spec``."""
    T = sp.Matrix(spec.transform)
    J = T.jacobian(sp.Matrix(spec.inputs))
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
