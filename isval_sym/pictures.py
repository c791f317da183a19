"""PNG pictures of one report (matplotlib, Agg canvas; no pyplot, so no global backend state).

- ``u_space``: the residual |det J|·pdf(T(u))/p_in(u) − 1 of the spec over the unit
  square (2-D inputs; log colour, evaluated here from the spec with ``derive`` and
  ``compiled.vectorise``), with the failing u-cells, the bounding box of the failures,
  the worst points and fold pairs u — u' outlined;
- ``param_slice``: the same residual over (u1, the first param) with the other inputs at 1/2;
- ``support``: the coverage cells of the output domain coloured by sample/pdf mass
  (on the sphere an equal-area Hammer map of (φ, z): z = sin(latitude) is already
  equal-area), holes and multiply covered cells hatched, fold points T(u) = T(u') marked;
- ``normalisation``: the estimate of ∫ pdf dμ per param vector with its band, against 1.

Every function takes the shapes of ``outlines.outlines`` and writes one PNG; bytes are
deterministic (no timestamps in the metadata).
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

RESOLUTION = 160          # residual grid per axis
FLOOR = 1e-16             # |q - 1| below this is drawn as this (float64 round-off)
COLOURS = {"hole": "#1f4e9c", "under_covered": "#6fa8dc", "multiply_covered": "#b3261e",
           "over_covered": "#e69138"}
HATCH = {"hole": "xx", "multiply_covered": "//", "under_covered": "", "over_covered": ""}
CHECK_COLOURS = ("#00c853", "#ff6d00", "#d500f9", "#00b8d4")   # u-cells, one colour per failing check
_META = {"Software": None}


def _save(fig: Figure, path: str) -> None:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=96, metadata=_META)


def residual_grid(spec: Any, params: Optional[dict[str, float]] = None) -> Optional[np.ndarray]:
    """|q(u) − 1| on a RESOLUTION² grid of cell midpoints (rows u2, columns u1), nan where not
    finite; None unless the spec has two inputs.  Params: ``params`` or the box centre."""
    from .derive import derive
    from .compiled import vectorise
    if spec.n != 2:
        return None
    t = (np.arange(RESOLUTION) + 0.5) / RESOLUTION
    U1, U2 = np.meshgrid(t, t)
    cols = [U1.ravel(), U2.ravel()]
    for p in spec.params:
        v = (params or {}).get(p.name)
        cols.append(np.full(U1.size, float(v) if v is not None else 0.5 * (p.lo_f + p.hi_f)))
    q = vectorise(derive(spec).ratio, tuple(spec.inputs) + spec.param_symbols)(np.column_stack(cols))
    r = np.abs(np.asarray(q, float) - 1.0)
    return r.reshape(RESOLUTION, RESOLUTION)


def residual_param_grid(spec: Any, axis: int = 0, param: int = 0) -> Optional[np.ndarray]:
    """|q − 1| over (u_axis across, param up: its declared range) with the other inputs at 1/2
    and the other params at their centre: a slice, RESOLUTION² cell midpoints; None without params."""
    from .derive import derive
    from .compiled import vectorise
    if not spec.params:
        return None
    t = (np.arange(RESOLUTION) + 0.5) / RESOLUTION
    U, T = np.meshgrid(t, t)
    cols = [U.ravel() if k == axis else np.full(U.size, 0.5) for k in range(spec.n)]
    for j, p in enumerate(spec.params):
        cols.append(p.lo_f + (p.hi_f - p.lo_f) * T.ravel() if j == param else np.full(U.size, 0.5 * (p.lo_f + p.hi_f)))
    q = vectorise(derive(spec).ratio, tuple(spec.inputs) + spec.param_symbols)(np.column_stack(cols))
    return np.abs(np.asarray(q, float) - 1.0).reshape(RESOLUTION, RESOLUTION)


def _residual_image(fig: Figure, ax: Any, residual: np.ndarray, extent: tuple[float, float, float, float]) -> None:
    img = np.ma.masked_invalid(np.maximum(residual, FLOOR))
    vmax = max(1.0, float(np.nanmax(img)) if img.count() else 1.0)
    im = ax.imshow(img, origin="lower", extent=extent, cmap="magma", norm=LogNorm(FLOOR, vmax),
                   interpolation="nearest", aspect="auto")
    fig.colorbar(im, ax=ax, label="| |det J|·pdf/p_in − 1 |")


def param_slice(path: str, residual: np.ndarray, u_name: str, p_name: str, p_range: tuple[float, float],
                title: str) -> None:
    """The residual over (u, param) from ``residual_param_grid``."""
    fig = Figure(figsize=(5.6, 4.0))
    ax = fig.add_subplot()
    _residual_image(fig, ax, residual, (0.0, 1.0, p_range[0], p_range[1]))
    ax.set_xlabel(u_name)
    ax.set_ylabel(p_name)
    ax.set_title(title, fontsize=9)
    _save(fig, path)


def _box_xy(box: dict[str, Sequence[float]], names: Sequence[str]) -> tuple[float, float, float, float]:
    (a, b), (c, d) = box.get(names[0], (0.0, 1.0)), box.get(names[1], (0.0, 1.0))
    return a, c, b - a, d - c


def u_space(path: str, shapes: list[dict[str, Any]], names: Sequence[str],
            residual: Optional[np.ndarray], title: str) -> None:
    """The unit square (u1 across, u2 up) with the residual and the u-space outlines."""
    fig = Figure(figsize=(5.6, 4.6))
    ax = fig.add_subplot()
    if residual is not None:
        _residual_image(fig, ax, residual, (0.0, 1.0, 0.0, 1.0))
    checks = list(dict.fromkeys(s["check"] for s in shapes if s["kind"] == "u_cell"))
    for s in shapes:
        if s["space"] != "u":
            continue
        if s["kind"] == "u_cell":
            k = checks.index(s["check"])
            colour = CHECK_COLOURS[k % len(CHECK_COLOURS)]
            x, y, w, h = _box_xy(s["box"], names)
            ax.add_patch(Rectangle((x, y), w, h, fill=False, ec=colour, lw=2.0 - 0.6 * k))
            ax.text(x + w / 2, y + h / 2 - 0.04 * k, f"{s['check']} {s.get('fail_fraction', 0):.0%}",
                    color=colour, ha="center", va="center", fontsize=6.5)
        elif s["kind"] == "bbox":
            x, y, w, h = _box_xy(s["box"], names)
            ax.add_patch(Rectangle((x, y), w, h, fill=False, ec="#2979ff", lw=1.5, ls="--"))
        elif s["kind"] == "worst":
            ax.plot([s["u"].get(names[0], 0.5)], [s["u"].get(names[1], 0.5)], "x", color="#00e5ff", ms=7)
        elif s["kind"] == "fold_pair" and s.get("u") and s.get("u_prime"):
            ax.plot([s["u"].get(names[0]), s["u_prime"].get(names[0])],
                    [s["u"].get(names[1]), s["u_prime"].get(names[1])], "o-", color="#ffd600", ms=4)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(title, fontsize=9)
    _save(fig, path)


def hammer(phi: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hammer equal-area projection of the sphere point with azimuth φ ∈ [0, 2π) and height z."""
    lon = np.asarray(phi, float) - math.pi
    lat = np.arcsin(np.clip(np.asarray(z, float), -1.0, 1.0))
    d = np.sqrt(1.0 + np.cos(lat) * np.cos(lon / 2))
    return 2 * math.sqrt(2) * np.cos(lat) * np.sin(lon / 2) / d, math.sqrt(2) * np.sin(lat) / d


def _sphere_polygon(phi: Sequence[float], z: Sequence[float]) -> np.ndarray:
    p = np.linspace(phi[0], phi[1], 24)
    zz = np.linspace(z[0], z[1], 12)
    edge_p = np.concatenate([p, np.full(12, phi[1]), p[::-1], np.full(12, phi[0])])
    edge_z = np.concatenate([np.full(24, z[0]), zz, np.full(24, z[1]), zz[::-1]])
    return np.column_stack(hammer(np.clip(edge_p, 0, 2 * math.pi - 1e-9), edge_z))


def _num(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) else str(v)


def _label(s: dict[str, Any]) -> str:
    r = s.get("ratio")
    return "hole" if s["kind"] == "hole" else f"×{_num(r)}"


def support(path: str, shapes: list[dict[str, Any]], *, cells_per_axis: int, title: str,
            image: Optional[np.ndarray] = None) -> bool:
    """Coverage cells of the output domain; False (nothing written) if the cells are not a
    sphere (φ, z) grid or a 2-D box.  ``image``: points T(u) of the spec (m columns), grey."""
    cells = [s for s in shapes if s["space"] == "support"]
    if not cells:
        return False
    keys = list(cells[0]["box"])
    sphere = "φ" in keys and len(keys) == 2
    if not sphere and (len(keys) != 2 or any(not all(map(math.isfinite, s["box"][k]))
                                             for s in cells for k in keys)):
        return False
    fig = Figure(figsize=(6.4, 3.8) if sphere else (5.2, 4.6))
    ax = fig.add_subplot()
    norm = TwoSlopeNorm(vmin=-3, vcenter=0, vmax=3)
    cmap = matplotlib.colormaps["RdBu_r"]
    if sphere:
        zname = next(k for k in keys if k != "φ")
        k = max(1, int(cells_per_axis))
        for i in range(k):
            for j in range(k):
                poly = _sphere_polygon((2 * math.pi * j / k, 2 * math.pi * (j + 1) / k),
                                       (-1 + 2 * i / k, -1 + 2 * (i + 1) / k))
                ax.add_patch(Polygon(poly, closed=True, fill=False, ec="#bbbbbb", lw=0.6))
        if image is not None and image.shape[1] == 3:
            phi = np.mod(np.arctan2(image[:, 1], image[:, 0]), 2 * math.pi)
            ax.scatter(*hammer(phi, image[:, 2]), s=0.3, c="#999999", alpha=0.4, lw=0)
        outline = np.column_stack(hammer(np.concatenate([np.zeros(50), np.full(50, 2 * math.pi - 1e-9)]),
                                         np.concatenate([np.linspace(-1, 1, 50), np.linspace(1, -1, 50)])))
        ax.add_patch(Polygon(outline, closed=True, fill=False, ec="#444444", lw=1.0))
    elif image is not None and image.shape[1] == 2:
        ax.scatter(image[:, 0], image[:, 1], s=0.3, c="#999999", alpha=0.4, lw=0)
    for s in cells:
        r = s.get("ratio")
        val = -3.0 if s["kind"] == "hole" else (3.0 if not isinstance(r, (int, float))
                                                  else float(np.clip(np.log2(max(r, 1e-9)), -3, 3)))
        style = dict(closed=True, fc=cmap(norm(val)), alpha=0.75, ec=COLOURS[s["kind"]], lw=2.0,
                     hatch=HATCH[s["kind"]])
        if sphere:
            poly = _sphere_polygon(s["box"]["φ"], s["box"][zname])
        else:
            (a, b), (c, d) = s["box"][keys[0]], s["box"][keys[1]]
            poly = np.array([[a, c], [b, c], [b, d], [a, d]])
        ax.add_patch(Polygon(poly, **style))
        cx, cy = poly.mean(axis=0)
        ax.text(cx, cy, f"{_label(s)}\n{_num(s.get('sample'))}/{_num(s.get('pdf'))}", ha="center", va="center",
                fontsize=6.5, color="black")
    for s in shapes:
        if s["kind"] == "fold_pair" and s.get("x"):
            x = np.asarray(s["x"], float)
            if sphere and len(x) == 3:
                px, py = hammer(np.mod(np.arctan2(x[1], x[0]), 2 * math.pi), x[2])
            elif len(x) == 2:
                px, py = x
            else:
                continue
            ax.plot([px], [py], "*", color="#ffd600", mec="black", ms=11)
    if sphere:
        ax.set_xlim(-2.9, 2.9)
        ax.set_ylim(-1.5, 1.5)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.text(0, -1.52, f"Hammer equal-area map: azimuth φ across (0 at left), {zname} up", ha="center",
                va="top", fontsize=7)
    else:
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
    sm = ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="log2(sample mass / pdf mass)", shrink=0.8)
    ax.set_title(title, fontsize=9)
    _save(fig, path)
    return True


def normalisation(path: str, check: dict[str, Any], title: str) -> bool:
    """∫ pdf dμ per param vector with its band (t-quantile × se + 1e-9), or the exact value."""
    ev = check.get("evidence") or {}
    rows = ev.get("param_sets") or []
    k = ev.get("t_quantile")
    pts = [(r.get("integral"), (k or 0) * (r.get("se") or 0) + 1e-9) for r in rows
           if isinstance(r.get("integral"), (int, float))]
    if not pts and isinstance(ev.get("value"), (int, float)):
        pts = [(ev["value"], 0.0)]
    if not pts:
        return False
    fig = Figure(figsize=(5.2, 2.6))
    ax = fig.add_subplot()
    xs = np.arange(len(pts))
    ax.errorbar(xs, [p[0] for p in pts], yerr=[p[1] for p in pts], fmt="o", capsize=4,
                color="#b3261e" if check.get("status") == "FAILED" else "#2e7d32")
    ax.axhline(1.0, color="black", lw=0.8, ls="--")
    ax.set_xticks(xs)
    ax.set_xticklabels([str(i + 1) for i in xs])
    ax.set_xlabel("param vector")
    ax.set_ylabel("∫ pdf dμ")
    ax.set_title(title, fontsize=9)
    _save(fig, path)
    return True
