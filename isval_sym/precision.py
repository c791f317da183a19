"""The precision model of an implementation: agreement tolerances and edge probes.

For a precision with machine epsilon eps (2.2e-16 double, 1.19e-7 float) and smallest
normal ``tiny``, two values agree when |a - b| <= RTOL·max(|a|, |b|) + ATOL with
RTOL = 8·sqrt(eps) (the error of a square root of a cancelled difference is ~sqrt(eps))
and ATOL = 64·tiny/eps (below it values are subnormal-range noise).  A point within a
relative ``band`` = 64·eps of the support boundary is round-off, not a finding.
``U_HI`` is the largest value below 1 (the upper edge of [0, 1)).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

EPS = {"float64": float(np.finfo(np.float64).eps), "float32": float(np.finfo(np.float32).eps)}
TINY = {"float64": float(np.finfo(np.float64).tiny), "float32": float(np.finfo(np.float32).tiny)}
# largest value below 1 in each precision: the upper edge of [0, 1)
U_HI = {"float64": 1.0 - 2.0 ** -53, "float32": 1.0 - 2.0 ** -24}


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """Agreement tolerance for one precision (see module doc)."""

    precision: str

    @property
    def eps(self) -> float:
        return EPS[self.precision]

    @property
    def rtol(self) -> float:
        return 8.0 * math.sqrt(self.eps)

    @property
    def atol(self) -> float:
        return 64.0 * TINY[self.precision] / self.eps

    @property
    def band(self) -> float:
        """Relative margin around the support boundary treated as round-off."""
        return 64.0 * self.eps

    def close(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.abs(a - b) <= self.rtol * np.maximum(np.abs(a), np.abs(b)) + self.atol

    def describe(self) -> str:
        return (f"|a-b| <= {self.rtol:.3g}*max(|a|,|b|) + {self.atol:.3g} "
                f"(8*sqrt(eps), 64*tiny/eps; eps={self.eps:.3g}, {self.precision})")
