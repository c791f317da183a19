"""Say *where* a pointwise check fails, and name constant ratios.

Every check that evaluates a per-point predicate (identity residual, finite
differences, pdf comparison, ...) hands its points and a boolean ``bad`` mask
here.  The answer is a JSON-ready dict:

- ``u_cells``: the coarse cells of [0,1)^n (``bins`` per axis, at most 3 axes
  jointly, else per-axis marginals) that contain failures, with the failing
  fraction of each cell;
- ``param_cells``: per-parameter marginal bins of the param box with failures;
- ``bbox``: the bounding box of the failing set in u and param space;
- ``worst``: the worst points by ``score`` with the named values at each.
"""
from __future__ import annotations

import itertools
import math
from fractions import Fraction
from typing import Any, Mapping, Optional, Sequence

import numpy as np


def rounded(v: float, digits: int = 6) -> float:
    """``v`` to ``digits`` significant digits, for stable, readable reports (inf/nan kept)."""
    return float(f"{float(v):.{digits}g}")



def _cells(coords: np.ndarray, bad: np.ndarray, names: Sequence[str],
           lo: np.ndarray, hi: np.ndarray, bins: int) -> list[dict[str, Any]]:
    """Failing fraction per joint cell of the box ``[lo, hi]`` (``bins`` per axis)."""
    if coords.shape[1] == 0:
        return []
    width = np.where(hi > lo, hi - lo, 1.0)
    idx = np.clip(((coords - lo) / width * bins).astype(int), 0, bins - 1)
    out = []
    for cell in itertools.product(range(bins), repeat=coords.shape[1]):
        inside = np.all(idx == np.asarray(cell), axis=1)
        total = int(inside.sum())
        nbad = int((inside & bad).sum())
        if nbad == 0:
            continue
        box = {name: [rounded(lo[k] + width[k] * c / bins), rounded(lo[k] + width[k] * (c + 1) / bins)]
               for k, (name, c) in enumerate(zip(names, cell))}
        out.append({"cell": box, "failing": nbad, "count": total,
                    "fail_fraction": rounded(nbad / total, 4)})
    out.sort(key=lambda c: (-c["fail_fraction"], -c["failing"], str(c["cell"])))
    return out


def localise(u: np.ndarray, bad: np.ndarray, *, u_names: Sequence[str],
             params: Optional[np.ndarray] = None, p_names: Sequence[str] = (),
             p_ranges: Sequence[tuple[float, float]] = (),
             score: Optional[np.ndarray] = None,
             values: Optional[Mapping[str, np.ndarray]] = None,
             bins: int = 4, worst: int = 5) -> dict[str, Any]:
    """Localise the failing set ``bad`` (shape (N,)) of points ``u`` (N, n) x ``params`` (N, P).

    ``score`` ranks the worst points (largest first; default: order of appearance);
    ``values`` maps a name to an (N,) or (N, k) array reported at each worst point.
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    bad = np.asarray(bad, dtype=bool)
    n_pts = len(bad)
    P = np.zeros((n_pts, 0)) if params is None else np.asarray(params, dtype=float).reshape(n_pts, -1)
    out: dict[str, Any] = {"failing": int(bad.sum()), "total": int(n_pts)}
    if not bad.any():
        out.update(u_cells=[], param_cells=[], bbox={}, worst=[])
        return out
    n = u.shape[1]
    if n <= 3:
        out["u_cells"] = _cells(u, bad, u_names, np.zeros(n), np.ones(n), bins)
    else:
        out["u_cells"] = [c for k in range(n) for c in
                          _cells(u[:, [k]], bad, [u_names[k]], np.zeros(1), np.ones(1), bins)]
    pcells = []
    for k, name in enumerate(p_names):
        lo, hi = p_ranges[k]
        pcells += _cells(P[:, [k]], bad, [name], np.array([lo]), np.array([hi]), bins)
    out["param_cells"] = pcells
    bbox = {}
    for k, name in enumerate(u_names):
        bbox[name] = [rounded(u[bad, k].min()), rounded(u[bad, k].max())]
    for k, name in enumerate(p_names):
        bbox[name] = [rounded(P[bad, k].min()), rounded(P[bad, k].max())]
    out["bbox"] = bbox
    idx = np.flatnonzero(bad)
    if score is not None:
        s = np.asarray(score, dtype=float)[idx]
        s = np.where(np.isfinite(s), s, np.inf)
        idx = idx[np.argsort(-s, kind="stable")]
    pts = []
    for i in idx[:worst]:
        pt: dict[str, Any] = {"u": {nm: rounded(u[i, k], 8) for k, nm in enumerate(u_names)}}
        if len(p_names):
            pt["params"] = {nm: rounded(P[i, k], 8) for k, nm in enumerate(p_names)}
        for name, arr in (values or {}).items():
            v = np.asarray(arr)[i]
            pt[name] = [rounded(x, 8) for x in np.ravel(v)] if np.ndim(v) else rounded(v, 8)
        pts.append(pt)
    out["worst"] = pts
    return out


# common decimal/rational stand-ins for pi in code: a pdf written with one of them is off by pi/a
PI_APPROXIMATIONS = (("3.14", 3.14), ("3.1416", 3.1416), ("22/7", 22 / 7), ("3.14159", 3.14159),
                     ("3.1415927", 3.1415927), ("355/113", 355 / 113))


def name_constant(k: float, rel: float = 1e-6) -> Optional[str]:
    """Name ``k`` as ``(p/q) * pi**e`` (q <= 12, |e| <= 2), or as ``(pi/a)**e`` for a common
    approximation ``a`` of pi (3.14, 3.1416, 22/7, ...), when it is one to ``rel``
    (``rel`` is the estimate's own relative precision: a name is never looser than it)."""
    if not math.isfinite(k) or k == 0:
        return None
    for e in (0, 1, -1, 2, -2):
        f = Fraction(k / math.pi ** e).limit_denominator(12)
        if f != 0 and abs(float(f) * math.pi ** e - k) <= rel * abs(k):
            num = "" if f == 1 else (str(f) if f.denominator == 1 or e == 0 else f"({f})")
            if e == 0:
                return str(f)
            if e > 0:
                pi = "pi" if e == 1 else "pi**2"
                return f"{num}*{pi}" if num else pi
            pi = "pi" if e == -1 else "pi**2"
            return f"{num}/{pi}" if num else f"1/{pi}"
    for text, a in PI_APPROXIMATIONS:
        text = f"({text})" if "/" in text else text
        for e, form in ((1, "pi/{a}"), (-1, "{a}/pi"), (2, "(pi/{a})**2"), (-2, "({a}/pi)**2")):
            if abs((math.pi / a) ** e - k) <= rel * abs(k):
                return form.format(a=text) + f" (pi written as {text.strip('()')})"
    return None


NAME_REL_FLOOR = 1e-12


def constant_ratio(ratio: np.ndarray, rel_spread: float = 1e-6,
                   min_points: int = 8) -> Optional[dict[str, Any]]:
    """If the finite, nonzero values of ``ratio = |det J|·pdf/p_in`` are one constant k != 1, describe it.

    The spread test is ``(max - min) <= rel_spread * |median|``; the constant is named
    (``name_constant``) only to its own precision 2·(max − min)/|median| (``name_rel``).  k > 1: the claimed pdf
    is k times the density T actually produces (a missing 1/pi gives k = pi; a k-to-1
    map with a pdf normalised over its image gives k); k < 1: the pdf is too small.
    """
    r = np.asarray(ratio, dtype=float)
    r = r[np.isfinite(r) & (r != 0)]
    if len(r) < min_points:
        return None
    med = float(np.median(r))
    if r.max() - r.min() > rel_spread * abs(med) or abs(med - 1.0) <= rel_spread:
        return None
    # name within the estimate's own precision: the observed spread (never looser than 1e-4)
    prec = min(1e-4, max(NAME_REL_FLOOR, 2.0 * float(r.max() - r.min()) / abs(med)))
    return {"ratio": rounded(med, 10), "named": name_constant(med, rel=prec), "name_rel": prec,
            "meaning": ("the pdf is this factor too large for the density T produces: a missing "
                        "normalisation constant, or a k-to-1 map with a pdf normalised over its image")
            if med > 1 else
            ("the pdf is this factor too small for the density T produces: a wrong "
             "normalisation constant (too large an area/volume)")}
