"""The unit sphere S² in R³ (outputs x, y, z in that order) with its area measure.

Map: ``z = 1 - 2 t1, φ = 2π t2, (x, y) = sqrt(1 - z²) (cos φ, sin φ)``, Jacobian 4π
(area-preserving up to that constant).  Cells: ``k`` equal-area z-bands x ``k``
φ-sectors, ``φ = atan2(y, x) mod 2π``; ``cell = band * k + sector``, bands counted
upward from z = -1.  A point is on the sphere when ``| |x| - 1 | <= TOL``.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np
import sympy as sp

from ..model import Measure, Spec
from .base import Affine, Angle, Axis, Integration, fmt, fmt_pi

TOL = 1e-6


class Sphere:
    name = "sphere"
    keys: frozenset[str] = frozenset()
    quadrature = "z = 1-2t1, φ = 2πt2; t = v (plain) and t = smoothstep7(v) (warped), v scrambled Sobol"
    on_unit_sphere = True

    def check_layout(self, m: int, n: int, measure: Measure, keys: set[str]) -> Optional[tuple[str, str]]:
        if m != 3 or measure.kind != "surface":
            return "support.domain", "sphere needs 3 output coordinates and measure surface"
        return None

    def dim(self, spec: Spec) -> int:
        return 2

    def from_unit(self, spec: Spec, params: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = 1.0 - 2.0 * t[:, 0]
        phi = 2.0 * np.pi * t[:, 1]
        r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        return np.column_stack([r * np.cos(phi), r * np.sin(phi), z]), np.full(len(t), 4.0 * np.pi)

    def n_cells(self, spec: Spec, k: int) -> int:
        return k * k

    def cell_of(self, spec: Spec, x: np.ndarray, params: np.ndarray, k: int) -> np.ndarray:
        with np.errstate(all="ignore"):
            r = np.sqrt(np.sum(x * x, axis=1))
            ok = np.isfinite(r) & (np.abs(r - 1.0) <= TOL)
            z = np.nan_to_num(np.clip(x[:, 2] / np.where(ok, r, 1.0), -1.0, 1.0))
            phi = np.nan_to_num(np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi))
        band = np.clip(np.floor((z + 1.0) / 2.0 * k), 0, k - 1).astype(int)
        sector = np.clip(np.floor(phi / (2 * np.pi) * k), 0, k - 1).astype(int)
        return np.where(ok, band * k + sector, -1)

    def cell_names(self, spec: Spec, params: np.ndarray, k: int) -> list[str]:
        zn = spec.outputs[2].name
        return [f"{zn}∈[{fmt(-1 + 2 * i / k)},{fmt(-1 + 2 * (i + 1) / k)}), "
                f"φ∈[{fmt_pi(2 * math.pi * j / k)},{fmt_pi(2 * math.pi * (j + 1) / k)})"
                for i in range(k) for j in range(k)]

    def unit_coords(self, spec: Spec, x: np.ndarray, params: np.ndarray,
                    ok: np.ndarray) -> tuple[np.ndarray, tuple[Axis, ...], int]:
        """(z+1)/2 and φ/2π (periodic), then φ mod π over π (opposite sector pairs)."""
        with np.errstate(all="ignore"):
            r = np.sqrt(np.sum(x * x, axis=1))
            z = np.clip(x[:, 2] / np.where(ok, r, 1.0), -1.0, 1.0)
            phi = np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * np.pi) / (2 * np.pi)
        t = np.column_stack([(z + 1.0) / 2.0, phi, np.mod(2.0 * phi, 1.0)])
        axes = (Axis(spec.outputs[2].name, False, Affine(-1.0, 2.0)), Axis("φ", True, Angle()),
                Axis("φ mod π", True, Angle(math.pi)))
        return t, axes, 2

    def margin(self, spec: Spec, x: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
        """Inside (+inf) within ``band`` of |x| = 1, else -| |x| - 1 |."""
        dev = np.abs(np.sqrt(np.sum(x * x, axis=1)) - 1.0)
        return np.where(dev <= band, np.inf, -dev)

    def moment_scale(self, spec: Spec) -> Callable[[np.ndarray], np.ndarray]:
        return lambda theta: np.ones(spec.m)

    def integration(self, spec: Spec) -> Integration:
        return Integration("sphere")

    def condition(self, spec: Spec) -> sp.Basic:
        return sp.true

    def describe(self, spec: Spec) -> str:
        return "unit sphere S^2 in R^3 (area measure)"
