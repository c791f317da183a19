"""The precision model of an implementation: tolerances, bands and edge probes.

Every check of ``check-impl`` (and ``testing.assert_sampler``, manifests) takes its
numbers from one :class:`Tolerance` for the implementation's precision (float32 or
float64), with machine epsilon eps (1.19e-7 float, 2.2e-16 double) and smallest normal
``tiny``:

- agreement of two computations of one value: |a - b| <= RTOL·max(|a|, |b|) + ATOL + c,
  RTOL = 8·sqrt(eps) (the error of a square root of a cancelled difference is ~sqrt(eps)),
  ATOL = 64·tiny/eps, the **underflow floor** (float32: 6.3e-30; a float32 pdf that
  underflows to 0 where the reference is 1e-98..1e-38 is round-off, not a finding), and
  c = COND_C·cond the **conditioning** term of the formula at that point:
  cond = max_k |f(x·(1+eps·s_k), P·(1+eps·r_k)) − f(x, P)| over PERTURBATIONS random
  sign vectors s_k, r_k (the change of the reference formula when its inputs move by one
  rounding of the implementation's precision);
- support membership: a sample with relative margin >= −(BAND + COND_C·cond_margin) is
  inside (BAND = 64·eps; cond_margin the same perturbation of the reference T at u);
- edges: the input cube's edges are probed at u_k ∈ {0, U_HI} with U_HI the largest
  value below 1 in the precision (1 − 2^-24 float, 1 − 2^-53 double).  At an exact
  edge a finite sample off the support by at most EDGE_BOUND = 8·sqrt(eps) (relative
  margin) is a warning (two nearly equal vectors cancel there), beyond it a failure;
- finite differences: base step ``fd.base_step`` (2^-6 float, 2^-11 double), the FD
  tolerance formula of ``fd`` with this eps.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Optional

import numpy as np

PRECISIONS = ("float64", "float32")
EPS = {"float64": float(np.finfo(np.float64).eps), "float32": float(np.finfo(np.float32).eps)}
TINY = {"float64": float(np.finfo(np.float64).tiny), "float32": float(np.finfo(np.float32).tiny)}
# largest value below 1 in each precision: the upper edge of [0, 1)
U_HI = {"float64": 1.0 - 2.0 ** -53, "float32": 1.0 - 2.0 ** -24}
COND_C = 8.0
PERTURBATIONS = 2
FD_STEP = {"float64": 2.0 ** -11, "float32": 2.0 ** -6}   # = fd.base_step (checked in tests)


def from_dtype(*dtypes: Optional[str]) -> str:
    """The precision of arrays an implementation returned: float32 if any is a float of
    at most 4 bytes (float16/float32), else float64."""
    for dt in dtypes:
        if dt is None:
            continue
        d = np.dtype(dt)
        if d.kind == "f" and d.itemsize <= 4:
            return "float32"
    return "float64"


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """The precision model for one precision (see module doc)."""

    precision: str

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be float64 or float32, not {self.precision!r}")

    @property
    def eps(self) -> float:
        return EPS[self.precision]

    @property
    def rtol(self) -> float:
        return 8.0 * math.sqrt(self.eps)

    @property
    def atol(self) -> float:
        """The underflow floor: below it a value is underflow/subnormal noise."""
        return 64.0 * TINY[self.precision] / self.eps

    @property
    def band(self) -> float:
        """Relative margin around the support boundary treated as round-off."""
        return 64.0 * self.eps

    @property
    def edge_bound(self) -> float:
        """Relative distance off the support accepted (as a warning) at an exact input edge."""
        return 8.0 * math.sqrt(self.eps)

    @property
    def u_hi(self) -> float:
        return U_HI[self.precision]

    @property
    def fd_step(self) -> float:
        return FD_STEP[self.precision]

    def close(self, a: np.ndarray, b: np.ndarray, cond: Optional[np.ndarray] = None) -> np.ndarray:
        """|a - b| <= rtol·max(|a|,|b|) + atol + COND_C·cond (elementwise)."""
        with np.errstate(all="ignore"):
            lim = self.rtol * np.maximum(np.abs(a), np.abs(b)) + self.atol
            if cond is not None:
                lim = lim + COND_C * np.where(np.isfinite(cond), cond, 0.0)
            return np.abs(a - b) <= lim

    def perturbations(self, shape: tuple[int, ...], seed: int) -> list[np.ndarray]:
        """PERTURBATIONS relative factors 1 + eps·s (s random signs) of ``shape``."""
        rng = np.random.default_rng(seed)
        return [1.0 + self.eps * rng.choice((-1.0, 1.0), size=shape) for _ in range(PERTURBATIONS)]

    def conditioning(self, f: Callable[[np.ndarray, np.ndarray], np.ndarray], a: np.ndarray,
                     P: np.ndarray, seed: int = 0, value: Optional[np.ndarray] = None,
                     clip: Optional[tuple[float, float]] = None) -> np.ndarray:
        """max_k |f(a·(1+eps·s_k), P·(1+eps·r_k)) − f(a, P)| (N,) or (N, m) -> (N,):
        how much the formula f moves when its inputs move by one rounding."""
        a = np.asarray(a, dtype=float)
        P = np.asarray(P, dtype=float)
        with np.errstate(all="ignore"):
            f0 = np.asarray(f(a, P), dtype=float) if value is None else value
            out = np.zeros(len(a))
            for da, dp in zip(self.perturbations(a.shape, seed), self.perturbations(P.shape, seed + 1)):
                ap = a * da
                if clip is not None:
                    ap = np.clip(ap, clip[0], clip[1])
                d = np.abs(np.asarray(f(ap, P * dp), dtype=float) - f0)
                if d.ndim > 1:
                    d = d.max(axis=tuple(range(1, d.ndim)))
                out = np.fmax(out, d)
        return np.where(np.isfinite(out), out, 0.0)

    def round_inputs(self, u: np.ndarray) -> np.ndarray:
        """u as the implementation sees it: rounded to the precision, kept in [0, U_HI]."""
        if self.precision == "float64":
            return np.asarray(u, dtype=float)
        return np.clip(np.asarray(u, dtype=np.float32).astype(float), 0.0, self.u_hi)

    def round_params(self, P: np.ndarray) -> np.ndarray:
        if self.precision == "float64":
            return np.asarray(P, dtype=float)
        return np.asarray(P, dtype=np.float32).astype(float)

    def describe(self) -> str:
        return (f"|a-b| <= {self.rtol:.3g}*max(|a|,|b|) + {self.atol:.3g} + {COND_C:g}*cond "
                f"(8*sqrt(eps), underflow floor 64*tiny/eps, cond = change of the spec formula "
                f"under {PERTURBATIONS} input roundings; eps={self.eps:.3g}, {self.precision})")

    def model(self) -> dict[str, Any]:
        """The whole model, for the evidence (JSON and table)."""
        return {"precision": self.precision, "eps": self.eps, "rtol": self.rtol,
                "underflow_floor": self.atol, "conditioning": f"{COND_C:g} * max over {PERTURBATIONS} "
                "input perturbations by eps of |change of the spec formula|",
                "support_band": self.band, "edge_bound": self.edge_bound,
                "edge_probe_high": self.u_hi, "fd_step": self.fd_step}

    def summary(self) -> str:
        """One line for the table."""
        return (f"{self.precision}: eps {self.eps:.3g}, rtol {self.rtol:.3g}, underflow floor "
                f"{self.atol:.3g}, support band {self.band:.3g}, edge bound {self.edge_bound:.3g}, "
                f"edge probe 1-2^-{24 if self.precision == 'float32' else 53}, FD step {self.fd_step:g}")
