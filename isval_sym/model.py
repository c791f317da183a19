"""The data that flows one way through isval_sym: a loaded spec, then check results.

``spec`` builds a :class:`Spec`; ``symbolic``, ``numeric``, ``coverage``, ``codegen``
and ``impl`` read it; each check returns a :class:`CheckResult`; ``report`` prints a
:class:`SpecReport`.  Nothing here computes: these are plain records.

Notation used throughout: ``u`` are the inputs (uniform on [0,1)^n unless
``input_pdf`` says otherwise), ``x = T(u)`` the outputs in R^m, ``params`` the
declared parameters.  The identity checked is

    sqrt(det(J^T J)) * pdf(T(u)) * w(T(u)) = p_in(u),   J = dT/du  (m x n),

where ``w`` is 1 for ``lebesgue`` and ``surface`` measures and the declared
density for an explicit measure (e.g. ``sin(theta)`` for (theta, phi) outputs).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

import sympy as sp

from .results import CheckName, CheckResult, Localisation, SpecReport, Status  # noqa: F401  (re-exported records)

MeasureKind = Literal["lebesgue", "surface", "density"]


@dataclass(frozen=True)
class Param:
    """A declared parameter with its closed range ``lo <= symbol <= hi``."""

    name: str
    symbol: sp.Symbol
    lo: sp.Expr
    hi: sp.Expr

    @property
    def lo_f(self) -> float:
        return float(self.lo)

    @property
    def hi_f(self) -> float:
        return float(self.hi)


@dataclass(frozen=True)
class Measure:
    """The reference measure of the output space.

    ``lebesgue``: m == n, plain volume.  ``surface``: m > n, the n-dimensional
    area of the image (Gram determinant); for unit vectors in R^3 this is solid
    angle.  ``density``: volume in output coordinates times ``density``
    (an expression in outputs and params), e.g. ``sin(theta)``.
    """

    kind: MeasureKind
    density: Optional[sp.Expr] = None


@dataclass(frozen=True)
class Support:
    """Where the pdf must integrate to 1.

    ``domain`` names a registered domain (``domains``): ``box`` is the product of
    ``box`` intervals (one per output, bounds may be +-oo or expressions in params);
    ``sphere`` the unit sphere S^2 in R^3 (outputs are (x, y, z)) with its area
    measure; ``triangle`` the triangle in R^3 with corners ``vertices``
    (three (x, y, z) triples of expressions in params only; empty for other
    domains), ``{v0 + b1 (v1 - v0) + b2 (v2 - v0): b1, b2 >= 0, b1 + b2 <= 1}``,
    with its area measure.  The support is the domain intersected with every relation
    in ``where``.
    """

    domain: str
    box: tuple[tuple[sp.Symbol, sp.Expr, sp.Expr], ...] = ()
    where: tuple[sp.Basic, ...] = ()
    vertices: tuple[tuple[sp.Expr, sp.Expr, sp.Expr], ...] = ()


@dataclass(frozen=True)
class Expect:
    """What a deliberately broken (or any) spec must give: used by tests/benchmarks."""

    verdict: str                       # PROVED | VERIFIED | FAILED (as in the YAML)
    check: Optional[str] = None        # which check fails: identity|sign|normalisation|coverage|inverse
    diagnosis: Optional[str] = None    # e.g. "constant_ratio", "pdf_zero", "region", "fold"
    ratio: Optional[float] = None      # expected constant ratio |det J| pdf / p_in, if any


class Dimensions:
    """n, m and the param symbols of anything with ``inputs``, ``outputs`` and ``params``
    (a single-map Spec, a multi-lobe Mixture)."""

    inputs: tuple[sp.Symbol, ...]
    outputs: tuple[sp.Symbol, ...]
    params: tuple[Param, ...]

    @property
    def n(self) -> int:
        """Input dimension."""
        return len(self.inputs)

    @property
    def m(self) -> int:
        """Output dimension."""
        return len(self.outputs)

    @property
    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.params)


@dataclass(frozen=True)
class Stage:
    """A declared intermediate stage of a sampler: ``T = T_K ∘ … ∘ T_1``.

    ``coords`` are the stage's coordinates ``y_k`` (inputs or let names of the spec), ``pdf``
    their claimed density ``p_k(y_k)`` (an expression in ``coords`` and params), and ``map``
    the stage map ``y_k = T_k(y_{k-1})`` written in the previous stage's coordinates (the
    spec's inputs for the first stage) and params only, as the let chain defines it.
    ``domain`` is ``"box"``: one coordinate per input, ``box`` their closed ranges
    ``lo <= y <= hi`` (constants), ``pdf`` Lebesgue; or ``"sphere"``: two inputs, three
    coordinates on the unit sphere (``box`` empty), ``pdf`` per solid angle.
    """

    coords: tuple[sp.Symbol, ...]
    box: tuple[tuple[sp.Expr, sp.Expr], ...]
    pdf: sp.Expr
    map: tuple[sp.Expr, ...]
    domain: str = "box"

    @property
    def on_sphere(self) -> bool:
        return self.domain == "sphere"


@dataclass(frozen=True)
class Spec(Dimensions):
    """A sampler spec, parsed and validated.  All expressions are sympy objects.

    ``transform`` has every ``let`` substituted, so it depends on inputs and
    params only; ``transform_raw`` keeps the let symbols for readable output and
    code generation (``lets`` in declaration order).  ``pdf`` depends on outputs
    and params only.  ``inverse`` (optional) maps outputs+params back to inputs.
    ``stages`` (optional) declares intermediate stages; then ``stage_output`` is the last
    map, the outputs in the last stage's coordinates (``transform`` is their composition).
    """

    path: str
    source_sha256: str
    name: str
    description: str
    inputs: tuple[sp.Symbol, ...]
    input_pdf: sp.Expr
    params: tuple[Param, ...]
    lets: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Symbol, ...]
    transform_raw: tuple[sp.Expr, ...]
    transform: tuple[sp.Expr, ...]
    measure: Measure
    pdf: sp.Expr
    support: Support
    inverse: Optional[tuple[sp.Expr, ...]] = None
    expect: Optional[Expect] = None
    stages: tuple[Stage, ...] = ()
    stage_output: tuple[sp.Expr, ...] = ()

    def assumptions(self) -> list[str]:
        """Human-readable assumptions every verdict on this spec rests on."""
        out = [f"0 < {u} < 1" for u in self.inputs]
        out += [f"{p.lo} <= {p.name} <= {p.hi}" for p in self.params]
        return out
