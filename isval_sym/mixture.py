"""Multi-lobe samplers: discrete selection, mixtures and declared k-to-1 maps.

A :class:`Mixture` has a selecting input ``s`` and branches ``i = 1..k`` with weights
``w_i`` (in params and the other inputs ``v``).  Branch ``i`` is taken when
``c_{i-1} <= s < c_i`` with ``c_i = w_1 + … + w_i``; given branch ``i``, the remapped input
``t = (s - c_{i-1}) / w_i`` is uniform on [0, 1), so branch ``i`` receives ``(t, v)`` with
density ``w_i(v)`` and, with ``q_i`` its contribution to the density of ``x``,

    |det J_i(t, v)| · q_i(T_i(t, v)) = w_i(v),        pdf = Σ_i q_i  on the support.

A declared k-to-1 map (``preimages``) is the same thing with one transform ``T`` and the
branches the intervals ``[c_{i-1}, c_i)`` of one input (constant weights, the interval
lengths): ``pdf(x) = Σ_{u ∈ T⁻¹(x)} p_in(u) / |det J_T(u)|``.

So a mixture reduces to single-map problems: :func:`branch_spec` is branch ``i`` as a
plain :class:`~isval_sym.model.Spec` (inputs ``(t, v)``, ``input_pdf = w_i``, ``pdf = q_i``)
that the existing identity, sign, inverse and coverage checks take unchanged, and
:func:`flat_spec` is the whole sampler (selection, remap and branches as one piecewise
``T(s, v)``, the mixture ``pdf``) for normalisation, mixture coverage and code generation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

import sympy as sp

from .model import Dimensions, Expect, Measure, Param, Spec, Support

Kind = Literal["select", "preimages"]


@dataclass(frozen=True)
class Branch:
    """One branch: weight ``w_i`` (params and non-selecting inputs), transform in
    (inputs, remap, params) with lets substituted, contribution ``q_i`` (outputs, params),
    optional inverse (outputs, params -> the branch inputs), and the spec file it came from."""

    label: str
    weight: sp.Expr
    transform: tuple[sp.Expr, ...]
    contribution: sp.Expr
    inverse: Optional[tuple[sp.Expr, ...]] = None
    source: Optional[str] = None


@dataclass(frozen=True)
class Mixture(Dimensions):
    """A multi-lobe sampler (module doc).  ``inputs`` are all inputs, the selecting one included;
    ``remap`` is the symbol of the rescaled selecting input inside the branches."""

    path: str
    source_sha256: str
    name: str
    description: str
    kind: Kind
    inputs: tuple[sp.Symbol, ...]
    selector: sp.Symbol
    remap: Optional[sp.Symbol]
    params: tuple[Param, ...]
    outputs: tuple[sp.Symbol, ...]
    measure: Measure
    pdf: sp.Expr
    support: Support
    branches: tuple[Branch, ...]
    expect: Optional[Expect] = None

    @property
    def rest(self) -> tuple[sp.Symbol, ...]:
        """The inputs other than the selecting one."""
        return tuple(u for u in self.inputs if u != self.selector)

    @property
    def branch_inputs(self) -> tuple[sp.Symbol, ...]:
        """Inputs of every branch: the remapped selector in the selector's place (if declared), then the rest."""
        return tuple(self.remap if u == self.selector else u for u in self.inputs
                     if u != self.selector or self.remap is not None)

    def assumptions(self) -> list[str]:
        out = [f"0 < {u} < 1" for u in self.inputs]
        out += [f"{p.lo} <= {p.name} <= {p.hi}" for p in self.params]
        out.append(f"branch i is taken when c_(i-1) <= {self.selector} < c_i, c_i = w_1 + ... + w_i")
        return out


def cumulative(mix: Mixture) -> list[sp.Expr]:
    """``c_0 = 0, c_1, …, c_k``: the selection thresholds."""
    out = [sp.Integer(0)]
    for b in mix.branches:
        out.append(out[-1] + b.weight)
    return out


def branch_label(mix: Mixture, i: int) -> str:
    return f"branch {i + 1} ({mix.branches[i].label})"


def _at_branch(mix: Mixture, i: int, expr: sp.Expr, t: sp.Expr) -> sp.Expr:
    """``expr`` (in s, t, v) with s = c_{i-1} + w_i·t: the branch's value at its local input t."""
    c = cumulative(mix)
    sub = {mix.selector: c[i] + mix.branches[i].weight * t}
    if mix.remap is not None:
        sub[mix.remap] = t
    return expr.xreplace(sub)


def branch_spec(mix: Mixture, i: int) -> Spec:
    """Branch ``i`` as a single-map spec over ``branch_inputs`` with input density ``w_i``."""
    b = mix.branches[i]
    t = mix.remap if mix.remap is not None else sp.Dummy("t_unused", positive=True)
    transform = tuple(_at_branch(mix, i, e, t) for e in b.transform)
    safe = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in b.label)
    return Spec(path=f"{mix.path}#{safe}", source_sha256=mix.source_sha256,
                name=f"{mix.name}__{safe}", description=f"{branch_label(mix, i)} of {mix.name}",
                inputs=mix.branch_inputs, input_pdf=b.weight, params=mix.params, lets=(),
                outputs=mix.outputs, transform_raw=transform, transform=transform,
                measure=mix.measure, pdf=b.contribution, support=mix.support, inverse=b.inverse,
                expect=None)


def select_index(mix: Mixture) -> sp.Expr:
    """The branch index selected at (s, v), as a piecewise expression (0-based)."""
    c = cumulative(mix)
    pieces = [(sp.Integer(i), mix.selector < c[i + 1]) for i in range(len(mix.branches) - 1)]
    return sp.Piecewise(*pieces, (sp.Integer(len(mix.branches) - 1), True))


def flat_transform(mix: Mixture) -> tuple[sp.Expr, ...]:
    """``T(s, v)``: selection, remap ``t = (s - c_{i-1})/w_i`` and branch ``i``'s map, one piecewise per output."""
    c = cumulative(mix)
    out = []
    for k in range(mix.m):
        pieces = []
        for i, b in enumerate(mix.branches):
            expr = b.transform[k]
            if mix.remap is not None:
                expr = expr.xreplace({mix.remap: (mix.selector - c[i]) / b.weight})
            last = i == len(mix.branches) - 1
            pieces.append((expr, sp.true if last else mix.selector < c[i + 1]))
        out.append(sp.Piecewise(*pieces))
    return tuple(out)


def flat_spec(mix: Mixture) -> Spec:
    """The whole sampler as one (not injective) map with the mixture pdf, at the mixture's own path."""
    T = flat_transform(mix)
    return Spec(path=mix.path, source_sha256=mix.source_sha256, name=mix.name, description=mix.description,
                inputs=mix.inputs, input_pdf=sp.Integer(1), params=mix.params, lets=(),
                outputs=mix.outputs, transform_raw=T, transform=T, measure=mix.measure, pdf=mix.pdf,
                support=mix.support, inverse=None, expect=mix.expect)
