"""A triangle in R³ (outputs x, y, z) with corners ``support.vertices`` and its area measure.

With corners v0, v1, v2 at the params, e1 = v1 - v0, e2 = v2 - v0, area A = |e1 × e2| / 2:
``x = v0 + s e1 + t e2`` for (s, t) in the unit square, with (s, t) -> (1 - s, 1 - t) when
s + t > 1 (a measure-preserving bijection of the upper half-square onto the lower one, so
the square covers the triangle twice at Jacobian |e1 × e2| = 2A, i.e. A per unit area of
the square).  Barycentric coordinates (b0, b1, b2) = (1 - s - t, s, t).  Cells: the
triangle cut by ``k - 1`` lines parallel to each edge into ``k²`` congruent sub-triangles
of area A/k²; row ``r = floor(k b2)``, column ``i = floor(k b1)``,
``cell = 2 k r - r² + 2 i + down`` (down: the inverted sub-triangle of that parallelogram).
A point is on the triangle when it lies within ``TOL · scale`` of the plane (scale =
max(longest edge, largest |v_i|)) and its barycentric coordinates are
>= ``-TOL · scale / longest edge``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import sympy as sp

from ..errors import SpecError
from ..model import Measure, Spec
from .base import Affine, Axis, Integration, fmt, grouped_by_params, real_at

TOL = 1e-6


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


@functools.lru_cache(maxsize=64)
def _vertex_fn(spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
    """The 9 vertex coordinates as one float64 function of param rows (N, p) -> (N, 3, 3),
    compiled once per spec."""
    from ..compiled import vectorise
    fns = [vectorise(sp.sympify(c), spec.param_symbols) for v in spec.support.vertices for c in v]

    def at(P: np.ndarray) -> np.ndarray:
        cols = np.asarray(P, dtype=float)
        cols = cols.reshape(max(len(cols), 1) if cols.ndim > 1 else 1, -1)
        return np.column_stack([f(cols) for f in fns]).reshape(-1, 3, 3)
    return at


@functools.lru_cache(maxsize=256)
def _at(spec: Spec, params: tuple[float, ...]) -> Triangle:
    P = np.array(params, dtype=float)
    try:
        V = _vertex_fn(spec)(P)[0]
    except Exception:   # noqa: BLE001 - the exact path below names what is wrong
        V = np.full((3, 3), np.nan)
    if not np.all(np.isfinite(V)):   # exact evaluation, which raises a SpecError naming the coordinate
        V = np.array([[real_at(spec, c, P, "triangle vertex coordinate") for c in vert]
                      for vert in spec.support.vertices], dtype=float)
    e1, e2 = V[1] - V[0], V[2] - V[0]
    area = 0.5 * float(np.linalg.norm(np.cross(e1, e2)))
    longest = float(max(np.linalg.norm(e1), np.linalg.norm(e2), np.linalg.norm(e2 - e1)))
    if not (area > 1e-14 * longest * longest and area > 0):
        raise SpecError(spec.path, "support.vertices", f"degenerate triangle (zero area) at params {list(params)}")
    scale = max(longest, float(np.max(np.linalg.norm(V, axis=1))))
    return Triangle(v0=V[0], e1=e1, e2=e2, area=area, longest=longest, scale=scale)


def geometry(spec: Spec, params: np.ndarray) -> Triangle:
    """The triangle of ``spec`` at ``params`` (p,); SpecError if degenerate there."""
    if spec.support.domain != TriangleDomain.name:
        raise SpecError(spec.path, "support", f"domain {spec.support.domain!r} is not a triangle")
    return _at(spec, tuple(float(v) for v in np.ravel(params)))


def barycentric(spec: Spec, x: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric coordinates (N, 3) = (b0, b1, b2) of the orthogonal projection of x (N, 3)
    onto the triangle's plane, and the distance (N,) of x from that plane divided by
    ``Triangle.scale``.  Non-finite x gives nan."""
    tri = geometry(spec, params)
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


def _margin_all_rows(spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> Optional[np.ndarray]:
    """``TriangleDomain.margin`` with every row's triangle evaluated at once (the same
    formulas as :func:`barycentric`); None when some row's triangle is not finite or is
    degenerate, so that the per-row path raises the SpecError naming it."""
    N = len(x)
    try:
        V = _vertex_fn(spec)(P) if N else np.zeros((0, 3, 3))
    except Exception:   # noqa: BLE001 - the per-row path names what is wrong
        return None
    v0, e1, e2 = V[:, 0], V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    longest = np.max(np.stack([np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1),
                               np.linalg.norm(e2 - e1, axis=1)]), axis=0)
    if not (np.all(np.isfinite(V)) and np.all(area > 1e-14 * longest * longest) and np.all(area > 0)):
        return None
    scale = np.maximum(longest, np.max(np.linalg.norm(V, axis=2), axis=1))
    a, b, c = (np.sum(e1 * e1, axis=1), np.sum(e1 * e2, axis=1), np.sum(e2 * e2, axis=1))
    det = a * c - b * b
    with np.errstate(all="ignore"):
        d = x - v0
        p, q = np.sum(d * e1, axis=1), np.sum(d * e2, axis=1)
        s1, s2 = (c * p - b * q) / det, (a * q - b * p) / det
        r = d - s1[:, None] * e1 - s2[:, None] * e2
        off = np.sqrt(np.sum(r * r, axis=1)) / scale
    bary = np.column_stack([1.0 - s1 - s2, s1, s2])
    return np.where(off <= band, np.min(bary, axis=1), -off)


class TriangleDomain:
    name = "triangle"
    keys = frozenset({"vertices"})
    quadrature = ("x = v0 + s e1 + t e2, (s, t) -> (1-s, 1-t) when s+t > 1; (s, t) = v (plain) and "
                  "smoothstep7(v) (warped), v scrambled Sobol")
    on_unit_sphere = False

    def check_layout(self, m: int, n: int, measure: Measure, keys: set[str]) -> Optional[tuple[str, str]]:
        if m != 3 or n != 2 or measure.kind != "surface":
            return "support.domain", "triangle needs 2 inputs, 3 output coordinates and measure surface"
        return None

    def dim(self, spec: Spec) -> int:
        return 2

    def from_unit(self, spec: Spec, params: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tri = geometry(spec, params)
        flip = t[:, 0] + t[:, 1] > 1.0
        st = np.where(flip[:, None], 1.0 - t, t)
        return tri.v0 + st[:, :1] * tri.e1 + st[:, 1:] * tri.e2, np.full(len(t), tri.area)

    def n_cells(self, spec: Spec, k: int) -> int:
        return k * k

    def cell_of(self, spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray:
        tri = geometry(spec, params)
        b, off = barycentric(spec, x, params)
        btol = TOL * tri.scale / tri.longest
        with np.errstate(invalid="ignore"):
            ok = np.all(np.isfinite(x), axis=1) & (off <= TOL) & np.all(b >= -btol, axis=1)
        s = np.clip(np.nan_to_num(b[:, 1]), 0.0, 1.0)
        t = np.clip(np.nan_to_num(b[:, 2]), 0.0, 1.0)
        tot = s + t
        s, t = (np.where(tot > 1, s / np.where(tot > 0, tot, 1.0), s),
                np.where(tot > 1, t / np.where(tot > 0, tot, 1.0), t))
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

    def cell_names(self, spec: Spec, params: np.ndarray, k: int) -> list[str]:
        names = []
        for j in range(k):
            for i in range(k - j):
                for down in ((0, 1) if i + j <= k - 2 else (0,)):
                    s0 = i + j + down                  # b1 + b2 in [s0, s0 + 1]/k
                    lo_b0, hi_b0 = 1 - (s0 + 1) / k, 1 - s0 / k
                    names.append(f"sub-triangle {len(names)} (barycentric b0∈[{fmt(lo_b0)},{fmt(hi_b0)}], "
                                 f"b1∈[{fmt(i / k)},{fmt((i + 1) / k)}], b2∈[{fmt(j / k)},{fmt((j + 1) / k)}])")
        return names

    def unit_coords(self, spec: Spec, x: np.ndarray, params: np.ndarray,
                    ok: np.ndarray) -> tuple[np.ndarray, tuple[Axis, ...], int]:
        """Barycentric b1, b2, then b0 (strips parallel to the third edge)."""
        b, _ = barycentric(spec, x, params)
        t = np.clip(np.column_stack([b[:, 1], b[:, 2], b[:, 0]]), 0.0, 1.0)
        return t, tuple(Axis(nm, False, Affine(0.0, 1.0)) for nm in ("b1", "b2", "b0")), 2

    def margin(self, spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
        """min(b0, b1, b2) of x's projection onto the plane, or minus x's relative distance
        from the plane when that exceeds ``band``."""
        x = np.asarray(x, dtype=float).reshape(-1, 3)
        fast = _margin_all_rows(spec, x, np.asarray(P, dtype=float).reshape(len(x), -1), band)
        if fast is not None:
            return fast
        out = np.empty(len(x))
        for sel, pv in grouped_by_params(P, len(x)):
            b, off = barycentric(spec, x[sel], pv)
            out[sel] = np.where(off <= band, np.min(b, axis=1), -off)
        return out

    def moment_scale(self, spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
        """Largest |coordinate| of a vertex per axis (1 if all are 0)."""
        def scale(theta: np.ndarray) -> np.ndarray:
            big = np.max(np.abs(geometry(spec, theta).vertices), axis=0)
            return np.where(big > 0, big, 1.0)
        return scale

    def integration(self, spec: Spec) -> Integration:
        return Integration("triangle", vertices=spec.support.vertices)

    def condition(self, spec: Spec) -> sp.Basic:
        """b1 >= 0, b2 >= 0, b1 + b2 <= 1 of x's orthogonal projection onto the plane,
        multiplied through by det G = |e1 × e2|² > 0: with d = x - v0,
        G = [[e1·e1, e1·e2], [e1·e2, e2·e2]], (b1, b2) = G⁻¹ (e1·d, e2·d)."""
        v0, v1, v2 = (sp.Matrix(v) for v in spec.support.vertices)
        e1, e2 = v1 - v0, v2 - v0
        d = sp.Matrix(spec.outputs) - v0
        g11, g12, g22 = (sp.expand(a.dot(b)) for a, b in ((e1, e1), (e1, e2), (e2, e2)))
        p1, p2 = e1.dot(d), e2.dot(d)
        n1 = sp.expand(g22 * p1 - g12 * p2)         # b1 * det G
        n2 = sp.expand(g11 * p2 - g12 * p1)         # b2 * det G
        det = sp.expand(g11 * g22 - g12 ** 2)
        return sp.And(sp.Ge(n1, 0), sp.Ge(n2, 0), sp.Le(n1 + n2, det))

    def describe(self, spec: Spec) -> str:
        return ("triangle in R^3 (area measure) with vertices "
                + ", ".join("(" + ", ".join(sp.sstr(c) for c in v) + ")" for v in spec.support.vertices))
