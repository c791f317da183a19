"""Normalisation by the image (symbolic/image_norm.py), the inverse check's new cell
machinery (vacuous pieces by interval arithmetic, cells cut at linear branch points) and the
interval decisions that touch 0 on a boundary: each proves what it should, refuses what it
must, and a tampered certificate does not replay."""
from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
import sympy as sp
from flint import arb

from isval_sym import prove, symbolic
from isval_sym.model import Measure, Spec, Support
from isval_sym.results import CheckName, CheckResult, Status
from isval_sym.spec import load_spec
from isval_sym.symbolic import image_norm, interval
from isval_sym.symbolic.core import make_context

u = sp.Symbol("u1", positive=True)
x = sp.Symbol("x", real=True)
HALF = sp.Rational(1, 2)


def _spec(t: sp.Expr, pdf: sp.Expr, lo, hi, inv: sp.Expr) -> Spec:
    return Spec(path="<t>", source_sha256="0" * 64, name="t", description="t", inputs=(u,),
                input_pdf=sp.Integer(1), params=(), lets=(), outputs=(x,), transform_raw=(t,), transform=(t,),
                measure=Measure("lebesgue"), pdf=pdf, support=Support("box", ((x, lo, hi),), ()), inverse=(inv,))


def test_image_route_proves_gumbel_and_replays() -> None:
    spec = load_spec("specs/literature/gumbel.yaml")
    ctx = make_context(spec)
    why, rec = image_norm.search_job(spec, ctx)
    assert why is None and rec["kind"] == "image"
    assert image_norm.replay_job(spec, ctx, rec) == (None, None)


def test_image_route_refuses_an_image_that_misses_half_the_support() -> None:
    # T(u) = u/2 covers [0, 1/2] only; S(x) = 2x leaves the cube on (1/2, 1]
    spec = _spec(u / 2, sp.Integer(2), 0, 1, 2 * x)
    why, rec = image_norm.search_job(spec, make_context(spec))
    assert rec is None and "maps the support into" in why


def test_image_route_refuses_a_wrong_round_trip() -> None:
    # S(x) = x**2 maps [0, 1] into the cube, but T(S(x)) = x**2 != x
    spec = _spec(u, sp.Integer(1), 0, 1, x ** 2)
    why, rec = image_norm.search_job(spec, make_context(spec))
    assert rec is None and "T(T⁻¹(x)) = x" in why


def test_tampered_image_certificate_does_not_replay() -> None:
    spec = load_spec("specs/literature/gumbel.yaml")
    ctx = make_context(spec)
    _, rec = image_norm.search_job(spec, ctx)
    bad = json.loads(json.dumps(rec))
    bad["round_trip"] = [["vacuous"]]                     # claim the only branch is empty
    assert image_norm.replay_job(spec, ctx, bad)[0] is not None
    res = symbolic.replay_normalisation(spec, bad, 60)
    assert res.status != Status.PROVED


def test_image_proof_counts_only_with_its_premises() -> None:
    res = CheckResult(check=CheckName.NORMALISATION, status=Status.PROVED, method="m", message="",
                      evidence={"requires": ["identity", "sign", "inverse"]})

    def ctx(statuses: dict) -> SimpleNamespace:
        return SimpleNamespace(seen={CheckName(k): CheckResult(check=CheckName(k), status=v, method="", message="")
                                     for k, v in statuses.items()})
    ok = {"identity": Status.PROVED, "sign": Status.PROVED, "inverse": Status.PROVED}
    assert prove._premises_proved(ctx(ok), res)
    assert not prove._premises_proved(ctx(dict(ok, identity=Status.VERIFIED)), res)
    assert not prove._premises_proved(ctx({"identity": Status.PROVED, "sign": Status.PROVED}), res)


def test_inverse_vacuous_pieces_and_linear_cuts_replay_and_refuse_tampering() -> None:
    from isval_sym.budget import Budget
    spec = load_spec("specs/literature/tent.yaml")
    res = symbolic.prove_inverse(spec, Budget(30))
    assert res.status == Status.PROVED, res.message
    rec = symbolic.inverse_steps(res)
    assert rec["linear_cuts"] and len(rec["units"]) == 2      # cells (0, 1/2), (1/2, 1)
    assert symbolic.replay_inverse(spec, rec, 60).status == Status.PROVED
    bad = json.loads(json.dumps(rec))
    bad["units"][0]["steps"] = [["vacuous_interval"]]          # the cell's only piece is not empty
    assert symbolic.replay_inverse(spec, bad, 60).status != Status.PROVED


def test_power_inverse_uses_one_symbol_for_the_param() -> None:
    from isval_sym.budget import Budget
    spec = load_spec("specs/literature/power.yaml")            # n in [0, 8]: renamed positive
    assert symbolic.prove_inverse(spec, Budget(30)).status == Status.PROVED


def test_condition_touching_zero_at_a_boundary_is_decided_and_a_near_miss_is_not() -> None:
    box = {u: (arb(0), arb(1) / 2)}
    # sqrt(2)*sqrt(1/2) - 1 is 0 only at u = 1/2, which arb rounds: the monotone reduction decides it
    assert interval.decide_boxes(sp.sqrt(2) * sp.sqrt(u) - 1 < 0, box) == (True, interval.decide_boxes(
        sp.sqrt(2) * sp.sqrt(u) - 1 < 0, box)[1])
    # u - 1/2 + 1e-20 < 0 fails on (1/2 - 1e-20, 1/2]: never decided True
    got = interval.decide_boxes(u - HALF + sp.Rational(1, 10 ** 20) < 0, box, 4000)
    assert got is None or got[0] is False


def test_interval_rewrites_apply_only_where_proved() -> None:
    from isval_sym.symbolic import ae_rewrite
    box = interval.initial_box((u,), {})
    w = 1 - u ** 2
    assert ae_rewrite.rewrite((w ** 3) ** sp.Rational(1, 3), box) == w        # w > 0 a.e. on [0, 1]
    assert ae_rewrite.rewrite(sp.log(sp.exp(sp.erfinv(2 * u - 1))), box) == sp.erfinv(2 * u - 1)
    # refusals: (u - 1/2)**2 under a square root is |u - 1/2|, not u - 1/2; sqrt(u - 2) is not real
    e = sp.sqrt((u - HALF) ** 2)
    assert ae_rewrite.rewrite(e, box) == e
    f = sp.log(sp.exp(sp.sqrt(u - 2)))
    assert ae_rewrite.rewrite(f, box) == f


def test_resolve_on_box_rewrites_decided_terms_only() -> None:
    from isval_sym.symbolic.branches import resolve_on_box
    box = interval.initial_box((u,), {})
    assert resolve_on_box(sp.Abs(u - 2) + sp.Min(u, 3), box) == 2 - u + u
    e = sp.Abs(u - HALF)                              # changes sign on [0, 1]: left as it is
    assert resolve_on_box(e, box) == e


@pytest.mark.slow
def test_image_route_proves_triangular_on_cells_of_its_branch_point() -> None:
    spec = load_spec("specs/literature/triangular.yaml")     # x < c: cells (0, c), (c, 1)
    ctx = make_context(spec)
    why, rec = image_norm.search_job(spec, ctx)
    assert why is None and "vacuous_cells" in rec["round_trip"][0]
    assert image_norm.replay_job(spec, ctx, rec) == (None, None)
    bad = json.loads(json.dumps(rec))
    bad["round_trip"][0] = ["vacuous_cells"] * len(bad["round_trip"][0])   # the real branch is not empty
    assert image_norm.replay_job(spec, ctx, bad)[0] is not None
