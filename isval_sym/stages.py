"""The stages of a staged spec as single-map specs, one per change of variables.

A spec with ``stages:`` declares ``T = T_K ∘ … ∘ T_1`` with intermediate coordinates
``y_1 … y_{K-1}`` (flat, one per input, each in a declared box ``B_k``) and densities
``p_1 … p_{K-1}``; ``y_0 = u`` with ``p_0 = p_in`` on the cube, and the last map ``T_K``
gives the outputs with ``p_K = pdf`` (the spec's measure).  Stage ``k`` becomes the
ordinary spec :func:`stage_spec`:

- inputs ``v`` on the unit cube, ``y_{k-1} = lo + (hi - lo)·v`` (the identity for the first
  stage, whose inputs are the spec's own), input density ``vol(B_{k-1})·p_{k-1}(y_{k-1})``;
- the map ``T_k(y_{k-1}(v))`` to the stage's coordinates (fresh output symbols, Lebesgue
  measure, support the box ``B_k``) or, for the last stage, to the spec's outputs with the
  spec's pdf, measure and support.

Its identity ``det(J_vᵀJ_v)·p_k² = vol²·p_{k-1}²`` is the stage's own, since
``J_v = J_{T_k}·diag(hi - lo)``.

A stage on the unit sphere (``domain: sphere``: three coordinates for two inputs, a density
per solid angle) is the output of its own stage spec as a sphere (surface measure); as the
*input* of the next stage it is reached through the (ζ, φ) chart of
:mod:`.symbolic.sphere_chart`, ``y = C(ζ, φ)`` with ``ζ = 2v₁ - 1``, ``φ = 2πv₂``: a
diffeomorphism of the open cube onto the sphere minus a closed null set (the poles and the
seam ``y = 0, x >= 0``) with area element ``dζ dφ = 4π dv``, so the input density is
``4π·p_{k-1}(C(v))`` and ``det(J_vᵀJ_v) = (4π)²·a_k(C(v))²``, ``a_k`` the area factor of
``T_k`` on the sphere: again the stage's own identity.  :mod:`.symbolic.staged` composes them.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import sympy as sp

from .model import Measure, Spec, Stage, Support
from .symbolic import sphere_chart
from .symbolic.core import fresh_namer

CHART_AREA = 4 * sp.pi     # dζ dφ = 4π dv₁ dv₂ (module doc)

Reading = tuple[tuple[sp.Symbol, ...], dict[sp.Symbol, sp.Expr], sp.Expr]
"""How a stage reads the previous one: its inputs v on the cube, the previous coordinates as
functions of v, and the measure of the previous domain per unit of v."""


def count(spec: Spec) -> int:
    """The number of changes of variables of a staged spec (declared stages + the last map)."""
    return len(spec.stages) + 1 if spec.stages else 0


def stage_spec(spec: Spec, k: int) -> Spec:
    """Stage ``k`` (0-based, ``k = len(spec.stages)`` the last map) as a single-map spec (module doc)."""
    fresh = fresh_namer(spec)    # names apart from every name of the spec and from each other
    last = k == len(spec.stages)
    if k == 0:
        inputs, input_pdf, to_prev = tuple(spec.inputs), spec.input_pdf, {}
    else:
        prev = spec.stages[k - 1]
        inputs, to_prev, vol = (_chart if prev.on_sphere else _rescale)(prev, fresh)
        input_pdf = vol * prev.pdf.xreplace(to_prev)
    smap = spec.stage_output if last else spec.stages[k].map
    transform = tuple(e.xreplace(to_prev) for e in smap)
    if last:
        outputs, pdf, measure, support = spec.outputs, spec.pdf, spec.measure, spec.support
    else:
        st = spec.stages[k]
        # a let coordinate is its own output symbol; an input passed through gets a fresh one
        # (as does a coordinate that this stage's inputs are named after)
        in_names = {v.name for v in inputs}
        outputs = tuple(sp.Symbol(fresh(c.name + "_out"), real=True)
                        if c in spec.inputs or c.name in in_names else c for c in st.coords)
        pdf = st.pdf.xreplace(dict(zip(st.coords, outputs)))
        if st.on_sphere:
            measure, support = Measure(kind="surface"), Support(domain="sphere")
        else:
            measure = Measure(kind="lebesgue")
            support = Support(domain="box", box=tuple((o, lo, hi) for o, (lo, hi) in zip(outputs, st.box)))
    return replace(spec, name=f"{spec.name} stage {k + 1}", inputs=inputs, input_pdf=input_pdf, lets=(),
                   outputs=outputs, transform_raw=transform, transform=transform, measure=measure, pdf=pdf,
                   support=support, inverse=None, expect=None, stages=(), stage_output=())


def _rescale(prev: Stage, fresh: Callable[[str], str]) -> Reading:
    """Inputs v on the cube with ``y = lo + (hi - lo)·v`` on the previous stage's box, and its volume."""
    inputs, to_prev = [], {}
    vol = sp.Integer(1)
    for c, (lo, hi) in zip(prev.coords, prev.box):
        unit = (lo, hi) == (0, 1)
        # named after the coordinate when no rescale is needed: within this spec the
        # coordinate itself never appears, only v does
        v = sp.Symbol(c.name if unit else fresh(f"{c.name}_unit"), positive=True)
        inputs.append(v)
        to_prev[c] = v if unit else lo + (hi - lo) * v
        vol *= hi - lo
    return tuple(inputs), to_prev, vol


def _chart(prev: Stage, fresh: Callable[[str], str]) -> Reading:
    """Inputs v on the cube with ``y = C(2v₁ - 1, 2πv₂)`` on the previous stage's sphere
    (module doc), and the chart's area ``4π``."""
    first = prev.coords[0].name
    v1, v2 = (sp.Symbol(fresh(f"{first}_{tag}"), positive=True) for tag in ("zeta", "phi"))
    point = sphere_chart.unit(2 * v1 - 1, 2 * sp.pi * v2)
    return (v1, v2), dict(zip(prev.coords, point)), CHART_AREA


def seam(spec: Spec, k: int) -> str:
    """The null set that stage ``k``'s chart leaves out, for the printed assumptions ('' if none)."""
    if k == 0 or not spec.stages[k - 1].on_sphere:
        return ""
    x, y, _ = spec.stages[k - 1].coords
    return f"the poles and the seam {y} = 0, {x} >= 0 of the chart"


def describe(spec: Spec, k: int) -> str:
    """``stage 2 (p1, p2 -> x, y, z)``: the stage and its coordinates, for messages."""
    src = spec.inputs if k == 0 else spec.stages[k - 1].coords
    dst = spec.outputs if k == len(spec.stages) else spec.stages[k].coords
    return f"stage {k + 1} ({', '.join(map(str, src))} -> {', '.join(map(str, dst))})"
