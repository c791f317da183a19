"""The coverage check's test regions, and sums and maxima over all of them at once.

Regions live in the unit coordinates t ∈ [0, 1]^d' of ``domains.unit_coords`` (a
point with t = nan, off the domain, is in no region).  The family:

- **intervals** of one coordinate at resolution ``RES``: t ∈ [s/RES, (s+L)/RES) for
  1 <= L < RES, and on a periodic axis also the ones that wrap past 1 (RES·(RES-1)
  of them; (RES+1)·RES/2 - 1 otherwise);
- **rectangles** of two of the domain's own coordinates at ``RES_RECT``: a product of
  two such intervals, neither the whole axis;
- the domain's **cells** (``domains.cell_of``), so failures can be named cell by cell
  (an interval or rectangle equal to a cell is kept once, as the cell).

Coarse regions catch a fold that moves a lot of mass (half the sphere never hit), fine
ones a fold that moves a little; the coverage check pays for the family's size with a
Bonferroni share of its false-alarm budget, which grows only like log(regions) in the
samples needed.  A point's bin along an axis is floor(t·RES), clipped to RES - 1, so
every sum over the family comes from per-bin histograms and prefix sums, and every
maximum from range-maximum tables: O(points + regions).  Points are binned once
(``bin_points``) and then summed or maximised with any weights.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .domains import Axis

RES = 16
RES_RECT = 8


def _sides(res: int, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """Starts s and lengths L (in bins) of the proper intervals of one axis."""
    pairs = [(s, L) for L in range(1, res) for s in range(res) if periodic or s + L <= res]
    return np.array([p[0] for p in pairs], dtype=int), np.array([p[1] for p in pairs], dtype=int)


def _interval_name(axis: Axis, s: int, L: int, res: int) -> str:
    if s + L <= res:
        return f"{axis.name}∈[{axis.at(s / res)},{axis.at((s + L) / res)})"
    return (f"{axis.name}∈[{axis.at(s / res)},{axis.at(1.0)})∪"
            f"[{axis.at(0.0)},{axis.at((s + L - res) / res)})")


@dataclass(frozen=True)
class Family:
    """The regions for one domain: ``names`` (M,), ``kinds`` (M,) of "interval",
    "rectangle" or "cell", ``cells`` (M,) the cell index of cell rows (-1 for the others).
    Build it with ``family``; use it through ``sums``, ``maxima`` and ``contains``."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    cells: tuple[int, ...]
    axes: tuple[Axis, ...]
    d: int
    n_cells: int
    kept: tuple[int, ...]       # layout index of each interval/rectangle row (duplicates of cells dropped)

    @property
    def size(self) -> int:
        return len(self.names)

    @functools.cached_property
    def _layout(self) -> dict:
        """Index arrays: per axis (s, L) at RES; per pair of own axes (i, j, s1, L1, s2, L2)."""
        intervals = [(a, *_sides(RES, ax.periodic)) for a, ax in enumerate(self.axes)]
        rects = []
        for i in range(self.d):
            for j in range(i + 1, self.d):
                s1, L1 = _sides(RES_RECT, self.axes[i].periodic)
                s2, L2 = _sides(RES_RECT, self.axes[j].periodic)
                rects.append((i, j, s1, L1, s2, L2))
        return {"intervals": intervals, "rects": rects}


@functools.lru_cache(maxsize=128)
def family(axes: tuple[Axis, ...], d: int, cell_names: tuple[str, ...]) -> Family:
    """The region family of a domain with unit-coordinate ``axes`` (the first ``d`` its own)
    and cells named ``cell_names`` (module doc for the order: intervals, rectangles, cells)."""
    names, kinds = [], []
    for ax in axes:
        s, L = _sides(RES, ax.periodic)
        names += [_interval_name(ax, a, b, RES) for a, b in zip(s, L)]
        kinds += ["interval"] * len(s)
    for i in range(d):
        for j in range(i + 1, d):
            s1, L1 = _sides(RES_RECT, axes[i].periodic)
            s2, L2 = _sides(RES_RECT, axes[j].periodic)
            for a, b in zip(s1, L1):
                n1 = _interval_name(axes[i], a, b, RES_RECT)
                names += [f"{n1}, {_interval_name(axes[j], c, e, RES_RECT)}" for c, e in zip(s2, L2)]
            kinds += ["rectangle"] * (len(s1) * len(s2))
    seen = set(cell_names)
    kept = []
    for i, nm in enumerate(names):          # a region equal to a cell (or to an earlier region) once
        if nm not in seen:
            seen.add(nm)
            kept.append(i)
    names = [names[i] for i in kept] + list(cell_names)
    kinds = [kinds[i] for i in kept] + ["cell"] * len(cell_names)
    cells = [-1] * len(kept) + list(range(len(cell_names)))
    return Family(names=tuple(names), kinds=tuple(kinds), cells=tuple(cells), axes=axes, d=d,
                  n_cells=len(cell_names), kept=tuple(kept))


def _bins(t: np.ndarray, res: int) -> np.ndarray:
    """floor(t·res) clipped to [0, res-1]; -1 where t is nan."""
    ok = np.isfinite(t)
    return np.where(ok, np.clip(np.floor(np.nan_to_num(t) * res), 0, res - 1), -1).astype(int)


@dataclass(frozen=True)
class Binned:
    """Points binned once for a family (``bin_points``): per interval axis the bin at RES,
    per rectangle pair the joint bin at RES_RECT (row-major), the cell; -1 for none."""

    axis_bins: tuple[np.ndarray, ...]
    pair_bins: tuple[np.ndarray, ...]
    cell: np.ndarray


def bin_points(fam: Family, t: np.ndarray, cell: np.ndarray) -> Binned:
    """Bin points (unit coordinates t (N, d'), cells (N,)) for ``sums`` and ``maxima``."""
    t = np.asarray(t, dtype=float)
    lay = fam._layout
    axis_bins = tuple(_bins(t[:, a], RES) for a, _, _ in lay["intervals"])
    pair_bins = []
    for i, j, *_ in lay["rects"]:
        bi, bj = _bins(t[:, i], RES_RECT), _bins(t[:, j], RES_RECT)
        pair_bins.append(np.where((bi >= 0) & (bj >= 0), bi * RES_RECT + bj, -1))
    return Binned(axis_bins=axis_bins, pair_bins=tuple(pair_bins), cell=np.asarray(cell, dtype=int))


def sums(fam: Family, pts: Binned, w: np.ndarray, rep: Optional[np.ndarray] = None, R: int = 1) -> np.ndarray:
    """(R, M): Σ w over the binned points ``pts`` of each region, per replicate (``rep`` (N,)
    in [0, R), default all 0).  Points off the domain (or cell < 0 for the cell rows) count
    nowhere."""
    w = np.asarray(w, dtype=float)
    rep = np.zeros(len(w), dtype=int) if rep is None else np.asarray(rep, dtype=int)
    lay = fam._layout
    out = []
    for b, (a, s, L) in zip(pts.axis_bins, lay["intervals"]):
        ok = b >= 0
        h = np.bincount(rep[ok] * RES + b[ok], weights=w[ok], minlength=R * RES).reshape(R, RES)
        cs = np.concatenate([np.zeros((R, 1)), np.cumsum(np.hstack([h, h]), axis=1)], axis=1)
        out.append(cs[:, s + L] - cs[:, s])
    nn = RES_RECT * RES_RECT
    for b, (i, j, s1, L1, s2, L2) in zip(pts.pair_bins, lay["rects"]):
        ok = b >= 0
        h = np.bincount(rep[ok] * nn + b[ok], weights=w[ok], minlength=R * nn).reshape(R, RES_RECT, RES_RECT)
        if fam.axes[i].periodic:
            h = np.concatenate([h, h], axis=1)
        if fam.axes[j].periodic:
            h = np.concatenate([h, h], axis=2)
        P = np.zeros((R, h.shape[1] + 1, h.shape[2] + 1))
        P[:, 1:, 1:] = np.cumsum(np.cumsum(h, axis=1), axis=2)
        A1, B1 = s1[:, None], (s1 + L1)[:, None]
        A2, B2 = s2[None, :], (s2 + L2)[None, :]
        out.append((P[:, B1, B2] - P[:, A1, B2] - P[:, B1, A2] + P[:, A1, A2]).reshape(R, -1))
    c = pts.cell
    ok = c >= 0
    raw = np.hstack(out) if out else np.zeros((R, 0))
    cells = np.bincount(rep[ok] * fam.n_cells + c[ok], weights=w[ok],
                        minlength=R * fam.n_cells).reshape(R, fam.n_cells)
    return np.hstack([raw[:, list(fam.kept)], cells])


def _range_max_1d(mx: np.ndarray, s: np.ndarray, L: np.ndarray, periodic: bool) -> np.ndarray:
    """max(mx[s : s+L]) (indices mod n if periodic) over the last axis of mx (..., n), for
    each (s, L) with 1 <= L < n: shape (..., len(s))."""
    n = mx.shape[-1]
    pad = mx if periodic else np.full(mx.shape, -np.inf)
    arr = np.concatenate([mx, pad], axis=-1)                     # (..., 2n)
    table = np.empty(mx.shape[:-1] + (n - 1, n))                  # [..., L - 1, s]
    cur = np.full(mx.shape, -np.inf)
    for length in range(1, n):
        cur = np.maximum(cur, arr[..., length - 1: length - 1 + n])
        table[..., length - 1, :] = cur
    return table[..., L - 1, s]


def maxima(fam: Family, pts: Binned, v: np.ndarray) -> np.ndarray:
    """(M,): the largest |v| at a binned point of each region, 0 for an empty region."""
    v = np.where(np.isfinite(v), np.abs(np.asarray(v, dtype=float)), 0.0)
    lay = fam._layout
    out = []
    for b, (a, s, L) in zip(pts.axis_bins, lay["intervals"]):
        ok = b >= 0
        mx = np.zeros(RES)
        np.maximum.at(mx, b[ok], v[ok])
        out.append(_range_max_1d(mx, s, L, fam.axes[a].periodic))
    for b, (i, j, s1, L1, s2, L2) in zip(pts.pair_bins, lay["rects"]):
        ok = b >= 0
        mx = np.zeros(RES_RECT * RES_RECT)
        np.maximum.at(mx, b[ok], v[ok])
        rows = _range_max_1d(mx.reshape(RES_RECT, RES_RECT).T, s1, L1, fam.axes[i].periodic)
        out.append(_range_max_1d(rows.T, s2, L2, fam.axes[j].periodic).reshape(-1))
    c = pts.cell
    ok = c >= 0
    mc = np.zeros(fam.n_cells)
    np.maximum.at(mc, c[ok], v[ok])
    raw = np.concatenate(out) if out else np.zeros(0)
    return np.concatenate([raw[list(fam.kept)], mc])


def contains(fam: Family, index: int, t: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """(N,) bool: the points (unit coordinates t, cells ``cell``) in region ``index``."""
    t = np.asarray(t, dtype=float)
    lay = fam._layout
    if index >= len(fam.kept):
        return np.asarray(cell, dtype=int) == fam.cells[index]
    k = fam.kept[index]
    for a, s, L in lay["intervals"]:
        if k < len(s):
            b = _bins(t[:, a], RES)
            return (b >= 0) & (np.mod(b - s[k], RES) < L[k]) if fam.axes[a].periodic else \
                (b >= s[k]) & (b < s[k] + L[k])
        k -= len(s)
    for i, j, s1, L1, s2, L2 in lay["rects"]:
        n = len(s1) * len(s2)
        if k < n:
            k1, k2 = divmod(k, len(s2))
            inside = np.ones(len(t), dtype=bool)
            for ax, s, L, kk in ((i, s1, L1, k1), (j, s2, L2, k2)):
                b = _bins(t[:, ax], RES_RECT)
                rel = np.mod(b - s[kk], RES_RECT) if fam.axes[ax].periodic else b - s[kk]
                inside &= (b >= 0) & (rel >= 0) & (rel < L[kk])
            return inside
        k -= n
    raise IndexError(index)
