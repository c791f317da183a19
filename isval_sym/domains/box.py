"""A box: the product of the ``support.box`` intervals, one per output (bounds may be ±∞
or expressions in params), with volume measure (times a declared density).

Map per axis: ``x = a + (b - a) t`` on a finite interval; on infinite ones
``x = c + s tan(π(t - ½))`` on (-∞, ∞), ``x = a + s tan(π t / 2)`` on [a, ∞) and
``x = b - s tan(π (1 - t) / 2)`` on (-∞, b], with dx/dt in the Jacobian.  ``c`` and ``s``
are the median and half inter-quartile range of T_i over 256 fixed Sobol inputs at these
params (for a half line: ``s`` is the median distance from the finite end), falling back
to c = 0, s = 1; they affect only the variance and the cells, never the value of an
integral.  Cells: ``k`` equal intervals of each ``t_i``, joint (``k**m`` cells), first
output most significant.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Optional

import numpy as np
import sympy as sp

from ..compiled import compiled, vectorise
from ..errors import SpecError
from ..model import Measure, Spec
from ..qmc import sobol
from .base import Angle, Axis, Integration, fmt

_SCALE_POINTS = 256


class Span(Enum):
    """Which ends of a box interval are finite."""

    FINITE = "finite"
    BOTH_INFINITE = "both"
    UPPER_INFINITE = "upper"        # [a, ∞)
    LOWER_INFINITE = "lower"        # (-∞, b]


@dataclass(frozen=True)
class BoxAxis:
    """One interval [lo, hi] of a box at fixed params and its map t -> x (module doc)."""

    span: Span
    lo: float
    hi: float
    c: float = 0.0
    s: float = 1.0

    def x_of_t(self, t):
        """x(t), scalar or array t."""
        lo, hi, c, s = self.lo, self.hi, self.c, self.s
        with np.errstate(all="ignore"):
            if self.span is Span.FINITE:
                return lo + (hi - lo) * t
            if self.span is Span.BOTH_INFINITE:
                return c + s * np.tan(np.pi * (t - 0.5)) if np.ndim(t) else \
                    (-math.inf if t == 0 else math.inf if t == 1 else c + s * math.tan(math.pi * (t - 0.5)))
            if self.span is Span.UPPER_INFINITE:
                return c + s * np.tan(np.pi * t / 2) if np.ndim(t) else \
                    (math.inf if t == 1 else c + s * math.tan(math.pi * t / 2))
            return c - s * np.tan(np.pi * (1 - t) / 2) if np.ndim(t) else \
                (-math.inf if t == 0 else c - s * math.tan(math.pi * (1 - t) / 2))

    def t_of_x(self, x: np.ndarray) -> np.ndarray:
        """t(x) in [0, 1]; nan outside [lo, hi] or non-finite."""
        lo, hi, c, s = self.lo, self.hi, self.c, self.s
        with np.errstate(all="ignore"):
            if self.span is Span.FINITE:
                t = (x - lo) / (hi - lo)
            elif self.span is Span.BOTH_INFINITE:
                t = 0.5 + np.arctan((x - c) / s) / np.pi
            elif self.span is Span.UPPER_INFINITE:
                t = 2.0 / np.pi * np.arctan((x - c) / s)
            else:
                t = 1.0 - 2.0 / np.pi * np.arctan((c - x) / s)
            bad = ~np.isfinite(x) | (x < lo) | (x > hi)
        return np.where(bad, np.nan, t)

    def dx_dt(self, t: np.ndarray) -> np.ndarray:
        if self.span is Span.FINITE:
            return np.full(np.shape(t), self.hi - self.lo)
        if self.span is Span.BOTH_INFINITE:
            arg, k = np.pi * (t - 0.5), np.pi
        elif self.span is Span.UPPER_INFINITE:
            arg, k = np.pi * t / 2, np.pi / 2
        else:
            arg, k = np.pi * (1 - t) / 2, np.pi / 2
        with np.errstate(all="ignore"):
            return self.s * k / np.cos(arg) ** 2


@dataclass(frozen=True)
class UnitScale:
    """Prints the box axis value x(t) of a unit value t."""

    axis: BoxAxis

    def at(self, t: float) -> str:
        return fmt(float(self.axis.x_of_t(t)))


def _bound(spec: Spec, e: sp.Expr, params: np.ndarray) -> float:
    """A box bound evaluated at the params (±inf for ±oo)."""
    sub = {s: sp.Float(float(v), 30) for s, v in zip(spec.param_symbols, np.ravel(params))}
    val = (e if isinstance(e, sp.Basic) else sp.Float(float(e))).xreplace(sub)
    if val.free_symbols:
        raise SpecError(spec.path, "support",
                        f"box bound {e} depends on {sorted(map(str, val.free_symbols))}, not only params")
    v = complex(float(val)) if val in (sp.oo, -sp.oo) else complex(sp.N(val, 30))
    if abs(v.imag) > 0 or math.isnan(v.real):
        raise SpecError(spec.path, "support", f"box bound {e} is not a real number at params {list(params)}")
    return float(v.real)


def _scale(spec: Spec, params: np.ndarray, k: int, lo: float, hi: float) -> tuple[float, float]:
    """Centre c and scale s for an infinite axis k (module doc)."""
    u = sobol(spec.n, _SCALE_POINTS, 0)
    t = compiled(spec).T(u, params)[:, k]
    t = t[np.isfinite(t)]
    if len(t) < _SCALE_POINTS // 4:
        return (0.0 if math.isinf(lo) else lo), 1.0
    if math.isinf(lo) and math.isinf(hi):
        c = float(np.median(t))
        q1, q3 = np.quantile(t, [0.25, 0.75])
        s = float(q3 - q1) / 2.0
    else:
        c = lo if math.isfinite(lo) else hi
        s = float(np.median(np.abs(t - c)))
    if not (math.isfinite(c) and math.isfinite(s) and s > 1e-300):
        return (0.0 if math.isinf(lo) and math.isinf(hi) else c), 1.0
    return c, s


@functools.lru_cache(maxsize=256)
def _axes_at(spec: Spec, params: tuple[float, ...]) -> tuple[BoxAxis, ...]:
    bounds = {s: (lo, hi) for s, lo, hi in spec.support.box}
    P = np.array(params, dtype=float)
    axes = []
    for k, o in enumerate(spec.outputs):
        lo, hi = (_bound(spec, b, P) for b in bounds[o])
        if not lo < hi:
            raise SpecError(spec.path, "support", f"box interval for {o} is empty at params {list(params)}: [{lo}, {hi}]")
        if math.isfinite(lo) and math.isfinite(hi):
            axes.append(BoxAxis(Span.FINITE, lo, hi))
            continue
        span = (Span.BOTH_INFINITE if math.isinf(lo) and math.isinf(hi)
                else (Span.UPPER_INFINITE if math.isfinite(lo) else Span.LOWER_INFINITE))
        c, s = _scale(spec, P, k, lo, hi)
        axes.append(BoxAxis(span, lo, hi, c, s))
    return tuple(axes)


def axes(spec: Spec, params: np.ndarray) -> tuple[BoxAxis, ...]:
    """The box's axes at ``params`` (p,), in output order."""
    return _axes_at(spec, tuple(float(v) for v in np.ravel(params)))


@functools.lru_cache(maxsize=64)
def _bound_fns(spec: Spec) -> list[tuple[int, Callable[[np.ndarray], np.ndarray], float]]:
    """Per finite bound: (output index, bound(params cols), +1 lower / -1 upper)."""
    out = []
    for sym, lo, hi in spec.support.box:
        k = spec.outputs.index(sym)
        for bound, sign in ((lo, 1.0), (hi, -1.0)):
            if bound in (sp.oo, -sp.oo):
                continue
            out.append((k, vectorise(bound, spec.param_symbols), sign))
    return out


class Box:
    name = "box"
    keys = frozenset({"box"})
    quadrature = ("x = a + (b-a)t, tan maps on infinite axes; t = v (plain) and t = smoothstep7(v) "
                  "(warped), v scrambled Sobol")
    on_unit_sphere = False

    def check_layout(self, m: int, n: int, measure: Measure, keys: set[str]) -> Optional[tuple[str, str]]:
        if measure.kind == "surface":
            return "support.domain", "measure surface needs domain sphere or triangle"
        return None

    def dim(self, spec: Spec) -> int:
        return spec.m

    def from_unit(self, spec: Spec, params: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.empty_like(t)
        jac = np.ones(len(t))
        for j, ax in enumerate(axes(spec, params)):
            x[:, j] = ax.x_of_t(t[:, j])
            jac = jac * ax.dx_dt(t[:, j])
        return x, jac

    def n_cells(self, spec: Spec, k: int) -> int:
        return k ** spec.m

    def cell_of(self, spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray:
        cell = np.zeros(len(x), dtype=int)
        ok = np.ones(len(x), dtype=bool)
        for j, ax in enumerate(axes(spec, params)):
            t = ax.t_of_x(x[:, j])
            ok &= np.isfinite(t)
            idx = np.clip(np.floor(np.nan_to_num(t) * k), 0, k - 1).astype(int)
            cell = cell * k + idx
        return np.where(ok, cell, -1)

    def cell_names(self, spec: Spec, params: np.ndarray, k: int) -> list[str]:
        per_axis = []
        for o, ax in zip(spec.outputs, axes(spec, params)):
            edges = [ax.x_of_t(j / k) for j in range(k + 1)]
            per_axis.append([f"{o.name}∈[{fmt(edges[j])},{fmt(edges[j + 1])})" for j in range(k)])
        names = [""]
        for axis in per_axis:
            names = [f"{a}, {b}" if a else b for a in names for b in axis]
        return names

    def unit_coords(self, spec: Spec, x: np.ndarray, params: np.ndarray,
                    ok: np.ndarray) -> tuple[np.ndarray, tuple[Axis, ...], int]:
        """The t_i of each output; on a 2-D box also the polar angle α of (t_1 - ½, t_2 - ½)
        over 2π (sectors about the centre) and α mod π over π (opposite sector pairs)."""
        box = axes(spec, params)
        t = np.column_stack([ax.t_of_x(x[:, j]) for j, ax in enumerate(box)])
        out_axes = tuple(Axis(o.name, False, UnitScale(ax)) for o, ax in zip(spec.outputs, box))
        if spec.m == 2:
            with np.errstate(all="ignore"):
                ang = np.mod(np.arctan2(t[:, 1] - 0.5, t[:, 0] - 0.5), 2 * np.pi) / (2 * np.pi)
            t = np.column_stack([t, ang, np.mod(2.0 * ang, 1.0)])
            names = ", ".join(o.name for o in spec.outputs)
            out_axes = out_axes + (Axis(f"angle about the centre of the ({names}) box", True, Angle()),
                                   Axis(f"angle mod π about the centre of the ({names}) box", True, Angle(math.pi)))
        return t, out_axes, spec.m

    def margin(self, spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
        """min over finite bounds of ±(x_k - bound)/(1 + |x_k| + |bound|)."""
        marg = np.full(len(x), np.inf)
        with np.errstate(all="ignore"):
            for k, bfn, sign in _bound_fns(spec):
                bv = bfn(P)
                marg = np.minimum(marg, sign * (x[:, k] - bv) / (1 + np.abs(x[:, k]) + np.abs(bv)))
        return marg

    def moment_scale(self, spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
        """Per output max(|lo|, |hi|) at the params, 0 for an infinite axis; bounds without
        params are evaluated once, the others at each theta."""
        bounds = {sym: (lo, hi) for sym, lo, hi in spec.support.box}
        exprs = [[sp.sympify(b) for b in bounds.get(o, (sp.oo, sp.oo))] for o in spec.outputs]
        psyms = set(spec.param_symbols)

        def value(e: sp.Basic, sub: dict) -> complex:
            return complex(sp.N(e.xreplace(sub)))

        fixed = [None if any(e.free_symbols & psyms for e in pair) else [value(e, {}) for e in pair]
                 for pair in exprs]

        def scale(vals: list[complex]) -> float:
            if all(abs(v.imag) == 0 and math.isfinite(v.real) for v in vals):
                s = max(abs(v.real) for v in vals)
                return s if s > 0 else 1.0
            return 0.0

        def box(theta: np.ndarray) -> np.ndarray:
            sub = {sym: sp.Float(float(v), 30) for sym, v in zip(spec.param_symbols, np.ravel(theta))}
            return np.array([scale(f if f is not None else [value(e, sub) for e in pair])
                             for f, pair in zip(fixed, exprs)], dtype=float)
        return box

    def integration(self, spec: Spec) -> Integration:
        return Integration("box", box=spec.support.box)

    def condition(self, spec: Spec) -> sp.Basic:
        conds = []
        for v, lo, hi in spec.support.box:
            lo, hi = (sp.Float(b) if isinstance(b, float) else sp.Integer(b) if isinstance(b, int) else b
                      for b in (lo, hi))
            if lo.is_finite is not False:
                conds.append(sp.Ge(v, lo))
            if hi.is_finite is not False:
                conds.append(sp.Le(v, hi))
        return sp.And(*conds)

    def describe(self, spec: Spec) -> str:
        return "box " + ", ".join(f"{c} in [{sp.sstr(lo)}, {sp.sstr(hi)}]" for c, lo, hi in spec.support.box)
