"""Staged proofs (issue 13): a spec declares intermediate stages, each proved as its own change
of variables (:mod:`isval_sym.symbolic.staged`), and the composition gives the identity.

The showcase is Heitz's visible-hemisphere core (specs/literature/visible_hemisphere_heitz.yaml):
the composed Jacobian does not simplify within the default budget, its two stages do."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import sympy as sp

import cli_each
from isval_sym import certificate, stages, symbolic
from isval_sym.budget import Budget
from isval_sym.derive import derive
from isval_sym.errors import SpecError
from isval_sym.prove import SLICES, ProveOptions, prove_spec
from isval_sym.results import CheckName, Status
from isval_sym.spec import load_spec, load_spec_text
from isval_sym.symbolic import sign as sign_mod
from isval_sym.symbolic.core import drop_real_max, make_context, nonneg_where_real, pull_max_factors

ROOT = Path(__file__).resolve().parents[1]
SHOWCASE = ROOT / "specs" / "literature" / "visible_hemisphere_heitz.yaml"
TEXT = SHOWCASE.read_text()
OFF = ProveOptions(proofs="off")


def _spec(text: str = TEXT):
    return load_spec_text(text, "staged.yaml")


def _mutated(old: str, new: str) -> str:
    assert old in TEXT, old
    return TEXT.replace(old, new)


# -- loading --------------------------------------------------------------------------------
def test_stage_maps_are_the_let_chain_cut_at_each_stage() -> None:
    spec = _spec()
    (st,) = spec.stages
    ins, params = set(spec.inputs), set(spec.param_symbols)
    assert all(e.free_symbols <= ins | params for e in st.map)
    assert all(e.free_symbols <= set(st.coords) | params for e in spec.stage_output)
    # the composition is the spec's map, by construction
    composed = [e.xreplace(dict(zip(st.coords, st.map))) for e in spec.stage_output]
    pt = {spec.inputs[0]: sp.Rational(3, 10), spec.inputs[1]: sp.Rational(7, 10), spec.params[0].symbol: 1}
    for a, b in zip(composed, spec.transform):
        assert abs(complex(sp.N(a.xreplace(pt), 30)) - complex(sp.N(b.xreplace(pt), 30))) < 1e-25


def test_a_stage_spec_is_rescaled_onto_the_unit_cube() -> None:
    spec = _spec()
    first, last = stages.stage_spec(spec, 0), stages.stage_spec(spec, 1)
    assert first.inputs == spec.inputs and first.measure.kind == "lebesgue"
    assert [o.name for o in first.outputs] == ["t1", "t2"]
    assert [v.name for v in last.inputs] == ["t1_unit", "t2_unit"]      # box [-2, 2]: t = -2 + 4 v
    assert last.outputs == spec.outputs and last.measure == spec.measure and last.support == spec.support
    v = last.inputs[0]
    assert sp.simplify(last.input_pdf - 16 * spec.stages[0].pdf) == 0   # vol(B) · p_1
    assert last.transform[1] == 4 * v - 2                                 # y = t1
    assert stages.count(spec) == 2 and stages.describe(spec, 1) == "stage 2 (t1, t2 -> x, y, z)"


PASS = """\
name: pass_through
description: u1 passes through the stage, u2 is warped
inputs: [u1, u2]
let:
  - a: sqrt(u2)
output:
  - x: u1
  - y: a
measure: lebesgue
pdf: 2*y
support:
  domain: box
  box: {x: [0, 1], y: [0, 1]}
stages:
  - coords: [u1, a]
    box: {u1: [0, 1], a: [0, 1]}
    pdf: 2*a
"""


def test_a_coordinate_passed_through_gets_its_own_output_name() -> None:
    spec = _spec(PASS)
    first, last = stages.stage_spec(spec, 0), stages.stage_spec(spec, 1)
    assert first.outputs[0].name == "u1_out" and first.outputs[0] not in first.inputs
    assert [v.name for v in last.inputs] == ["u1", "a"]                   # unit boxes: no rescale
    assert last.input_pdf == 2 * last.inputs[1] and last.transform == tuple(last.inputs)
    # the closed cube's image touches the unit box, so containment (strict) is not proved ...
    res = _identity(PASS)
    assert res.evidence.get("form") != "staged"
    assert any("maps into its box" in t["strategy"] and "not proved" in t["outcome"] for t in res.evidence["tried"])
    # ... and with room it is
    roomy = PASS.replace("box: {u1: [0, 1], a: [0, 1]}", "box: {u1: [-1, 2], a: [-1, 2]}")
    res = _identity(roomy)
    assert res.status == Status.PROVED and res.evidence["form"] == "staged"


@pytest.mark.parametrize("old, new, field", [
    ("coords: [t1, t2]", "coords: [t1]", "stages[0].coords"),
    ("coords: [t1, t2]", "coords: [t1, nosuch]", "stages[0].coords[1]"),
    ("coords: [t1, t2]", "coords: [t1, t1]", "stages[0].coords[1]"),
    ("coords: [t1, t2]\n    box: {t1: [-2, 2], t2: [-2, 2]}", "coords: [t1, ph]\n    box: {t1: [-2, 2], ph: [0, 7]}",
     "output"),                                                            # x uses t2, not a stage coordinate
    ("box: {t1: [-2, 2], t2: [-2, 2]}", "box: {t1: [-2, 2]}", "stages[0].box.t2"),
    ("box: {t1: [-2, 2], t2: [-2, 2]}", "box: {t1: [-th, 2], t2: [-2, 2]}", "stages[0].box.t1"),
    ("box: {t1: [-2, 2], t2: [-2, 2]}", "box: {t1: [2, -2], t2: [-2, 2]}", "stages[0].box.t1"),
    ("box: {t1: [-2, 2], t2: [-2, 2]}", "box: {t1: [-2, 2], t2: [-2, 2], tz: [0, 1]}", "stages[0].box.tz"),
    ("pdf: 2/(pi*(1 + cos(th)))\nexpect", "pdf: 2/(pi*(1 + cos(u1)))\nexpect", "stages[0].pdf"),
    ("    pdf: 2/(pi*(1 + cos(th)))\n", "    pdf: 2/(pi*(1 + cos(th)))\n    measure: lebesgue\n", "stages[0].measure"),
    ("    pdf: 2/(pi*(1 + cos(th)))\n", "    pdf: 2/(pi*(1 + cos(th)))\n  - coords: [rr, ph]\n"
     "    box: {rr: [0, 1], ph: [0, 7]}\n    pdf: 1\n", "stages[1].coords"),  # rr depends on u1 directly
])
def test_bad_stages_are_errors_naming_the_field(old: str, new: str, field: str) -> None:
    with pytest.raises(SpecError) as err:
        _spec(_mutated(old, new))
    assert f": {field}:" in str(err.value)


def test_bad_stages_exit_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(_mutated("coords: [t1, t2]", "coords: [t1, nosuch]"))
    run = cli_each.isval("prove", str(bad))
    assert run.returncode == 2, run.stderr
    line = [ln for ln in run.stderr.splitlines() if "error" in ln][0]
    assert "stages[0].coords[1]" in line and "Traceback" not in run.stderr


def test_the_stages_are_part_of_the_certificate_key() -> None:
    base = certificate.key(_spec())["spec_hash"]
    assert certificate.key(_spec(_mutated("t1: [-2, 2]", "t1: [-3, 3]")))["spec_hash"] != base
    plain = TEXT[:TEXT.index("stages:")] + TEXT[TEXT.index("expect:"):]
    assert certificate.key(_spec(plain))["spec_hash"] != base


# -- proving --------------------------------------------------------------------------------
def test_the_stages_prove_what_the_composed_search_does_not() -> None:
    rep = prove_spec(_spec(), OFF)
    by = {c.check: c for c in rep.checks}
    ident = by["identity"]
    assert ident.status == Status.PROVED and ident.evidence["form"] == "staged"
    assert [s["stage"] for s in ident.evidence["stages"]] == ["stage 1 (u1, u2 -> t1, t2)", "stage 2 (t1, t2 -> x, y, z)"]
    assert "-2 < t1 < 2" in ident.message
    assert any("stage 2: identity on -2 < t1 < 2" in a for a in ident.evidence["assumptions"])
    assert by["sign"].status == Status.PROVED
    assert ident.evidence["numeric_confirmation"]["status"] == Status.VERIFIED
    assert rep.verdict == Status.VERIFIED          # normalisation and coverage stay numeric


def _identity(text: str):
    """The identity search with the default identity budget of ``isval prove``."""
    spec = _spec(text)
    return symbolic.prove_identity(spec, derive(spec), Budget(SLICES[CheckName.IDENTITY] * ProveOptions().timeout))


def test_a_wrong_stage_density_is_not_proved_and_named() -> None:
    # half the warped disk's density: stage 1 alone is off by the constant 2; the sampler is right
    res = _identity(_mutated("pdf: 2/(pi*(1 + cos(th)))\nexpect", "pdf: 1/(pi*(1 + cos(th)))\nexpect"))
    assert res.evidence.get("form") != "staged"     # (the composed search may still prove it)
    note = [t["outcome"] for t in res.evidence["tried"] if t["strategy"] == "stage 1 (u1, u2 -> t1, t2): identity"]
    assert note and "FAILED" in note[0] and "constant" in note[0]


def test_a_wrong_sampler_with_stages_is_never_proved() -> None:
    spec = _spec(_mutated("pdf: 2*Max(0,", "pdf: 3*Max(0,"))
    rep = prove_spec(spec, OFF)
    by = {c.check: c for c in rep.checks}
    assert rep.verdict == Status.FAILED and by["identity"].status == Status.FAILED


def test_a_box_the_stage_leaves_is_not_proved() -> None:
    res = _identity(_mutated("t1: [-2, 2]", "t1: [-1/2, 1/2]"))
    assert res.evidence.get("form") != "staged"
    box = [t for t in res.evidence["tried"] if "maps into its box" in t["strategy"]]
    assert box and "not proved" in box[0]["outcome"]


def test_the_committed_certificate_replays_and_a_tampered_one_fails() -> None:
    spec = load_spec(str(SHOWCASE))
    doc = certificate.load(str(SHOWCASE.parent / ".proofs" / "visible_hemisphere_heitz.json"))
    rec = doc["checks"]["identity"]
    assert rec["form"] == "staged" and len(rec["staged"]) == 2
    assert symbolic.replay_identity(spec, derive(spec), rec, 60).status == Status.PROVED
    short = dict(rec, staged=rec["staged"][:1])
    res = symbolic.replay_identity(spec, derive(spec), short, 60)
    assert res.status == Status.UNKNOWN and "1 stages recorded" in res.message
    bad = json.loads(json.dumps(rec))
    bad["staged"][1]["branches"][0]["step"]["how"] = "det J"
    res = symbolic.replay_identity(spec, derive(spec), bad, 60)
    assert res.status == Status.UNKNOWN and "stage 2" in res.message


# -- the helpers the stages needed ------------------------------------------------------------
def test_max_of_a_root_is_dropped_only_where_it_is_nonnegative_wherever_real() -> None:
    w = sp.Symbol("w", real=True)
    a = sp.Symbol("a", real=True)
    c = sp.Symbol("c", positive=True)
    assert drop_real_max(sp.Max(0, 2 * c * sp.sqrt(w))) == 2 * c * sp.sqrt(w)
    assert drop_real_max(sp.Max(0, a ** 2 * sp.sqrt(w))) == a ** 2 * sp.sqrt(w)
    for keep in (sp.Max(0, -sp.sqrt(w)), sp.Max(0, a * sp.sqrt(w)), sp.Max(0, w), sp.Max(1, sp.sqrt(w))):
        assert drop_real_max(keep) == keep
    assert nonneg_where_real(sp.sqrt(w) / sp.sqrt(1 + w ** 2)) and not nonneg_where_real((w - 1) * sp.sqrt(w))
    assert nonneg_where_real(w * sp.sqrt(w))      # w**(3/2): >= 0 wherever real


def test_sign_factor_by_factor_and_its_refusal() -> None:
    spec = _spec()
    ctx = make_context(spec)
    th = spec.params[0].symbol
    x = sp.Symbol("x", real=True)
    assert sign_mod._factors_job(sp.Max(0, x) / (1 + sp.cos(th)), ctx) == "factors"
    # cos(th) - 1/2 < 0 for th near 1.4: refused, as is a factor with an input in it
    assert sign_mod._factors_job(sp.Max(0, x) * (sp.cos(th) - sp.Rational(1, 2)), ctx) is None
    assert sign_mod._factors_job(sp.Max(0, x) * (spec.inputs[0] - sp.Rational(1, 2)), ctx) is None


# -- stages on the unit sphere (Heitz's whole listing) ------------------------------------------
VNDF = ROOT / "specs" / "literature" / "vndf_ggx_heitz.yaml"
VNDF_TEXT = VNDF.read_text()
NH_PDF = "pdf: 2*Max(0, ax*sin(th)*nhx + cos(th)*nhz)/(pi*(sqrt((ax*sin(th))**2 + cos(th)**2) + cos(th)))"


def _vndf(old: str = "", new: str = ""):
    assert old in VNDF_TEXT, old
    return load_spec_text(VNDF_TEXT.replace(old, new), "vndf.yaml")


def _vndf_identity(old: str = "", new: str = ""):
    spec = _vndf(old, new)
    return symbolic.prove_identity(spec, derive(spec), Budget(SLICES[CheckName.IDENTITY] * ProveOptions().timeout))


def test_a_sphere_stage_is_a_surface_output_then_a_chart_input() -> None:
    spec = _vndf()
    disk, hemi = spec.stages
    assert not disk.on_sphere and hemi.on_sphere and hemi.box == () and len(hemi.coords) == 3
    onto = stages.stage_spec(spec, 1)
    assert onto.measure.kind == "surface" and onto.support.domain == "sphere" and onto.m == 3 and onto.n == 2
    last = stages.stage_spec(spec, 2)
    assert [v.name for v in last.inputs] == ["nhx_zeta", "nhx_phi"]
    v1, v2 = last.inputs
    chart = dict(zip(hemi.coords, (sp.sqrt(1 - (2 * v1 - 1) ** 2) * sp.cos(2 * sp.pi * v2),
                                   sp.sqrt(1 - (2 * v1 - 1) ** 2) * sp.sin(2 * sp.pi * v2), 2 * v1 - 1)))
    assert sp.simplify(last.input_pdf - 4 * sp.pi * hemi.pdf.xreplace(chart)) == 0   # dζ dφ = 4π dv
    assert "nhy = 0, nhx >= 0" in stages.seam(spec, 2) and stages.seam(spec, 1) == ""


@pytest.mark.parametrize("old, new, field", [
    ("    domain: sphere\n", "    domain: torus\n", "stages[1].domain"),
    ("    domain: sphere\n", "    domain: sphere\n    box: {nhx: [-1, 1]}\n", "stages[1].box"),
    ("coords: [nhx, nhy, nhz]", "coords: [nhx, nhy]", "stages[1].coords"),
    ("coords: [nhx, nhy, nhz]\n    domain: sphere\n", "coords: [nhx, nhy, nhz]\n", "stages[1].box"),
])
def test_bad_sphere_stages_are_errors_naming_the_field(old: str, new: str, field: str) -> None:
    with pytest.raises(SpecError) as err:
        _vndf(old, new)
    assert f": {field}:" in str(err.value)


def test_a_sphere_stage_needs_two_inputs() -> None:
    text = (ROOT / "specs" / "uniform_ball.yaml").read_text()
    assert "inputs: [u1, u2, u3]" in text and "stages:" not in text
    let = text[text.index("let:"):].splitlines()[1].split(":")[0].strip(" -")
    with pytest.raises(SpecError) as err:
        load_spec_text(text.replace("expect:", f"stages:\n  - coords: [u1, u2, {let}]\n    domain: sphere\n"
                                    "    pdf: 1\nexpect:"), "ball.yaml")
    assert ": stages[0].domain:" in str(err.value) and "2 inputs" in str(err.value)


def test_heitz_listing_is_proved_stage_by_stage_through_the_sphere() -> None:
    # twice the default budget: the default search needs ~2.7 of the identity's 3.1 CPU s on
    # this host, so at the default budget this is at the edge.  (A pytest worker is not the
    # cause: this call's children took 11.6 CPU s in a plain interpreter, 11.8 s in the suite.)
    rep = prove_spec(_vndf(), ProveOptions(proofs="off", timeout=16.0))
    by = {c.check: c for c in rep.checks}
    ident = by["identity"]
    assert ident.status == Status.PROVED and ident.evidence["form"] == "staged"
    assert [s["stage"] for s in ident.evidence["stages"]] == [
        "stage 1 (u1, u2 -> p1, p2)", "stage 2 (p1, p2 -> nhx, nhy, nhz)", "stage 3 (nhx, nhy, nhz -> x, y, z)"]
    assert "stage 2 maps onto the unit sphere" in ident.message
    assert "seam nhy = 0, nhx >= 0" in ident.message and "almost every u with p_in(u) > 0" in ident.message
    # the listing's guard where(lensq > 0, ...) is settled by the declared ranges, and said so
    assert any("stage 2: where(" in a and "is True" in a for a in ident.evidence["assumptions"])
    assert by["sign"].status == Status.PROVED and by["sign"].evidence["parts"]["pdf"]["by"] == ["x:factors"]
    assert ident.evidence["numeric_confirmation"]["status"] == Status.VERIFIED


def test_a_wrong_density_on_the_sphere_is_not_proved() -> None:
    # the hemisphere's density 3/2 too large: stage 2 and stage 3 are each off by that constant
    res = _vndf_identity(NH_PDF, NH_PDF.replace("pdf: 2*", "pdf: 3*"))
    assert res.evidence.get("form") != "staged"
    note = [t["outcome"] for t in res.evidence["tried"] if t["strategy"].endswith(": identity")]
    assert note and "not proved" in note[0]


def test_a_stage_off_the_sphere_is_not_proved() -> None:
    res = _vndf_identity("  - pz: sqrt(1 - p1**2 - p2**2)", "  - pz: 2*sqrt(1 - p1**2 - p2**2)")
    assert res.evidence.get("form") != "staged"
    onto = [t for t in res.evidence["tried"] if "maps onto the unit sphere" in t["strategy"]]
    assert onto and "not proved" in onto[0]["outcome"]


def test_a_wrong_unstretch_pdf_is_never_proved() -> None:
    # D with the exponent 3 for 2: the stages up to the hemisphere are right, the sampler is not
    spec = _vndf("y**2/ay**2 + z**2)**2*cos(th)", "y**2/ay**2 + z**2)**3*cos(th)")
    rep = prove_spec(spec, OFF)
    by = {c.check: c for c in rep.checks}
    assert rep.verdict == Status.FAILED and by["identity"].status == Status.FAILED


def test_the_vndf_certificate_replays_and_a_tampered_resolution_fails() -> None:
    spec = load_spec(str(VNDF))
    rec = certificate.load(str(VNDF.parent / ".proofs" / "vndf_ggx_heitz.json"))["checks"]["identity"]
    assert rec["form"] == "staged" and len(rec["staged"]) == 3
    assert symbolic.replay_identity(spec, derive(spec), rec, 60).status == Status.PROVED
    step = rec["staged"][2]["branches"][0]["step"]
    assert step["kind"] == "stepwise_resolved"
    bad = json.loads(json.dumps(rec))
    bad["staged"][2]["branches"][0]["step"]["resolved"] = {"kind": "resolved", "variant": "raw", "strategy": "nosuch"}
    res = symbolic.replay_identity(spec, derive(spec), bad, 60)
    assert res.status == Status.UNKNOWN and "stage 3" in res.message


def test_pull_max_factors_moves_only_factors_nonnegative_wherever_real() -> None:
    a, b = sp.symbols("a b", real=True)
    q = sp.Symbol("q", positive=True)
    g = sp.sqrt(a ** 2 + b ** 2 + 1)
    assert pull_max_factors(sp.Max(0, a / g)) == sp.Max(0, a) / g
    assert pull_max_factors(sp.Max(0, -q * a)) == q * sp.Max(0, -a)          # -1 stays inside
    for keep in (sp.Max(0, a * b), sp.Max(0, a - q), sp.Max(1, q * a)):
        assert pull_max_factors(keep) == keep
    # two clamps of the same quantity at different positive scales become one term
    e = pull_max_factors(sp.Max(0, 3 * a / g)) - 3 * pull_max_factors(sp.Max(0, a * q)) / (q * g)
    assert sp.simplify(e) == 0 and len(e.atoms(sp.Max)) <= 1


def test_sign_in_output_coordinates_and_its_refusal() -> None:
    spec = _vndf()
    ctx = make_context(spec)
    x, y, z = spec.outputs
    th = spec.params[2].symbol.xreplace(ctx.base)
    assert sign_mod._x_job(sp.Max(0, x) / sp.cos(th) * (x ** 2 + y ** 2) ** -2, ctx) == "x:factors"
    assert sign_mod._x_job(sp.Max(0, z) * sp.exp(x), ctx) == "x:structural"
    for bad in (sp.Max(0, x) * z, sp.Max(0, x) * (sp.cos(th) - sp.Rational(1, 2)),
                sp.Piecewise((1, z > 0), (0, True))):
        assert sign_mod._x_job(bad, ctx) is None


def test_the_output_coordinate_sign_replays_only_as_recorded() -> None:
    spec = load_spec(str(VNDF))
    rec = certificate.load(str(VNDF.parent / ".proofs" / "vndf_ggx_heitz.json"))["checks"]["sign"]
    assert rec["parts"]["pdf"] == ["x:factors"]
    assert sign_mod.replay_sign(spec, derive(spec), rec, 60).status == Status.PROVED
    wrong = dict(rec, parts=dict(rec["parts"], pdf=["x:structural"]))     # 1/cos(th) needs the param box
    res = sign_mod.replay_sign(spec, derive(spec), wrong, 60)
    assert res.status == Status.UNKNOWN and "x:structural" in res.message


def test_settle_replaces_only_guards_the_box_decides() -> None:
    from dataclasses import replace
    from isval_sym.symbolic.staged import settle
    spec = _vndf()
    sub = stages.stage_spec(spec, 1)
    got, facts = settle(sub)
    assert not any(t.has(sp.Piecewise) for t in got.transform) and facts
    v = sub.inputs[0]
    ax = spec.params[0].symbol
    for cond in (v > sp.Rational(1, 2), ax > sp.Rational(1, 2)):      # changes on the box: left alone
        mixed = tuple(sp.Piecewise((t, cond), (2 * t, True)) for t in got.transform)
        same, none = settle(replace(sub, transform=mixed, transform_raw=mixed))
        assert same.transform == mixed and none == []


def test_tan_as_ratio_rewrites_only_tan_free_of_the_inputs() -> None:
    from isval_sym.symbolic.core import tan_as_ratio
    u = sp.Symbol("u", positive=True)
    th = sp.Symbol("th", positive=True)
    e = sp.tan(th) ** 2 + sp.tan(sp.pi * (u - sp.Rational(1, 2)))
    got = tan_as_ratio(e, (u,))
    assert got == sp.sin(th) ** 2 / sp.cos(th) ** 2 + sp.tan(sp.pi * (u - sp.Rational(1, 2)))
    assert tan_as_ratio(e) == sp.sin(th) ** 2 / sp.cos(th) ** 2 + sp.sin(sp.pi * (u - sp.Rational(1, 2))) \
        / sp.cos(sp.pi * (u - sp.Rational(1, 2)))
