"""What a support domain is: the :class:`Domain` protocol and the records it returns.

A domain is the geometric part of a support (a box, the unit sphere, a triangle, ...);
the ``where`` relations of the support are intersected with it by ``domains``.  Each
domain maps the unit cube [0, 1)^d onto itself (``from_unit``), with the Jacobian of
that map, so quadrature, cells and unit coordinates all come from one parametrisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Optional, Protocol

import numpy as np
import sympy as sp

from ..errors import SpecError
from ..model import Measure, Spec


@dataclass
class SupportSample:
    """Quadrature points on a support.

    ``x`` (N, m) points of the domain; ``weight`` (N,) so that
    ``sum(weight * f(x) * inside) ≈ ∫_support f dμ``; ``inside`` (N,) bool, x
    satisfies every ``where`` relation; ``cell`` (N,) int in [0, n_cells), the
    coarse equal-measure cell of the domain containing x; ``cell_names`` a
    human description of each cell, e.g. ``"z∈[0.5,1), φ∈[0,π/2)"``.
    """

    x: np.ndarray
    weight: np.ndarray
    inside: np.ndarray
    cell: np.ndarray
    n_cells: int
    cell_names: list[str]


class Scale(Protocol):
    """How a unit value t of one coordinate is printed."""

    def at(self, t: float) -> str: ...


@dataclass(frozen=True)
class Affine:
    """Prints ``a + b·t``."""

    a: float
    b: float

    def at(self, t: float) -> str:
        return fmt(self.a + self.b * t)


@dataclass(frozen=True)
class Angle:
    """Prints ``span·t`` as a multiple of π (span 2π: a full turn; π: a half turn)."""

    span: float = 2 * math.pi

    def at(self, t: float) -> str:
        return fmt_pi(self.span * t)


@dataclass(frozen=True)
class Axis:
    """One coordinate of ``unit_coords``: its ``name``, whether it wraps around
    (``periodic``) and the ``scale`` that prints a unit value."""

    name: str
    periodic: bool
    scale: Scale

    def at(self, t: float) -> str:
        """The coordinate value at unit value ``t``, printed."""
        return self.scale.at(t)


@dataclass(frozen=True)
class Integration:
    """Coordinates in which ``symbolic.normalisation`` integrates over the domain:
    ``kind`` names the coordinate system (``"box"``: iterated intervals ``box`` of
    (symbol, lo, hi); ``"sphere"``: the unit sphere about a coordinate axis;
    ``"triangle"``: barycentric coordinates of ``vertices``), ``where`` the extra
    relations of the domain itself (intersected with the support's)."""

    kind: str
    box: tuple[tuple[sp.Symbol, sp.Expr, sp.Expr], ...] = ()
    vertices: tuple[tuple[sp.Expr, sp.Expr, sp.Expr], ...] = ()
    where: tuple[sp.Basic, ...] = ()


class Domain(Protocol):
    """A support domain.  ``spec`` arguments are loaded specs whose support names it.

    - ``name``, ``keys``: the YAML name and the support keys it takes besides
      ``domain`` and ``where`` (e.g. ``box``, ``vertices``);
    - ``check_layout(m, n, measure, keys)``: (field, message) of the first problem with
      this combination of dimensions, measure and keys, or None (spec validation);
    - ``dim(spec)``: dimension d of its unit-cube parametrisation;
    - ``from_unit(spec, params, t (N, d))``: points x (N, m) and the Jacobian (N,) of
      t -> x with respect to the domain's measure (area, volume);
    - ``n_cells(spec, k)``, ``cell_of(spec, x, params, k)`` (-1 off the domain),
      ``cell_names(spec, params, k)``: equal-parameter cells, k per axis;
    - ``unit_coords(spec, x, params, ok)``: ``(t (N, d'), axes, d)``, the first d columns
      the unit-cube coordinates, then derived ones (sectors, strips);
    - ``margin(spec, x, P, band)``: (N,) relative signed distance to the domain (> 0
      inside); off-manifold points farther than ``band`` (relative) get minus that distance;
    - ``moment_scale(spec)``: ``theta -> (m,)`` scales with |x_i| <= scale_i on the
      domain (0: unbounded axis, squashed by the caller);
    - ``integration(spec)``: symbolic integration coordinates (:class:`Integration`);
    - ``condition(spec)``: the domain test as a sympy boolean in outputs and params
      (printed by codegen; a manifold's "on it" is taken for granted there);
    - ``describe(spec)``: one line for people; ``quadrature``: the map, for evidence;
    - ``on_unit_sphere``: outputs are unit vectors (x, y, z) (symbolic simplification).
    """

    name: str
    keys: frozenset[str]
    quadrature: str
    on_unit_sphere: bool

    def check_layout(self, m: int, n: int, measure: Measure, keys: set[str]) -> Optional[tuple[str, str]]: ...
    def dim(self, spec: Spec) -> int: ...
    def from_unit(self, spec: Spec, params: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
    def n_cells(self, spec: Spec, k: int) -> int: ...
    def cell_of(self, spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray: ...
    def cell_names(self, spec: Spec, params: np.ndarray, k: int) -> list[str]: ...
    def unit_coords(self, spec: Spec, x: np.ndarray, params: np.ndarray,
                    ok: np.ndarray) -> tuple[np.ndarray, tuple[Axis, ...], int]: ...
    def margin(self, spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray: ...
    def moment_scale(self, spec: Spec) -> Callable[[np.ndarray], np.ndarray]: ...
    def integration(self, spec: Spec) -> Integration: ...
    def condition(self, spec: Spec) -> sp.Basic: ...
    def describe(self, spec: Spec) -> str: ...


# ----------------------------------------------------------------------------- helpers

def fmt(v: float) -> str:
    if math.isinf(v):
        return "∞" if v > 0 else "-∞"
    return f"{v:.4g}"


def fmt_pi(v: float) -> str:
    """v as a multiple of π (v is j·2π/k)."""
    f = Fraction(v / math.pi).limit_denominator(64)
    if f == 0:
        return "0"
    num = "" if f.numerator == 1 else str(f.numerator)
    return f"{num}π" if f.denominator == 1 else f"{num}π/{f.denominator}"


def real_at(spec: Spec, e: sp.Basic, params: np.ndarray, what: str) -> float:
    """A params-only expression at ``params`` (30 digits) as a finite float; SpecError if it
    depends on other symbols or is not a finite real there."""
    sub = {s: sp.Float(float(v), 30) for s, v in zip(spec.param_symbols, np.ravel(params))}
    val = sp.sympify(e).xreplace(sub)
    if val.free_symbols:
        raise SpecError(spec.path, "support", f"{what} {e} depends on {sorted(map(str, val.free_symbols))}")
    v = complex(sp.N(val, 30))
    if abs(v.imag) > 0 or not math.isfinite(v.real):
        raise SpecError(spec.path, "support", f"{what} {e} is not a finite real number at params {list(params)}")
    return float(v.real)


def grouped_by_params(P: np.ndarray, N: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(row mask (N,), param vector) for each distinct row of P (N, p)."""
    P = np.asarray(P, dtype=float).reshape(N, -1)
    if not P.shape[1]:
        return [(np.ones(N, dtype=bool), np.zeros(0))]
    rows, inv = np.unique(P, axis=0, return_inverse=True)
    return [(np.ravel(inv) == r, pv) for r, pv in enumerate(rows)]
