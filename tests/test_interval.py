"""Interval arithmetic (arb branch-and-bound) and the strategies built on it: sound
enclosures, proofs of inequalities, and the refusals (never an equality, never a
near-miss, never where an expression is not real)."""
from __future__ import annotations

import random

import pytest
import sympy as sp
from flint import arb

from isval_sym.budget import Budget
from isval_sym.derive import derive
from isval_sym.model import Measure, Spec, Support
from isval_sym import symbolic
from isval_sym.symbolic import branches, interval, interval_sign
from isval_sym.symbolic.core import make_context

u, v = sp.symbols("u1 u2", positive=True)
g = sp.Symbol("g", positive=True)
x = sp.Symbol("x", real=True)
BOX = interval.initial_box((u,), {})
BOX_G = interval.initial_box((u,), {g: (sp.Rational(1, 10), sp.Rational(9, 10))})
HALF = sp.Rational(1, 2)


def _contains(iv: tuple, val: float) -> bool:
    lo, hi = iv
    lo_ok = (isinstance(lo, float) and lo < 0) or float(lo) <= val + 1e-12 * (1 + abs(val))
    hi_ok = (isinstance(hi, float) and hi > 0) or float(hi) >= val - 1e-12 * (1 + abs(val))
    return lo_ok and hi_ok


@pytest.mark.parametrize("expr", [
    sp.sqrt(-2 * sp.log(u)) * sp.cos(2 * sp.pi * u), sp.erfinv(2 * u - 1), sp.atan(sp.tan(u) / 3),
    (1 + g ** 2 - ((1 - g ** 2) / (1 - g + 2 * g * u)) ** 2) / (2 * g), sp.Abs(u - HALF) * sp.exp(-u / g),
    sp.Max(u, 1 - u) - sp.Min(u, g), u ** g * (1 - u) ** (1 / g), sp.real_root(u - HALF, 3),
])
def test_enclosure_contains_every_sampled_value(expr: sp.Expr) -> None:
    f = interval.compile_expr(expr)
    lam = sp.lambdify((u, g), expr, modules=["mpmath"])
    rnd = random.Random(1)
    for _ in range(40):
        a, b = sorted(rnd.uniform(0.01, 0.99) for _ in range(2))
        ga, gb = sorted(rnd.uniform(0.1, 0.9) for _ in range(2))
        box = {u: (arb(a), arb(b)), g: (arb(ga), arb(gb))}
        enc = f(box)
        for _ in range(5):
            uu, gg = rnd.uniform(a, b), rnd.uniform(ga, gb)
            val = complex(lam(uu, gg))
            assert abs(val.imag) < 1e-12
            assert _contains(enc, val.real), (expr, (a, b), (ga, gb), enc, val)


def test_proves_inequalities_on_the_declared_box() -> None:
    assert interval.nonneg_boxes(u * (1 - u), sp.true, BOX) is not None
    assert interval.nonneg_boxes(sp.exp(-sp.erfinv(2 * u - 1) ** 2), sp.true, BOX) is not None
    assert interval.nonneg_boxes(1 + g ** 2 - 2 * g * (2 * u - 1), sp.true, BOX_G, strict=True) is not None
    assert interval.nonneg_boxes(u - HALF, u > HALF, BOX) is not None


def test_refuses_a_near_identity_off_by_1e_20() -> None:
    """1 - 1e-20 >= 1 is false: no enclosure proves it, however fine the boxes."""
    near = 1 - sp.Rational(1, 10 ** 20) + 0 * u
    assert interval.nonneg_boxes(near - 1, sp.true, BOX) is None
    assert interval.nonneg_boxes(u * (1 - sp.Rational(1, 10 ** 20)) - u, sp.true, BOX) is None
    # and an exact identity is not an inequality it proves strictly
    assert interval.nonneg_boxes(sp.cos(u) ** 2 + sp.sin(u) ** 2 - 1, sp.true, BOX, strict=True) is None


def test_refuses_where_negative_or_not_real() -> None:
    assert interval.nonneg_boxes(u - HALF, sp.true, BOX) is None
    assert interval.nonneg_boxes(1 - g - g * u, sp.true, BOX_G) is None           # < 0 at g = 0.9, u = 1
    assert interval.nonneg_boxes(sp.sqrt(u - HALF), sp.true, BOX) is None         # not real for u < 1/2
    assert interval.nonneg_boxes(sp.log(u - HALF) + 10, sp.true, BOX) is None
    assert interval.nonneg_boxes(sp.Symbol("w") + 1, sp.true, BOX) is None       # no declared range


def test_exact_zero_at_a_branch_boundary_by_monotonicity() -> None:
    """1 - sqrt(2u) vanishes at u = 1/2: proved >= 0 on u < 1/2 (decreasing, exact 0 at the end)."""
    e = 1 - sp.sqrt(2) * sp.sqrt(u)
    assert interval.nonneg_boxes(e, u < HALF, BOX) is not None
    assert interval.nonneg_boxes(-e, u < HALF, BOX) is None


def test_decides_conditions() -> None:
    assert interval.decide_boxes(u ** 2 < 2, BOX) == (True, 1)
    assert interval.decide_boxes(u < HALF, BOX) is None
    assert interval.decide_boxes(sp.And(u < sp.Rational(1, 4), u > sp.Rational(3, 4)), BOX)[0] is False


def _spec(inputs, outputs, transform, pdf, box, params=()) -> Spec:  # noqa: D103
    return Spec(path="<t>", source_sha256="0" * 64, name="t", description="t", inputs=tuple(inputs),
                input_pdf=sp.Integer(1), params=tuple(params), lets=(), outputs=tuple(outputs),
                transform_raw=tuple(transform), transform=tuple(transform), measure=Measure("lebesgue"),
                pdf=pdf, support=Support("box", tuple(box), ()))


def _tent() -> Spec:
    t = sp.Piecewise((-1 + sp.sqrt(2 * u), u < HALF), (1 - sp.sqrt(2 * (1 - u)), True))
    return _spec([u], [x], [t], 1 - sp.Abs(x), [(x, -1, 1)])


def test_branch_resolution_rewrites_abs_per_cell() -> None:
    ctx = make_context(_tent())
    got = branches.resolve(sp.Abs(2 * u - 1) + u, u < HALF, ctx)
    assert got is not None and sp.expand(got[0] - (1 - u)) == 0
    assert branches.resolve(sp.Abs(2 * u - 1), sp.true, ctx) is None              # changes sign on the box


def test_tent_identity_and_sign_proved_by_resolution() -> None:
    spec = _tent()
    d = derive(spec)
    idn = symbolic.prove_identity(spec, d, Budget(8))
    assert idn.status == "PROVED", idn.message
    assert any(br["step"]["kind"] == "resolved" for br in idn.evidence["branches"])
    sg = symbolic.prove_sign(spec, d, Budget(8))
    assert sg.status == "PROVED", sg.message


def test_sign_interval_strategy_records_and_refuses() -> None:
    good = _spec([u], [x], [sp.sqrt(2) * sp.erfinv(2 * u - 1)], sp.exp(-x ** 2 / 2) / sp.sqrt(2 * sp.pi),
                 [(x, -sp.oo, sp.oo)])
    res = symbolic.prove_sign(good, derive(good), Budget(8))
    assert res.status == "PROVED" and "interval arithmetic" in res.message
    assert any(interval_sign.is_method(m) for p in res.evidence["parts"].values() for m in p["by"])
    # a pdf negative on part of the box: never PROVED (the negative search names a point)
    bad = _spec([u], [x], [sp.sqrt(2) * sp.erfinv(2 * u - 1)],
                (x - sp.Rational(1, 10)) * sp.exp(-x ** 2 / 2), [(x, -sp.oo, sp.oo)])
    r2 = symbolic.prove_sign(bad, derive(bad), Budget(8))
    assert r2.status != "PROVED"


# ---------------------------------------------------------------------------- inverse side

def _weibull(pdf_factor=1, lo=0) -> Spec:
    from isval_sym.model import Param
    lam, k = sp.Symbol("lam", positive=True), sp.Symbol("k", positive=True)
    xs = sp.Symbol("x", real=True)
    spec = _spec([u], [xs], [lam * (-sp.log(1 - u)) ** (1 / k)],
                 pdf_factor * k / lam * (xs / lam) ** (k - 1) * sp.exp(-(xs / lam) ** k), [(xs, lo, sp.oo)],
                 params=(Param("lam", lam, sp.Rational(1, 5), sp.Integer(5)), Param("k", k, sp.Rational(1, 2), sp.Integer(5))))
    from dataclasses import replace
    return replace(spec, inverse=(1 - sp.exp(-(xs / lam) ** k),))


def test_inverse_side_proves_weibull_and_replays() -> None:
    from isval_sym.symbolic import inverse_side
    from isval_sym.symbolic.core import Runner
    spec = _weibull()
    ctx = make_context(spec)
    res = inverse_side.prove(spec, ctx, Runner(Budget(20)), Budget(20))
    assert res is not None and res.status == "PROVED" and res.evidence["form"] == "inverse_side"
    again = symbolic.replay_identity(spec, derive(spec), symbolic.identity_steps(res), 60)
    assert again.status == "PROVED", again.message


def test_inverse_side_refuses_wrong_pdf_and_map_leaving_the_box() -> None:
    from isval_sym.symbolic import inverse_side
    from isval_sym.symbolic.core import Runner
    wrong = _weibull(pdf_factor=2)                 # pdf twice the push-forward density
    assert inverse_side.prove(wrong, make_context(wrong), Runner(Budget(20)), Budget(20)) is None
    outside = _weibull(lo=1)                       # T(u) < 1 for small u: not inside the declared box
    assert inverse_side.prove(outside, make_context(outside), Runner(Budget(20)), Budget(20)) is None


def test_min_max_resolution_and_no_monotonicity_across_jumps() -> None:
    ctx = make_context(_tent())
    lo, hi = sp.Rational(1, 4), sp.Rational(3, 4)
    assert branches.resolve(sp.Min(u, 1 + u), sp.true, ctx)[0] == u
    assert branches.resolve(sp.Max(u, 1 + u), sp.true, ctx)[0] == 1 + u
    assert branches.resolve(sp.Min(u, HALF), u < lo, ctx)[0] == u
    assert branches.resolve(sp.Max(u, HALF), u > hi, ctx)[0] == u
    # a jump at u = 1/2 with zero derivative on both sides: never "monotone", never proved >= 0
    step = sp.Piecewise((sp.Integer(1), u < HALF), (sp.Integer(-1), True))
    assert interval.nonneg_boxes(step, sp.true, BOX) is None


def _squaring_with_identity_inverse() -> Spec:
    """T(u) = u² with pdf 1 on [0, 1] (wrong: the density of u² is 1/(2√x)) and a declared
    inverse S(x) = x that is wrong too, but consistent with the pdf in x-coordinates:
    pdf(x)² = S'(x)²·p_in(S(x))² holds identically, and T(cube) ⊂ [0, 1]."""
    from dataclasses import replace
    xs = sp.Symbol("x", real=True)
    return replace(_spec([u], [xs], [u ** 2], sp.Integer(1), [(xs, 0, 1)]), inverse=(xs,))


def test_inverse_side_proof_is_conditional_on_the_inverse_check() -> None:
    """The x-side alone does not prove the identity: S∘T = id is a premise.  With a wrong
    inverse the inverse check fails, and the identity must not stay PROVED."""
    from isval_sym.symbolic import inverse_side
    from isval_sym.symbolic.core import Runner
    from isval_sym.prove import count_premises
    from isval_sym.results import CheckName, CheckResult
    spec = _squaring_with_identity_inverse()
    res = inverse_side.prove(spec, make_context(spec), Runner(Budget(20)), Budget(20))
    assert res is not None and res.status == "PROVED" and res.evidence["premises"] == ["inverse"]
    inv = symbolic.prove_inverse(spec, Budget(20))
    assert inv.status == "FAILED"
    res.evidence["numeric_confirmation"] = {"status": "FAILED", "points": 4096, "precision": "float64"}
    count_premises([res, inv])
    assert res.status == "UNKNOWN" and "inverse FAILED" in res.message
    assert res.evidence["symbolic_conditional"]["unmet_premises"] == ["inverse FAILED"]
    # with the premise PROVED the proof counts, and with the inverse check missing it does not
    ok = inverse_side.prove(spec, make_context(spec), Runner(Budget(20)), Budget(20))
    count_premises([ok, CheckResult(check=CheckName.INVERSE, status="PROVED", method="m", message="")])
    assert ok.status == "PROVED"
    alone = inverse_side.prove(spec, make_context(spec), Runner(Budget(20)), Budget(20))
    alone.evidence["numeric_confirmation"] = {"status": "VERIFIED"}
    count_premises([alone])
    assert alone.status == "VERIFIED" and "inverse not run" in alone.message


def test_prove_never_proves_the_squaring_map_with_a_wrong_inverse(tmp_path) -> None:
    """End to end: whichever route the identity takes, the wrong sampler is FAILED."""
    import yaml
    from isval_sym.prove import ProveOptions, prove_path
    p = tmp_path / "sq.yaml"
    p.write_text(yaml.safe_dump({"name": "sq", "description": "u^2 with a wrong pdf and inverse",
                                 "inputs": ["u"], "output": [{"x": "u**2"}], "measure": "lebesgue",
                                 "pdf": "1", "inverse": {"u": "x"},
                                 "support": {"domain": "box", "box": {"x": [0, 1]}}}, sort_keys=False))
    rep = prove_path(str(p), ProveOptions(proofs="off"))
    assert rep.verdict == "FAILED", rep
    assert {c.check: c.status for c in rep.checks}["identity"] != "PROVED"
