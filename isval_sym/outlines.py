"""The shapes a report's localisation outlines, read from its JSON form (``SpecReport.to_json()``).

Two spaces: ``u`` (the unit input cube; failing u-cells, the bounding box of the failing
points, the worst points, fold pairs u ≠ u' with T(u) = T(u')) and ``support`` (the
coverage cells of the output domain, named like ``z∈[-1,-0.5), φ∈[0,π/2)``, with their
sample-side and pdf-side mass).  A support cell whose sample side is 0 while the pdf
puts mass there is a *hole*; one with sample/pdf >= 1.5 is *multiply covered* (≈ k for a
k-to-1 fold).  Only the JSON is read, so this does not depend on the checks' classes.
"""
from __future__ import annotations

import math
import re
from typing import Any, Optional

MULTIPLE = 1.5
_INTERVAL = re.compile(r"\s*([^,∈]+?)∈\[([^,\]\)]+),([^,\]\)]+)[\)\]]\s*$")


def parse_value(text: str) -> float:
    """A coordinate as the tool prints it: ``-0.5``, ``∞``, ``-∞``, ``π``, ``3π/2``, ``-π/4``."""
    s = text.strip()
    if s in ("∞", "-∞"):
        return math.inf if s == "∞" else -math.inf
    if "π" in s:
        num, _, den = s.partition("/")
        coef = num.replace("π", "")
        k = -1.0 if coef == "-" else (1.0 if coef == "" else float(coef))
        return k * math.pi / (float(den) if den else 1.0)
    return float(s)


def parse_cell_name(name: str) -> Optional[dict[str, list[float]]]:
    """``"x∈[0.5,1), y∈[-0.5,0)"`` -> ``{"x": [0.5, 1.0], "y": [-0.5, 0.0]}``; None if not a box."""
    out: dict[str, list[float]] = {}
    for part in name.split(", "):
        m = _INTERVAL.match(part)
        if not m:
            return None
        try:
            out[m.group(1).strip()] = [parse_value(m.group(2)), parse_value(m.group(3))]
        except ValueError:
            return None
    return out or None


def _support_kind(row: dict[str, Any], over: bool) -> str:
    ratio = row.get("ratio")
    if not over and (row.get("sample") == 0 or ratio == 0):
        return "hole"
    if over and (ratio == "inf" or (isinstance(ratio, (int, float)) and ratio >= MULTIPLE)):
        return "multiply_covered"
    return "over_covered" if over else "under_covered"


def outlines(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Every outlined shape of one report (JSON form), in check order."""
    shapes: list[dict[str, Any]] = []
    for c in report.get("checks") or []:
        where = c.get("where") or {}
        if c.get("status") != "FAILED" or not where:
            continue
        name = c.get("check")
        for cell in where.get("u_cells") or []:
            shapes.append({"check": name, "space": "u", "kind": "u_cell", "box": cell["cell"],
                           "fail_fraction": cell.get("fail_fraction")})
        if where.get("bbox"):
            shapes.append({"check": name, "space": "u", "kind": "bbox", "box": where["bbox"]})
        for pt in where.get("worst") or []:
            if isinstance(pt.get("u"), dict):
                shapes.append({"check": name, "space": "u", "kind": "worst", "u": pt["u"]})
        for pair in where.get("fold_pairs") or []:
            shapes.append({"check": name, "space": "u", "kind": "fold_pair", "u": pair.get("u"),
                           "u_prime": pair.get("u_prime"), "x": pair.get("x")})
        for key, over in (("over_covered", True), ("under_covered", False)):
            for row in where.get(key) or []:
                if row.get("kind") != "cell":
                    continue
                box = parse_cell_name(str(row.get("name", "")))
                if box is None:
                    continue
                shapes.append({"check": name, "space": "support", "kind": _support_kind(row, over),
                               "box": box, "name": row.get("name"), "ratio": row.get("ratio"),
                               "sample": row.get("sample"), "pdf": row.get("pdf")})
    return shapes
