"""Valid specs that once gave an internal error or a false FAILED: sign() in the transform
(its derivative is 2·DiracDelta, which must not reach an evaluator) and 20-digit decimal
constants (read as the exact rationals they write, so a 50-digit recheck sees no rounding)."""
from __future__ import annotations

from pathlib import Path

import pytest

from isval_sym.prove import ProveOptions, prove_path

SPECS = Path(__file__).resolve().parent / "specs_exact"


def _prove(name: str):
    report = prove_path(str(SPECS / name), ProveOptions())
    assert report.error is None, report.error
    return report


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sign_quadratic.yaml", "decimal_triangle.yaml"])
def test_spec_holds(name: str) -> None:
    report = _prove(name)
    assert report.verdict in ("PROVED", "VERIFIED"), [(c.check, c.status, c.message) for c in report.checks]
    assert {c.check for c in report.checks} >= {"identity", "sign", "normalisation"}


@pytest.mark.slow
def test_decimal_triangle_with_an_irrational_area_holds() -> None:
    assert _prove("decimal_triangle_irrational_area.yaml").verdict in ("PROVED", "VERIFIED")


def test_sign_derivative_has_no_point_mass() -> None:
    from isval_sym.derive import derive
    from isval_sym.spec import load_spec
    import sympy as sp
    d = derive(load_spec(str(SPECS / "sign_quadratic.yaml")))
    assert not d.J.has(sp.DiracDelta) and not d.J.has(sp.Derivative)
    u1 = load_spec(str(SPECS / "sign_quadratic.yaml")).inputs[0]
    assert sp.simplify(d.J[0, 0].subs(u1, sp.Rational(1, 4)) - 2) == 0   # 1 + 2|a| at a = -1/2
