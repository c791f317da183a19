"""Multi-lobe samplers: spec syntax and validation, the reduction to branch specs, prove and check-impl."""
from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

import cli_each
from isval_sym.errors import SpecError
from isval_sym.mixture import Mixture, branch_spec, cumulative, flat_spec
from isval_sym.prove import ProveOptions, prove_path
from isval_sym.spec import load_spec, load_spec_text

ROOT = Path(__file__).resolve().parents[1]
MIX = ROOT / "specs" / "mixtures"
IMPLS = ROOT / "tests" / "impls" / "mixtures"

ONE_D = """\
name: one_d
description: two lobes on [0, 1)
inputs: [u]
select:
  input: u
  remap: t
  branches:
    - label: linear
      weight: 1/2
      output:
        - x: t
      pdf: 1/2
    - label: sqrt
      weight: 1/2
      output:
        - x: sqrt(t)
      pdf: x
output: [x]
measure: lebesgue
pdf: 1/2 + x
support:
  domain: box
  box: {x: [0, 1]}
"""

FAST = ProveOptions(timeout=4.0, points=1024, normalisation_points=2 ** 10, coverage_points=2 ** 10,
                    inverse_points=512, mass_points=2 ** 10, proofs="off")


def _with(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


# -- syntax and validation ----------------------------------------------------------------
def test_select_spec_loads_and_reduces_to_branch_specs() -> None:
    mix = load_spec_text(ONE_D, "one_d.yaml")
    assert isinstance(mix, Mixture)
    assert [str(b.label) for b in mix.branches] == ["linear", "sqrt"]
    assert cumulative(mix) == [0, sp.Rational(1, 2), 1]
    b2 = branch_spec(mix, 1)
    (t,) = b2.inputs
    assert str(t) == "t" and b2.input_pdf == sp.Rational(1, 2) and b2.pdf == b2.outputs[0]
    assert b2.transform == (sp.sqrt(t),)
    flat = flat_spec(mix)
    (u,) = flat.inputs
    assert flat.transform[0].subs(u, sp.Rational(1, 4)) == sp.Rational(1, 2)          # 2u on u < 1/2
    assert flat.transform[0].subs(u, sp.Rational(5, 8)) == sp.sqrt(sp.Rational(1, 4))  # sqrt(2u - 1)


def test_raw_selector_in_a_branch_is_substituted_not_rescaled() -> None:
    mix = load_spec_text(_with(ONE_D, "- x: sqrt(t)", "- x: sqrt(u)"), "raw.yaml")
    (t,) = branch_spec(mix, 1).inputs
    assert branch_spec(mix, 1).transform == (sp.sqrt(sp.Rational(1, 2) + t / 2),)


BAD = [
    ("weight uses the selector", _with(ONE_D, "weight: 1/2\n      output:\n        - x: t\n",
                                       "weight: u\n      output:\n        - x: t\n"), "select.branches[0].weight"),
    ("negative weight", _with(ONE_D, "weight: 1/2\n      output:\n        - x: sqrt", "weight: -1/2\n      output:\n        - x: sqrt"),
     "select.branches[1].weight"),
    ("unknown branch key", _with(ONE_D, "- label: linear", "- label: linear\n      colour: red"),
     "select.branches[0].colour"),
    ("selector not an input", _with(ONE_D, "  input: u\n", "  input: v\n"), "select.input"),
    ("select and preimages", ONE_D + "preimages: {input: u, branches: []}\n", "select"),
    ("wrong output name", _with(ONE_D, "- x: sqrt(t)", "- y: sqrt(t)"), "select.branches[1].output[0]"),
    ("branch pdf uses an input", _with(ONE_D, "pdf: x\n", "pdf: t\n"), "select.branches[1].pdf"),
    ("selector used without remap", _with(ONE_D, "  remap: t\n", "").replace("- x: t", "- x: u*v")
     .replace("sqrt(t)", "sqrt(v)").replace("inputs: [u]", "inputs: [u, v]"), "select.branches[0].output"),
    ("consumed selector leaves too few inputs", _with(ONE_D, "  remap: t\n", ""), "output"),
    ("missing referenced spec", _with(ONE_D, "      output:\n        - x: sqrt(t)\n      pdf: x\n",
                                      "      spec: nowhere.yaml\n"), "select.branches[1].spec"),
    ("duplicate labels", _with(ONE_D, "label: sqrt", "label: linear"), "select.branches"),
    ("label not an identifier", _with(ONE_D, "label: sqrt", "label: 'sq rt'"), "select.branches[1].label"),
]


@pytest.mark.parametrize("text,field", [(t, f) for _, t, f in BAD], ids=[d for d, _, _ in BAD])
def test_bad_mixture_names_file_and_field(text: str, field: str) -> None:
    with pytest.raises(SpecError) as err:
        load_spec_text(text, "bad.yaml")
    assert err.value.file == "bad.yaml"
    assert err.value.field == field, str(err.value)


def test_branch_lets_are_local_to_their_branch() -> None:
    text = (_with(ONE_D, "      output:\n        - x: t\n", "      let:\n        - r: t\n      output:\n        - x: r\n")
            .replace("      output:\n        - x: sqrt(t)\n", "      let:\n        - r: sqrt(t)\n      output:\n        - x: r\n"))
    mix = load_spec_text(text, "lets.yaml")
    assert [b.transform for b in mix.branches] == [(mix.remap,), (sp.sqrt(mix.remap),)]
    with pytest.raises(SpecError) as err:   # but not a top-level name
        load_spec_text(text.replace("- r: sqrt(t)", "- u: sqrt(t)"), "lets.yaml")
    assert err.value.field == "select.branches[1].let.u"


def test_referenced_branch_binds_params_and_checks_ranges(tmp_path: Path) -> None:
    mix = load_spec(str(MIX / "diffuse_ggx.yaml"))
    assert isinstance(mix, Mixture)
    ggx = mix.branches[1]
    assert ggx.source is not None and ggx.source.endswith("ggx_isotropic.yaml")
    assert {str(s) for s in ggx.contribution.free_symbols} == {"alpha", "z"}
    text = (MIX / "diffuse_ggx.yaml").read_text().replace("bind: {alpha: alpha}", "bind: {alpha: 2}")
    (tmp_path / "m.yaml").write_text(text.replace("../", str(MIX.parent) + "/"))
    with pytest.raises(SpecError) as err:
        load_spec(str(tmp_path / "m.yaml"))
    assert err.value.field == "select.branches[1].bind.alpha"
    (tmp_path / "m.yaml").write_text(text.replace("../", str(MIX.parent) + "/").replace("bind: {alpha: 2}", ""))
    with pytest.raises(SpecError, match="no value for ggx_isotropic's param 'alpha'"):
        load_spec(str(tmp_path / "m.yaml"))


def test_a_branch_may_not_refer_to_a_mixture(tmp_path: Path) -> None:
    a = tmp_path / "a.yaml"
    a.write_text(_with(ONE_D, "      output:\n        - x: sqrt(t)\n      pdf: x\n", "      spec: a.yaml\n"))
    with pytest.raises(SpecError, match="not to another mixture") as err:
        load_spec(str(a))
    assert err.value.field == "select.branches[1].spec"


def test_preimages_spec_has_interval_branches() -> None:
    mix = load_spec(str(MIX / "hemisphere_folded_two_to_one.yaml"))
    assert isinstance(mix, Mixture) and mix.kind == "preimages"
    assert [b.weight for b in mix.branches] == [sp.Rational(1, 2), sp.Rational(1, 2)]
    t = mix.remap
    assert branch_spec(mix, 1).transform[2] == 1 - branch_spec(mix, 1).inputs[0]
    assert t in branch_spec(mix, 1).inputs


# -- prove ----------------------------------------------------------------------------------
def _failing(report, check: str):
    return [c for c in report.checks if c.check == check and c.status == "FAILED"]


def test_correct_one_sample_mixture_holds(tmp_path: Path) -> None:
    p = tmp_path / "one_d.yaml"
    p.write_text(ONE_D)
    # asserts a fresh search succeeds: its budget is CPU time, so load does not change it
    rep = prove_path(str(p), FAST)
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]
    ident = [c for c in rep.checks if c.check == "identity"]
    assert len(ident) == 2 and all(c.status == "PROVED" for c in ident)
    assert {c.evidence["branch"] for c in ident} == {"branch 1 (linear)", "branch 2 (sqrt)"}


def test_the_same_sampler_as_one_map_fails_the_identity(tmp_path: Path) -> None:
    p = tmp_path / "single.yaml"
    p.write_text("name: single\ndescription: d\ninputs: [u]\noutput:\n  - x: where(u < 1/2, 2*u, sqrt(2*u - 1))\n"
                 "measure: lebesgue\npdf: 1/2 + x\nsupport:\n  domain: box\n  box: {x: [0, 1]}\n")
    assert prove_path(str(p), FAST).verdict == "FAILED"


def test_remap_not_rescaled_fails_in_the_named_branch(tmp_path: Path) -> None:
    p = tmp_path / "raw.yaml"
    p.write_text(_with(ONE_D, "- x: sqrt(t)", "- x: sqrt(u)"))
    rep = prove_path(str(p), FAST)
    assert rep.verdict == "FAILED"
    (bad,) = _failing(rep, "identity")
    assert bad.where["branch"] == "branch 2 (sqrt)" and bad.message.startswith("branch 2 (sqrt)")
    assert bad.where["constant_ratio"]["ratio"] == pytest.approx(0.5)


def test_weights_not_summing_and_single_lobe_pdf_fail_their_checks(tmp_path: Path) -> None:
    p = tmp_path / "w.yaml"
    p.write_text(_with(ONE_D, "weight: 1/2\n      output:\n        - x: sqrt", "weight: 1/3\n      output:\n        - x: sqrt"))
    rep = prove_path(str(p), FAST)
    (bad,) = _failing(rep, "weights")
    assert "5/6" in bad.message
    p.write_text(_with(ONE_D, "pdf: 1/2 + x", "pdf: 2*x"))
    rep = prove_path(str(p), FAST)
    (bad,) = _failing(rep, "mixture-pdf")
    assert "branch 2 (sqrt)'s density alone" in bad.message


def test_negative_contribution_fails_mixture_pdf(tmp_path: Path) -> None:
    """q_1 = 1/2 - (x - 1/2)·4 is negative near x = 1: pdf = Σ q_i alone would not see it."""
    p = tmp_path / "neg.yaml"
    p.write_text(_with(ONE_D, "      pdf: 1/2\n", "      pdf: 1/2 - 4*(x - 1/2)\n").replace("pdf: 1/2 + x", "pdf: 1/2 - 3*x + 2"))
    rep = prove_path(str(p), FAST)
    (bad,) = _failing(rep, "mixture-pdf")
    assert bad.where["branch"] == "branch 1 (linear)" and "negative" in bad.message


# -- check-impl -------------------------------------------------------------------------------
def _check(spec: str, **kw):
    from isval_sym.impl import check_impl
    return check_impl(str(MIX / spec), points=2 ** 12, fd_points=2 ** 12, normalisation_points=2 ** 12,
                      coverage_points=2 ** 12, **kw)


def test_correct_c_mixture_passes() -> None:
    rep = _check("mis_cosine_uniform.yaml", c=str(IMPLS / "mis_cosine_uniform.c"))
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]
    sc = [c for c in rep.checks if c.check == "self-consistency"]
    assert [c.evidence["branch"] for c in sc] == ["branch 1 (cosine)", "branch 2 (uniform)"]


def test_single_lobe_pdf_mutant_is_named() -> None:
    rep = _check("mis_cosine_uniform.yaml", py=str(IMPLS / "mutants" / "mis_single_lobe_pdf.py"))
    assert rep.verdict == "FAILED"
    (bad,) = _failing(rep, "pdf-vs-reference")
    assert "branch 1 (cosine)'s density alone" in bad.message


CORRECT = [("mis_cosine_uniform.yaml", "mis_cosine_uniform_f.c", True),
           ("mis_cosine_uniform.yaml", "mis_cosine_uniform.py", False),
           ("mis_cosine_uniform.yaml", "mis_cosine_uniform_f32.py", False),
           ("diffuse_ggx.yaml", "diffuse_ggx.c", False),
           ("diffuse_ggx.yaml", "diffuse_ggx_f.c", True),
           ("fresnel_reflect_transmit.yaml", "fresnel_reflect_transmit.py", False)]


@pytest.mark.slow
@pytest.mark.parametrize("spec,impl,flt", CORRECT, ids=[i for _, i, _ in CORRECT])
def test_correct_mixture_implementations_pass(spec: str, impl: str, flt: bool) -> None:
    kind = "py" if impl.endswith(".py") else "c"
    rep = _check(spec, **{kind: str(IMPLS / impl)}, use_float=flt)
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]
    assert rep.precision["precision"] == ("float32" if flt or impl.endswith("_f32.py") else "float64")
    # named as check-impl names it for a single-map spec (it printed "(None)")
    assert rep.precision["source"] == (("C float ABI" if flt else "C double ABI") if kind == "c" else
                                       "auto: dtype of the arrays the implementation returns")


MUTANTS = {"mis_single_lobe_pdf": "pdf-vs-reference", "mis_selection_probability_forgotten": "pdf-vs-reference",
           "mis_remap_not_rescaled": "self-consistency", "mis_weights_not_summing": "self-consistency"}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MUTANTS))
@pytest.mark.parametrize("ext", ["c", "py"])
def test_mixture_mutants_fail(name: str, ext: str) -> None:
    rep = _check("mis_cosine_uniform.yaml", **{ext: str(IMPLS / "mutants" / f"{name}.{ext}")})
    assert rep.verdict == "FAILED"
    assert _failing(rep, MUTANTS[name]), [(c.check, c.status) for c in rep.checks]
    assert _failing(rep, "coverage")


@pytest.mark.slow
def test_cli_prove_mixture_dir_exit_code(tmp_path: Path) -> None:
    res = cli_each.isval("prove", str(MIX / "two_lobe_interval.yaml"), "--quiet", "--json", timeout=120, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert '"mixture-pdf"' in res.stdout


# -- gen ------------------------------------------------------------------------------------------
def test_generated_numpy_mixture_passes_check_impl() -> None:
    """The generated whole sampler (numpy) is a correct mixture implementation."""
    gen = ROOT / "generated"
    rep = _check("mis_cosine_uniform.yaml", py=str(gen / "numpy" / "mixtures" / "mis_cosine_uniform.py"))
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]


@pytest.mark.slow
def test_generated_c_mixture_passes_check_impl(tmp_path: Path) -> None:
    """The generated whole sampler (C double) is a correct mixture implementation."""
    gen = ROOT / "generated"
    wrap = tmp_path / "w.c"
    wrap.write_text(f'#include "{gen / "c" / "mixtures" / "two_lobe_interval.h"}"\n'
                    "void s(const double *u, const double *p, double *x) { two_lobe_interval_sample(u, p, x); }\n"
                    "double f(const double *x, const double *p) { return two_lobe_interval_pdf(x, p); }\n")
    rep = _check("two_lobe_interval.yaml", c=str(wrap), sample="s", pdf="f")
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]


def test_generated_branch_file_is_the_branch(tmp_path: Path) -> None:
    """<name>__<label>.py samples branch i from its own inputs and returns q_i as its pdf."""
    import importlib.util
    import numpy as np
    path = ROOT / "generated" / "numpy" / "mixtures" / "two_lobe_interval__sqrt.py"
    spec = importlib.util.spec_from_file_location("b", path)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    t = np.linspace(0.01, 0.99, 9)[:, None]
    x = mod.sample(t)
    assert np.allclose(x[:, 0], np.sqrt(t[:, 0])) and np.allclose(mod.pdf(x), x[:, 0])
    assert "Multi-lobe sampler" in (path.parent / "two_lobe_interval.py").read_text()


PARAM_WEIGHT = (ONE_D.replace("inputs: [u]\n", "inputs: [u]\nparams:\n  k: [0.25, 0.75]\n")
                .replace("weight: 1/2\n      output:\n        - x: t\n      pdf: 1/2",
                         "weight: k\n      output:\n        - x: t\n      pdf: k\n      inverse: {t: x}")
                .replace("weight: 1/2\n      output:\n        - x: sqrt(t)\n      pdf: x",
                         "weight: 1 - k\n      output:\n        - x: sqrt(t)\n      pdf: 2*(1 - k)*x\n"
                         "      inverse: {t: x**2}")
                .replace("pdf: 1/2 + x", "pdf: k + 2*(1 - k)*x"))


PARAM_WEIGHT_IMPL = """
import numpy as np


def sample(u, params):
    s, k = u[:, 0], params[:, 0]
    first = s < k
    t = np.where(first, s / k, (s - k) / (1 - k))
    x = np.where(first, t, np.sqrt(np.maximum(t, 0.0)){mutation})
    return x[:, None], k + 2 * (1 - k) * x


def pdf(x, params):
    k = params[:, 0]
    return k + 2 * (1 - k) * x[:, 0]
"""


def test_param_dependent_weights_prove_and_check_impl(tmp_path: Path) -> None:
    """Weights w = k, 1 - k depending on a param: prove, and check-impl's per-branch FD with the
    input density w(params) of the branch inputs; a remap not rescaled on branch 2 is FAILED there."""
    p = tmp_path / "k.yaml"
    p.write_text(PARAM_WEIGHT)
    rep = prove_path(str(p), FAST)
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]
    assert not any(c.status == "INFO" and c.check == "coverage" for c in rep.checks)
    good, bad = tmp_path / "good.py", tmp_path / "bad.py"
    good.write_text(PARAM_WEIGHT_IMPL.format(mutation=""))
    bad.write_text(PARAM_WEIGHT_IMPL.format(mutation="").replace(
        "np.sqrt(np.maximum(t, 0.0))", "np.sqrt(np.maximum(s, 0.0))"))
    rep = _check(str(p), py=str(good))
    assert rep.verdict == "VERIFIED", [(c.check, c.status, c.message) for c in rep.checks]
    rep = _check(str(p), py=str(bad))
    assert rep.verdict == "FAILED"
    failed = [c for c in rep.checks if c.check == "self-consistency" and c.status == "FAILED"]
    assert failed and all(c.evidence.get("branch") == "branch 2 (sqrt)" for c in failed), \
        [(c.check, c.status, c.message) for c in rep.checks]


@pytest.mark.slow
def test_manifest_checks_a_mixture_entry(tmp_path: Path) -> None:
    man = tmp_path / "m.yaml"
    man.write_text("implementations:\n"
                   f"  - spec: {MIX / 'mis_cosine_uniform.yaml'}\n    c: {IMPLS / 'mis_cosine_uniform.c'}\n"
                   f"  - spec: {MIX / 'mis_cosine_uniform.yaml'}\n"
                   f"    py: {IMPLS / 'mutants' / 'mis_single_lobe_pdf.py'}\n"
                   "    expect: {verdict: FAILED, check: pdf-vs-reference}\n")
    res = cli_each.isval("check-impl", "--manifest", str(man), "--no-cache", "--quiet", "--points", "4096",
                         timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]


def test_docs_worked_example_loads() -> None:
    text = (ROOT / "docs" / "spec-format.md").read_text()
    block = text.split("### Worked example: two lobes on [0, 1)")[1].split("```yaml\n")[1].split("```")[0]
    mix = load_spec_text(block, "doc.yaml")
    assert isinstance(mix, Mixture) and [b.label for b in mix.branches] == ["linear", "sqrt"]
