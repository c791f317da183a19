"""Explanation of an identity verdict: J, det(JᵀJ) and the simplified product
sqrt(det JᵀJ)·w·pdf/p_in, as deterministic strings.

Display only, no verdict: ``simplify`` runs under a 2 s limit and falls back to
the unsimplified expressions.
"""
from __future__ import annotations

import sympy as sp

from ..budget import run_limited
from ..derive import Derivation
from ..model import CheckResult, Spec
from .core import sstr


def _explain_job(J: sp.Matrix, g: sp.Expr) -> tuple[str, str]:
    return sstr(sp.simplify(J)), sstr(sp.simplify(g))


def explain(spec: Spec, deriv: Derivation, identity: CheckResult) -> dict[str, str]:
    """J, det(JᵀJ) and the simplified product sqrt(det JᵀJ)·w·pdf/p_in, as sstr strings."""
    st, val = run_limited(_explain_job, deriv.J, deriv.gram_det, timeout=2.0)
    J, g = val if st == "ok" else (sstr(deriv.J), sstr(deriv.gram_det))
    prod = identity.evidence.get("simplified_ratio") if identity.evidence else None
    return {"J": J, "gram_det": g,
            "product": prod if prod is not None else sstr(deriv.ratio),
            "identity": f"{identity.status} ({identity.evidence.get('form', '?')} form)"}
