"""Quadrature over a spec's support, and the coarse cells used to localise on it.

``sample_support`` returns points ``x`` (N, m) of the support's *domain* with
weights such that ``sum(weight * f(x) * inside) ≈ ∫_support f dμ`` (μ the spec's
measure), from one scrambled Sobol set (``qmc.sobol``); ``support_replicates`` does
the same for many independent scrambles at once (``qmc.lms_replicates``), and
``unit_coords`` gives any point's coordinates in [0, 1] in which the cells are boxes
(the coverage check's regions are built on them).  The domain maps:

- ``sphere`` (outputs are x, y, z in that order): the area-preserving map
  ``z = 1 - 2 t1, φ = 2π t2, (x, y) = sqrt(1 - z²) (cos φ, sin φ)``, weight 4π/N
  (times the warp factor below).
  Cells: ``k`` equal-area z-bands x ``k`` φ-sectors, ``φ = atan2(y, x) mod 2π``;
  ``cell = band * k + sector``, bands counted upward from z = -1.
- ``box``: the product of the ``support.box`` intervals (bounds evaluated at the
  params), ``x_i = a_i + (b_i - a_i) t_i`` for finite intervals; infinite ones via
  ``x = c + s tan(π(t - ½))`` on (-∞, ∞), ``x = a + s tan(π t / 2)`` on [a, ∞) and
  ``x = b - s tan(π (1 - t) / 2)`` on (-∞, b], with the Jacobian dx/dt in the
  weight.  ``c`` and ``s`` are the median and half inter-quartile range of T_i
  over 256 fixed Sobol inputs at these params (for a half line: ``s`` is the median
  distance from the finite end), falling back to c = 0, s = 1; they affect only the
  variance and the cells, never the value of the integral.  Cells: ``k`` equal
  intervals of each ``t_i``, joint (``k**m`` cells), first output most significant.
- ``triangle`` (outputs x, y, z; corners v0, v1, v2 from ``support.vertices`` at the
  params; e1 = v1 - v0, e2 = v2 - v0, area A = |e1 × e2| / 2): ``x = v0 + s e1 + t e2``
  for (s, t) in the unit square, with (s, t) -> (1 - s, 1 - t) when s + t > 1 (a
  measure-preserving bijection of the upper half-square onto the lower one, so the
  square covers the triangle twice at Jacobian |e1 × e2| = 2A), weight A/N.
  Barycentric coordinates (b0, b1, b2) = (1 - s - t, s, t).  Cells: the triangle cut
  by ``k - 1`` lines parallel to each edge into ``k²`` congruent sub-triangles of
  area A/k² (for k = 2^j: j rounds of midpoint subdivision); row ``r = floor(k b2)``,
  column ``i = floor(k b1)``, ``cell = 2 k r - r² + 2 i + down`` (down: the inverted
  sub-triangle of that parallelogram).  A point is on the triangle when it lies within
  ``TRIANGLE_TOL · scale`` of the plane (scale = max(longest edge, largest |v_i|)) and
  its barycentric coordinates are >= ``-TRIANGLE_TOL · scale / longest edge``.

The Sobol coordinates are t directly, or with ``warp=True`` t = s(v) for Sobol v,
s the septic smoothstep 35v⁴ - 84v⁵ + 70v⁶ - 20v⁷ (weight factor 140 v³(1-v)³): an
integrable boundary singularity t^-α of the integrand (a pdf like 1/(2√x) on
[0, 1], or at the poles) becomes v^(4(1-α)-1), of finite variance for α < 7/8
(bounded for α <= 3/4), so randomised-QMC error bars stay honest there; smooth
integrands lose accuracy (constants are no longer integrated exactly).  Cells are
defined in t either way.
For ``measure: {density: w}`` the weight is multiplied by ``w(x, params)``.
``inside`` marks points satisfying every ``where`` relation (and finite x).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Sequence

import numpy as np
import sympy as sp

from .errors import SpecError
from .model import Spec
from .names import safe_lambdify
from .qmc import lms_replicates, sobol

_SPHERE_TOL = 1e-6
TRIANGLE_TOL = 1e-6
_SCALE_POINTS = 256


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


def vectorise(expr: sp.Basic, symbols: Sequence[sp.Symbol],
              dtype: type = float) -> Callable[[np.ndarray], np.ndarray]:
    """Compile ``expr`` (numpy + scipy.special) into ``f(cols (N, k)) -> (N,)``.

    Column j of ``cols`` is the value of ``symbols[j]``; constant expressions are
    broadcast; floating-point warnings (e.g. from unselected Piecewise branches,
    which numpy evaluates everywhere) are suppressed: non-finite values surface as
    nan/inf in the result.
    """
    fn = safe_lambdify(tuple(symbols), expr, modules=["scipy", "numpy"])

    def call(cols: np.ndarray) -> np.ndarray:
        cols = np.asarray(cols, dtype=float)
        N = cols.shape[0]
        cols = cols.reshape(N, -1)
        with np.errstate(all="ignore"):
            out = fn(*[cols[:, j] for j in range(cols.shape[1])])
            out = np.asarray(out)
            if dtype is float and np.iscomplexobj(out):
                out = np.where(np.abs(out.imag) > 0, np.nan, out.real)
            out = np.broadcast_to(out.astype(dtype), (N,)).copy()
        return out

    return call


def param_cols(spec: Spec, params: np.ndarray, N: int) -> np.ndarray:
    """Params as (N, p) columns from a (p,) vector or an (N, p) array."""
    P = np.asarray(params, dtype=float)
    p = len(spec.params)
    if P.ndim <= 1:
        return np.broadcast_to(P.reshape(1, p), (N, p))
    return P.reshape(N, p)


@functools.lru_cache(maxsize=64)
def _compiled(spec: Spec) -> dict[str, object]:
    """Compiled where relations, measure density and transform for ``spec``."""
    xs = tuple(spec.outputs) + spec.param_symbols
    us = tuple(spec.inputs) + spec.param_symbols
    return {
        "where": [vectorise(rel, xs, dtype=bool) for rel in spec.support.where],
        "density": (vectorise(spec.measure.density, xs)
                    if spec.measure.kind == "density" and spec.measure.density is not None
                    else None),
        "transform": [vectorise(t, us) for t in spec.transform],
    }


def where_mask(spec: Spec, x: np.ndarray, params: np.ndarray) -> np.ndarray:
    """(N,) bool: x (N, m) is finite and satisfies every ``where`` relation at ``params``
    ((p,) or (N, p))."""
    x = np.asarray(x, dtype=float).reshape(-1, spec.m)
    N = x.shape[0]
    cols = np.hstack([x, param_cols(spec, params, N)])
    ok = np.all(np.isfinite(x), axis=1)
    for fn in _compiled(spec)["where"]:
        ok &= fn(cols)
    return ok


def _check_support(spec: Spec) -> None:
    """Raise SpecError for domain/measure combinations this module cannot integrate."""
    sup, kind = spec.support, spec.measure.kind
    if sup.domain == "sphere":
        if spec.m != 3:
            raise SpecError(spec.path, "support", f"domain sphere needs 3 outputs (x, y, z), got {spec.m}")
        if kind == "lebesgue":
            raise SpecError(spec.path, "support",
                            "domain sphere needs measure surface (area) or a density, not lebesgue")
        return
    if sup.domain == "triangle":
        if spec.m != 3 or kind != "surface" or len(sup.vertices) != 3:
            raise SpecError(spec.path, "support",
                            "domain triangle needs outputs (x, y, z), measure surface and three vertices")
        return
    if sup.domain != "box":
        raise SpecError(spec.path, "support", f"unknown domain {sup.domain!r}")
    if kind == "surface":
        raise SpecError(spec.path, "support",
                        "measure surface on a box domain is not supported: a box is m-dimensional; "
                        "use domain sphere, or lebesgue/density coordinates with m = n")
    names = [s for s, _, _ in sup.box]
    missing = [o.name for o in spec.outputs if o not in names]
    if missing:
        raise SpecError(spec.path, "support", f"box has no interval for output(s) {', '.join(missing)}")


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
    """Centre c and scale s for an infinite axis k (see module doc)."""
    u = sobol(spec.n, _SCALE_POINTS, 0)
    cols = np.hstack([u, param_cols(spec, params, len(u))])
    t = _compiled(spec)["transform"][k](cols)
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


@dataclass(frozen=True)
class Triangle:
    """A triangle support at fixed params: corner ``v0``, edges ``e1 = v1 - v0``,
    ``e2 = v2 - v0`` (each (3,)), ``area = |e1 × e2| / 2``, ``longest`` edge length and
    ``scale = max(longest, max_i |v_i|)`` (the round-off yardstick of ``cell_of``)."""

    v0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    area: float
    longest: float
    scale: float

    @property
    def vertices(self) -> np.ndarray:
        """(3, 3): v0, v1, v2 as rows."""
        return np.vstack([self.v0, self.v0 + self.e1, self.v0 + self.e2])


def _real_at(spec: Spec, e: sp.Basic, params: np.ndarray, what: str) -> float:
    """A params-only expression evaluated at ``params`` (30 digits), as a finite float."""
    sub = {s: sp.Float(float(v), 30) for s, v in zip(spec.param_symbols, np.ravel(params))}
    val = sp.sympify(e).xreplace(sub)
    if val.free_symbols:
        raise SpecError(spec.path, "support", f"{what} {e} depends on {sorted(map(str, val.free_symbols))}")
    v = complex(sp.N(val, 30))
    if abs(v.imag) > 0 or not math.isfinite(v.real):
        raise SpecError(spec.path, "support", f"{what} {e} is not a finite real number at params {list(params)}")
    return float(v.real)


@functools.lru_cache(maxsize=256)
def _triangle_at(spec: Spec, params: tuple[float, ...]) -> Triangle:
    P = np.array(params, dtype=float)
    V = np.array([[_real_at(spec, c, P, "triangle vertex coordinate") for c in vert]
                  for vert in spec.support.vertices], dtype=float)
    e1, e2 = V[1] - V[0], V[2] - V[0]
    area = 0.5 * float(np.linalg.norm(np.cross(e1, e2)))
    longest = float(max(np.linalg.norm(e1), np.linalg.norm(e2), np.linalg.norm(e2 - e1)))
    if not (area > 1e-14 * longest * longest and area > 0):
        raise SpecError(spec.path, "support.vertices", f"degenerate triangle (zero area) at params {list(params)}")
    scale = max(longest, float(np.max(np.linalg.norm(V, axis=1))))
    return Triangle(v0=V[0], e1=e1, e2=e2, area=area, longest=longest, scale=scale)


def triangle(spec: Spec, params: np.ndarray) -> Triangle:
    """The ``triangle`` support of ``spec`` at ``params`` (p,); SpecError if degenerate there."""
    if spec.support.domain != "triangle":
        raise SpecError(spec.path, "support", f"domain {spec.support.domain!r} is not a triangle")
    return _triangle_at(spec, tuple(float(v) for v in np.ravel(params)))


def barycentric(spec: Spec, x: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric coordinates (N, 3) = (b0, b1, b2) of the orthogonal projection of x (N, 3)
    onto the triangle's plane, and the distance (N,) of x from that plane divided by
    ``Triangle.scale``.  Non-finite x gives nan."""
    tri = triangle(spec, params)
    x = np.asarray(x, dtype=float).reshape(-1, 3)
    a, b, c = tri.e1 @ tri.e1, tri.e1 @ tri.e2, tri.e2 @ tri.e2      # Gram matrix [[a, b], [b, c]]
    det = a * c - b * b                                               # > 0: the triangle is not degenerate
    with np.errstate(all="ignore"):
        d = x - tri.v0
        p, q = d @ tri.e1, d @ tri.e2
        st = np.column_stack([(c * p - b * q) / det, (a * q - b * p) / det])
        r = d - st[:, :1] * tri.e1 - st[:, 1:] * tri.e2
        off = np.sqrt(np.sum(r * r, axis=1)) / tri.scale
    b = np.column_stack([1.0 - st[:, 0] - st[:, 1], st[:, 0], st[:, 1]])
    return b, off


def _triangle_cells(spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray:
    """Sub-triangle index of x (N, 3) (module doc), -1 off the triangle."""
    tri = triangle(spec, params)
    b, off = barycentric(spec, x, params)
    btol = TRIANGLE_TOL * tri.scale / tri.longest
    with np.errstate(invalid="ignore"):
        ok = np.all(np.isfinite(x), axis=1) & (off <= TRIANGLE_TOL) & np.all(b >= -btol, axis=1)
    s = np.clip(np.nan_to_num(b[:, 1]), 0.0, 1.0)
    t = np.clip(np.nan_to_num(b[:, 2]), 0.0, 1.0)
    tot = s + t
    s, t = np.where(tot > 1, s / np.where(tot > 0, tot, 1.0), s), np.where(tot > 1, t / np.where(tot > 0, tot, 1.0), t)
    a, c = s * k, t * k
    i = np.clip(np.floor(a), 0, k - 1).astype(int)
    j = np.clip(np.floor(c), 0, k - 1).astype(int)
    over = i + j > k - 1                        # a corner on the far edge: the up cell below it
    dec_i = over & (i > 0)
    i = np.where(dec_i, i - 1, i)
    j = np.where(over & ~dec_i, j - 1, j)
    down = ((a - i) + (c - j) > 1.0) & (i + j <= k - 2)
    cell = 2 * k * j - j * j + 2 * i + down.astype(int)
    return np.where(ok, cell, -1)


def _triangle_cell_names(k: int) -> list[str]:
    names = []
    for j in range(k):
        for i in range(k - j):
            for down in ((0, 1) if i + j <= k - 2 else (0,)):
                s0 = i + j + down                  # b1 + b2 in [s0, s0 + 1]/k
                lo_b0, hi_b0 = 1 - (s0 + 1) / k, 1 - s0 / k
                names.append(f"sub-triangle {len(names)} (barycentric b0∈[{_fmt(lo_b0)},{_fmt(hi_b0)}], "
                             f"b1∈[{_fmt(i / k)},{_fmt((i + 1) / k)}], b2∈[{_fmt(j / k)},{_fmt((j + 1) / k)}])")
    return names


@functools.lru_cache(maxsize=256)
def _box_axes(spec: Spec, params: tuple[float, ...]) -> tuple[tuple[str, float, float, float, float], ...]:
    """Per output (in output order): (kind, lo, hi, c, s); kind finite|both|upper|lower."""
    bounds = {s: (lo, hi) for s, lo, hi in spec.support.box}
    P = np.array(params, dtype=float)
    axes = []
    for k, o in enumerate(spec.outputs):
        lo, hi = (_bound(spec, b, P) for b in bounds[o])
        if not lo < hi:
            raise SpecError(spec.path, "support", f"box interval for {o} is empty at params {list(params)}: [{lo}, {hi}]")
        if math.isfinite(lo) and math.isfinite(hi):
            axes.append(("finite", lo, hi, 0.0, 1.0))
            continue
        kind = "both" if math.isinf(lo) and math.isinf(hi) else ("upper" if math.isfinite(lo) else "lower")
        c, s = _scale(spec, P, k, lo, hi)
        axes.append((kind, lo, hi, c, s))
    return tuple(axes)


def _axes(spec: Spec, params: np.ndarray):
    return _box_axes(spec, tuple(float(v) for v in np.ravel(params)))


def _fmt(v: float) -> str:
    if math.isinf(v):
        return "∞" if v > 0 else "-∞"
    return f"{v:.4g}"


def _fmt_pi(v: float) -> str:
    """v as a multiple of π (v is j·2π/k)."""
    f = Fraction(v / math.pi).limit_denominator(64)
    if f == 0:
        return "0"
    num = "" if f.numerator == 1 else str(f.numerator)
    return f"{num}π" if f.denominator == 1 else f"{num}π/{f.denominator}"


def _cell_names(spec: Spec, params: np.ndarray, k: int) -> list[str]:
    if spec.support.domain == "triangle":
        return _triangle_cell_names(k)
    if spec.support.domain == "sphere":
        zn = spec.outputs[2].name
        return [f"{zn}∈[{_fmt(-1 + 2 * i / k)},{_fmt(-1 + 2 * (i + 1) / k)}), "
                f"φ∈[{_fmt_pi(2 * math.pi * j / k)},{_fmt_pi(2 * math.pi * (j + 1) / k)})"
                for i in range(k) for j in range(k)]
    per_axis = []
    for o, ax in zip(spec.outputs, _axes(spec, params)):
        edges = [_inv_t(ax, j / k) for j in range(k + 1)]
        per_axis.append([f"{o.name}∈[{_fmt(edges[j])},{_fmt(edges[j + 1])})" for j in range(k)])
    names = [""]
    for axis in per_axis:
        names = [f"{a}, {b}" if a else b for a in names for b in axis]
    return names


def _inv_t(ax: tuple[str, float, float, float, float], t):
    """x(t) for one box axis (scalar or array t)."""
    kind, lo, hi, c, s = ax
    with np.errstate(all="ignore"):
        if kind == "finite":
            return lo + (hi - lo) * t
        if kind == "both":
            return c + s * np.tan(np.pi * (t - 0.5)) if np.ndim(t) else \
                (-math.inf if t == 0 else math.inf if t == 1 else c + s * math.tan(math.pi * (t - 0.5)))
        if kind == "upper":
            return c + s * np.tan(np.pi * t / 2) if np.ndim(t) else \
                (math.inf if t == 1 else c + s * math.tan(math.pi * t / 2))
        return c - s * np.tan(np.pi * (1 - t) / 2) if np.ndim(t) else \
            (-math.inf if t == 0 else c - s * math.tan(math.pi * (1 - t) / 2))


def _t_of_x(ax: tuple[str, float, float, float, float], x: np.ndarray) -> np.ndarray:
    """t(x) in [0, 1] for one box axis; nan outside [lo, hi] or non-finite."""
    kind, lo, hi, c, s = ax
    with np.errstate(all="ignore"):
        if kind == "finite":
            t = (x - lo) / (hi - lo)
        elif kind == "both":
            t = 0.5 + np.arctan((x - c) / s) / np.pi
        elif kind == "upper":
            t = 2.0 / np.pi * np.arctan((x - c) / s)
        else:
            t = 1.0 - 2.0 / np.pi * np.arctan((c - x) / s)
        bad = ~np.isfinite(x) | (x < lo) | (x > hi)
    return np.where(bad, np.nan, t)


def cell_of(spec: Spec, x: np.ndarray, params: np.ndarray, cells_per_axis: int = 4) -> np.ndarray:
    """(N,) int cell index (as in ``sample_support``) of points x (N, m) at ``params`` (p,);
    -1 outside the domain (off the unit sphere by > 1e-6, outside the box, off the triangle
    (module doc), non-finite)."""
    _check_support(spec)
    k = int(cells_per_axis)
    x = np.asarray(x, dtype=float).reshape(-1, spec.m)
    if spec.support.domain == "triangle":
        return _triangle_cells(spec, x, params, k)
    if spec.support.domain == "sphere":
        with np.errstate(all="ignore"):
            r = np.sqrt(np.sum(x * x, axis=1))
            ok = np.isfinite(r) & (np.abs(r - 1.0) <= _SPHERE_TOL)
            z = np.nan_to_num(np.clip(x[:, 2] / np.where(ok, r, 1.0), -1.0, 1.0))
            phi = np.nan_to_num(np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi))
        band = np.clip(np.floor((z + 1.0) / 2.0 * k), 0, k - 1).astype(int)
        sector = np.clip(np.floor(phi / (2 * np.pi) * k), 0, k - 1).astype(int)
        return np.where(ok, band * k + sector, -1)
    cell = np.zeros(len(x), dtype=int)
    ok = np.ones(len(x), dtype=bool)
    for j, ax in enumerate(_axes(spec, params)):
        t = _t_of_x(ax, x[:, j])
        ok &= np.isfinite(t)
        idx = np.clip(np.floor(np.nan_to_num(t) * k), 0, k - 1).astype(int)
        cell = cell * k + idx
    return np.where(ok, cell, -1)


def _warp(v: np.ndarray, on: bool) -> tuple[np.ndarray, np.ndarray]:
    """(t, dt/dv): t = v, or the septic smoothstep (computed as 1 - t(1-v) for v > ½)."""
    if not on:
        return v, np.ones_like(v)
    a = np.minimum(v, 1.0 - v)
    ta = a ** 4 * (35.0 + a * (-84.0 + a * (70.0 - 20.0 * a)))
    t = np.where(v <= 0.5, ta, 1.0 - ta)
    return t, 140.0 * (a * (1.0 - a)) ** 3


def _support_dim(spec: Spec) -> int:
    """Dimension of the unit-cube parametrisation of the support's domain."""
    return 2 if spec.support.domain in ("sphere", "triangle") else spec.m


def _from_unit(spec: Spec, params: np.ndarray, v: np.ndarray, k: int, warp: bool) -> SupportSample:
    """Quadrature points from unit-cube points ``v`` (N, d) through the domain map (module doc)."""
    t, dt = _warp(v, warp)
    N = len(t)
    if spec.support.domain == "sphere":
        z = 1.0 - 2.0 * t[:, 0]
        phi = 2.0 * np.pi * t[:, 1]
        r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        x = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
        weight = 4.0 * np.pi / N * np.prod(dt, axis=1)
        n_cells = k * k
    elif spec.support.domain == "triangle":
        tri = triangle(spec, params)
        flip = t[:, 0] + t[:, 1] > 1.0
        st = np.where(flip[:, None], 1.0 - t, t)
        x = tri.v0 + st[:, :1] * tri.e1 + st[:, 1:] * tri.e2
        weight = tri.area / N * np.prod(dt, axis=1)
        n_cells = k * k
    else:
        x = np.empty_like(t)
        jac = np.prod(dt, axis=1)
        for j, ax in enumerate(_axes(spec, params)):
            kind, lo, hi, c, s = ax
            x[:, j] = _inv_t(ax, t[:, j])
            if kind == "finite":
                jac *= hi - lo
            else:
                arg = np.pi * (t[:, j] - 0.5) if kind == "both" else \
                    (np.pi * t[:, j] / 2 if kind == "upper" else np.pi * (1 - t[:, j]) / 2)
                jac *= s * (np.pi if kind == "both" else np.pi / 2) / np.cos(arg) ** 2
        weight = jac / N
        n_cells = k ** spec.m
    dens = _compiled(spec)["density"]
    if dens is not None:
        weight = weight * dens(np.hstack([x, param_cols(spec, params, N)]))
    return SupportSample(x=x, weight=weight, inside=where_mask(spec, x, params),
                         cell=cell_of(spec, x, params, k), n_cells=n_cells,
                         cell_names=_cell_names(spec, params, k))


def sample_support(spec: Spec, params: np.ndarray, n: int, seed: int,
                   cells_per_axis: int = 4, *, warp: bool = False) -> SupportSample:
    """Quadrature points of the support at ``params`` (p,): ``pow2_at_least(n)`` Sobol
    points (``seed``), smoothstep-warped if ``warp``, through the domain map of the
    module doc."""
    _check_support(spec)
    params = np.asarray(params, dtype=float).reshape(len(spec.params))
    return _from_unit(spec, params, sobol(_support_dim(spec), n, seed), int(cells_per_axis), warp)


def support_replicates(spec: Spec, params: np.ndarray, n: int, seed: int, replicates: int,
                       cells_per_axis: int = 4) -> SupportSample:
    """``replicates`` independent randomised-QMC quadratures of the support at once: the
    ``qmc.lms_replicates`` sets (each ``pow2_at_least(n)`` points) through the domain map,
    stacked replicate after replicate; each replicate's weights sum as in ``sample_support``
    (so replicate r is rows ``r·N .. (r+1)·N - 1``)."""
    _check_support(spec)
    params = np.asarray(params, dtype=float).reshape(len(spec.params))
    V = lms_replicates(_support_dim(spec), n, seed, replicates)
    R, N = V.shape[0], V.shape[1]
    out = _from_unit(spec, params, V.reshape(R * N, -1), int(cells_per_axis), False)
    out.weight = out.weight * R              # _from_unit normalised by all R·N points
    return out


@dataclass(frozen=True)
class Axis:
    """One coordinate of ``unit_coords``: its ``name``, whether it wraps around (``periodic``)
    and how a unit value t is printed: ``scale = ("affine", a, b)`` prints a + b·t,
    ``("angle",)`` prints 2πt and ``("half-angle",)`` πt as multiples of π, ``("box", axis)``
    the box axis value x(t)."""

    name: str
    periodic: bool
    scale: tuple

    def at(self, t: float) -> str:
        """The coordinate value at unit value ``t``, printed."""
        kind = self.scale[0]
        if kind == "angle":
            return _fmt_pi(2 * math.pi * t)
        if kind == "half-angle":
            return _fmt_pi(math.pi * t)
        if kind == "box":
            return _fmt(float(_inv_t(self.scale[1], t)))
        return _fmt(self.scale[1] + self.scale[2] * t)


def unit_coords(spec: Spec, x: np.ndarray, params: np.ndarray,
                cell: np.ndarray | None = None) -> tuple[np.ndarray, tuple[Axis, ...], int]:
    """Coordinates of points x (N, m) in [0, 1] in which the domain's cells are boxes, plus
    derived ones: ``(t (N, d'), axes (d',), d)``, nan off the domain (as ``cell_of``).

    The first d columns are the domain's own coordinates (products of their intervals are
    regions of the domain; ``cell_of``'s cells are such products at ``k`` per axis):
    sphere (z+1)/2 and φ/2π (periodic); box the t_i of each output (module doc); triangle
    the barycentric b1, b2.  Derived: on a 2-D box the polar angle α of (t_1 - ½, t_2 - ½)
    over 2π (periodic: sectors about the box centre) and α mod π over π (pairs of opposite
    sectors: the wedges a symmetric map's branches cover, as in the concentric map); on the
    sphere φ mod π likewise; on a triangle b0 (strips parallel to the third edge).  Equal intervals of t have equal measure on the sphere and the box
    (Lebesgue in t), not on a triangle (strips) or for sectors; the tests that use them
    take each region's mass from the pdf side, so that only affects power.  ``cell``: the
    points' ``cell_of`` at any k, if already known (it says which are on the domain).
    """
    _check_support(spec)
    x = np.asarray(x, dtype=float).reshape(-1, spec.m)
    ok = (cell_of(spec, x, params, 1) if cell is None else np.asarray(cell)) >= 0
    if spec.support.domain == "sphere":
        with np.errstate(all="ignore"):
            r = np.sqrt(np.sum(x * x, axis=1))
            z = np.clip(x[:, 2] / np.where(ok, r, 1.0), -1.0, 1.0)
            phi = np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi) / (2 * np.pi)
        t = np.column_stack([(z + 1.0) / 2.0, phi, np.mod(2.0 * phi, 1.0)])
        axes = (Axis(spec.outputs[2].name, False, ("affine", -1.0, 2.0)), Axis("φ", True, ("angle",)),
                Axis("φ mod π", True, ("half-angle",)))
        d = 2
    elif spec.support.domain == "triangle":
        b, _ = barycentric(spec, x, params)
        t = np.clip(np.column_stack([b[:, 1], b[:, 2], b[:, 0]]), 0.0, 1.0)
        axes = tuple(Axis(nm, False, ("affine", 0.0, 1.0)) for nm in ("b1", "b2", "b0"))
        d = 2
    else:
        box = _axes(spec, params)
        t = np.column_stack([_t_of_x(ax, x[:, j]) for j, ax in enumerate(box)])
        axes = tuple(Axis(o.name, False, ("box", ax)) for o, ax in zip(spec.outputs, box))
        d = spec.m
        if spec.m == 2:
            with np.errstate(all="ignore"):
                ang = np.mod(np.arctan2(t[:, 1] - 0.5, t[:, 0] - 0.5), 2 * np.pi) / (2 * np.pi)
            t = np.column_stack([t, ang, np.mod(2.0 * ang, 1.0)])
            names = ", ".join(o.name for o in spec.outputs)
            axes = axes + (Axis(f"angle about the centre of the ({names}) box", True, ("angle",)),
                           Axis(f"angle mod π about the centre of the ({names}) box", True, ("half-angle",)))
    t = np.where(ok[:, None], t, np.nan)
    return t, axes, d
