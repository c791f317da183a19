"""A toy support domain, defined only here: the unit disk x² + y² <= 1 in the plane (area).

Map: r = sqrt(t1), φ = 2π t2, (x, y) = r (cos φ, sin φ), Jacobian π.  Cells: k equal-area
rings (bands of r²) x k sectors of φ.  Unit coordinates: r² and φ/2π (periodic), then
φ mod π over π.  Symbolic integration: the box [-1, 1]² with the relation x² + y² < 1.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np
import sympy as sp

from isval_sym.domains.base import Affine, Angle, Axis, Integration, fmt, fmt_pi
from isval_sym.model import Measure, Spec

TOL = 1e-9


class Disk:
    name = "disk"
    keys: frozenset[str] = frozenset()
    quadrature = "r = sqrt(t1), φ = 2πt2 (plain and smoothstep7-warped t), t scrambled Sobol"
    on_unit_sphere = False

    def check_layout(self, m: int, n: int, measure: Measure, keys: set[str]) -> Optional[tuple[str, str]]:
        if m != 2 or n != 2 or measure.kind != "lebesgue":
            return "support.domain", "disk needs 2 inputs, 2 outputs and measure lebesgue"
        return None

    def dim(self, spec: Spec) -> int:
        return 2

    def from_unit(self, spec: Spec, params: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, phi = np.sqrt(t[:, 0]), 2 * np.pi * t[:, 1]
        return np.column_stack([r * np.cos(phi), r * np.sin(phi)]), np.full(len(t), np.pi)

    def n_cells(self, spec: Spec, k: int) -> int:
        return k * k

    def _polar(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        with np.errstate(all="ignore"):
            r2 = np.sum(x * x, axis=1)
            phi = np.nan_to_num(np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi)) / (2 * np.pi)
            ok = np.isfinite(r2) & (r2 <= 1.0 + TOL)
        return np.clip(np.nan_to_num(r2), 0.0, 1.0), phi, ok

    def cell_of(self, spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray:
        r2, phi, ok = self._polar(x)
        ring = np.clip(np.floor(r2 * k), 0, k - 1).astype(int)
        sector = np.clip(np.floor(phi * k), 0, k - 1).astype(int)
        return np.where(ok, ring * k + sector, -1)

    def cell_names(self, spec: Spec, params: np.ndarray, k: int) -> list[str]:
        return [f"r²∈[{fmt(i / k)},{fmt((i + 1) / k)}), φ∈[{fmt_pi(2 * math.pi * j / k)},"
                f"{fmt_pi(2 * math.pi * (j + 1) / k)})" for i in range(k) for j in range(k)]

    def unit_coords(self, spec: Spec, x: np.ndarray, params: np.ndarray,
                    ok: np.ndarray) -> tuple[np.ndarray, tuple[Axis, ...], int]:
        r2, phi, _ = self._polar(x)
        t = np.column_stack([r2, phi, np.mod(2.0 * phi, 1.0)])
        return t, (Axis("r²", False, Affine(0.0, 1.0)), Axis("φ", True, Angle()),
                   Axis("φ mod π", True, Angle(math.pi))), 2

    def margin(self, spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
        r2 = np.sum(x * x, axis=1)
        return (1.0 - r2) / (2.0 + r2)

    def moment_scale(self, spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
        return lambda theta: np.ones(2)

    def integration(self, spec: Spec) -> Integration:
        x, y = spec.outputs
        return Integration("box", box=((x, sp.Integer(-1), sp.Integer(1)), (y, sp.Integer(-1), sp.Integer(1))),
                           where=(x ** 2 + y ** 2 < 1,))

    def condition(self, spec: Spec) -> sp.Basic:
        x, y = spec.outputs
        return x ** 2 + y ** 2 <= 1

    def describe(self, spec: Spec) -> str:
        return "unit disk x^2 + y^2 <= 1 (area measure)"
