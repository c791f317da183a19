"""Issue 10: the precision model, float32 implementations, edge findings, exit status.

The float32 corpus (``float32_corpus``): the float32 numpy twin and the float32 C
reference of every bundled spec must be VERIFIED, check by check, at seed 0 (the corpus'
point counts) and at seeds 1 and 7 (cheap point counts); every float32 mutant must be
FAILED by the check its bug belongs to.  benchmarks/bench_float32.py runs the whole corpus
(correct and mutants) at 8 seeds with the corpus' point counts (results/float32.md).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import cli_each
import float32_corpus as corpus
from isval_sym import check_impl
from isval_sym.localise import constant_ratio, name_constant
from isval_sym.precision import FD_STEP, Tolerance, from_dtype
from isval_sym import fd

ROOT = corpus.ROOT
EDGE = ROOT / "tests" / "impls" / "edge"
# seed 0 at the corpus' point counts, two more at cheap ones: 7 is the seed at which 2^11
# normalisation points left the spherical cap UNKNOWN (why those stay at 2^13); the
# benchmark covers seeds 0-7
SEEDS = (1, 7)


@pytest.fixture(scope="module")
def libs():
    built: dict = {}
    yield built
    corpus.cleanup(built)


@pytest.fixture(scope="module")
def batch():
    """The module's specs and references, each made once (``corpus.run``)."""
    from isval_sym.batch import Batch
    return Batch()


def _by(rep) -> dict[str, str]:
    return {c.check: c.status for c in rep.checks}


# ----------------------------------------------------------------------------- the model

def test_precision_model_numbers() -> None:
    f, d = Tolerance("float32"), Tolerance("float64")
    assert f.u_hi == 1 - 2 ** -24 and d.u_hi == 1 - 2 ** -53
    assert np.float32(f.u_hi) < 1 and np.float32(d.u_hi) == 1      # why float32 needs its own probe
    assert f.band > 1e-6 > d.band and f.atol > 1e-38 > d.atol
    for p in ("float32", "float64"):
        assert FD_STEP[p] == fd.base_step(p)
    assert set(f.model()) >= {"eps", "rtol", "underflow_floor", "support_band", "edge_bound",
                              "edge_probe_high", "fd_step"}
    with pytest.raises(ValueError):
        Tolerance("float16")


def test_underflow_floor_and_conditioning() -> None:
    t = Tolerance("float32")
    ref = np.array([1e-98, 1e-38, 1e-31, 1e-3])
    got = np.array([0.0, 0.0, 0.0, 0.0])
    assert t.close(got, ref).tolist() == [True, True, True, False]   # underflow is not a finding
    # conditioning: a formula that moves a lot under one rounding widens the tolerance there only
    f = lambda x, P: 1.0 / (x[:, 0] - 1.0)                           # noqa: E731
    x = np.array([[1.0 + 1e-6], [3.0]])
    c = t.conditioning(f, x, np.zeros((2, 0)))
    assert c[0] > 1e-2 * abs(f(x, None)[0]) and c[1] < 1e-6


def test_precision_from_dtype() -> None:
    assert from_dtype("<f4") == "float32" and from_dtype("<f8", "<f2") == "float32"
    assert from_dtype("<f8", None) == "float64" and from_dtype() == "float64"


# ----------------------------------------------------------------------------- the corpus

FAST = ["cosine_hemisphere", "box_muller", "ggx_isotropic"]


@pytest.mark.parametrize("spec", FAST)
def test_float32_twins_verified_fast(libs, batch, spec: str) -> None:
    """A few specs, numpy and C: VERIFIED check by check, precision read from the dtype."""
    items = [i for i in corpus.correct() if i.name.split("[")[0] == spec]
    reps = corpus.run(items, seed=0, libs=libs, batch=batch)
    for it, rep in zip(items, reps):
        assert corpus.false_alarms(it, rep) == [], (it.name, rep.error, [c.message for c in rep.checks])
        assert rep.precision["precision"] == "float32"
        assert rep.precision["source"].startswith("auto" if it.py else "C float")
        assert all(c.evidence.get("precision") == "float32" for c in rep.checks
                   if c.check in ("pdf-vs-reference", "sanity", "self-consistency"))


def test_float64_model_rejects_a_float32_implementation_claimed_as_double() -> None:
    """The model matters: the same float32 twin judged at float64 tolerances does not pass."""
    it = next(i for i in corpus.correct() if i.name == "beckmann[f32 numpy]")
    rep = check_impl(it.spec, py=it.py, sample=it.sample, pdf=it.pdf, precision="float64",
                     **corpus.POINTS)
    assert rep.verdict != "VERIFIED"


SHARDS = 3


def test_float32_corpus_is_every_spec_twice() -> None:
    assert len(corpus.correct()) == 2 * len(corpus.spec_names()) >= 38


@pytest.mark.slow
@pytest.mark.parametrize("shard", range(SHARDS))
def test_float32_corpus_every_spec_verified(libs, batch, shard: int) -> None:
    """Seed 0, the corpus' point counts, every item but the FAST specs' (checked, with more
    asserted, by test_float32_twins_verified_fast); in shards so xdist spreads them."""
    items = [it for it in corpus.correct() if it.name.split("[")[0] not in FAST][shard::SHARDS]
    reps = corpus.run(items, seed=0, libs=libs, batch=batch)
    alarms = {it.name: corpus.false_alarms(it, rep) for it, rep in zip(items, reps)}
    assert {k: v for k, v in alarms.items() if v} == {}


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_float32_corpus_no_false_alarm_at_other_seeds(libs, batch, seed: int) -> None:
    """0 false alarms at seeds 1 and 7 (cheap point counts; the bounds are per run); the
    8-seed rates at the corpus' point counts are benchmarks/bench_float32.py's.  One item
    per seed, so xdist spreads them."""
    items = corpus.correct()
    # normalisation keeps the corpus' 2^13 points: at 2^11 the float32 rejudging of the
    # RQMC estimate (numeric.check_normalisation) leaves the spherical cap UNKNOWN at seed 7
    reps = corpus.run(items, seed=seed, libs=libs, batch=batch, points=2 ** 11, fd_points=2 ** 11,
                      coverage_points=2 ** 12)
    alarms = {it.name: corpus.false_alarms(it, r) for it, r in zip(items, reps)}
    assert {k: v for k, v in alarms.items() if v} == {}


def test_float32_mutants_cover_8_specs() -> None:
    assert len({i.spec for i in corpus.mutants()}) >= 8


@pytest.mark.parametrize("name", sorted(corpus.MUTANTS))
def test_float32_mutant_fails_with_the_right_check(name: str) -> None:
    items = [i for i in corpus.mutants() if i.py.endswith(f"/{name}.py")]
    reps = corpus.run(items, seed=0)
    wrong = {it.name: (it.fails, _by(rep)) for it, rep in zip(items, reps) if not corpus.detected(it, rep)}
    assert wrong == {}


# ----------------------------------------------------------------------------- edge findings

def _edge(name: str):
    return check_impl(str(ROOT / "specs" / "uniform_cone.yaml"), py=str(EDGE / f"{name}.py"),
                      points=2 ** 11, fd_points=2 ** 11, normalisation_points=2 ** 11,
                      coverage_points=2 ** 11)


def test_edge_roundoff_is_a_warning_with_its_distance() -> None:
    rep = _edge("corner_roundoff")
    san = next(c for c in rep.checks if c.check == "sanity")
    assert san.status == "VERIFIED" and "warning" in san.message
    w = san.evidence["edge_warnings"]
    assert w["count"] > 0 and 1e-10 < w["max_distance"] <= w["bound"]
    assert w["worst"][0]["u"][0] == 1 - 2 ** -53


@pytest.mark.parametrize("name", ["corner_far", "interior_roundoff"])
def test_off_support_beyond_the_edge_bound_or_off_the_edges_fails(name: str) -> None:
    rep = _edge(name)
    san = next(c for c in rep.checks if c.check == "sanity")
    assert san.status == "FAILED" and "outside the support" in san.message
    assert "outside_support" in san.where


def test_nan_at_an_exact_edge_fails_naming_u() -> None:
    it = next(i for i in corpus.mutants() if "nan_at_edge" in i.py)
    rep = check_impl(it.spec, py=it.py, points=2 ** 11)
    san = next(c for c in rep.checks if c.check == "sanity")
    assert san.status == "FAILED" and "NaN/Inf" in san.message and "u=(0.0" in san.message


# ----------------------------------------------------------------------------- exit status

def test_nan_sample_exits_1_as_the_json_says(tmp_path) -> None:
    it = next(i for i in corpus.mutants() if "nan_at_edge" in i.py)
    res = cli_each.isval("check-impl", it.spec, "--py", it.py, "--json", "--quiet", "--points", "2048",
                         "--fd-points", "2048", timeout=300)
    doc = json.loads(res.stdout)
    assert res.returncode == 1 == doc["exit_code"], res.stderr
    assert "NaN/Inf" in res.stderr and doc["results"][0]["precision"]["precision"] == "float32"


def test_precision_flag_and_float_synonym(tmp_path) -> None:
    c = str(ROOT / "tests" / "impls" / "cosine_hemisphere_f.c")
    spec = str(ROOT / "specs" / "cosine_hemisphere.yaml")
    a = check_impl(spec, c=c, precision="float32", points=2 ** 11, fd_points=2 ** 11)
    b = check_impl(spec, c=c, use_float=True, points=2 ** 11, fd_points=2 ** 11)
    assert a.verdict == b.verdict == "VERIFIED" and a.precision["precision"] == "float32"
    bad = check_impl(spec, c=c, use_float=True, precision="float64")
    assert bad.verdict == "ERROR" and "contradicts" in bad.error


def test_assert_sampler_precision_api() -> None:
    from isval_sym.testing import assert_sampler
    it = next(i for i in corpus.correct() if i.name == "cosine_hemisphere[f32 numpy]")
    rep = assert_sampler(it.spec, py=it.py, sample=it.sample, pdf=it.pdf, precision="float32",
                         **corpus.POINTS)
    assert rep.precision["precision"] == "float32"
    with pytest.raises(ValueError):
        assert_sampler(it.spec, py=it.py, precision="double")


def test_manifest_precision_field_for_python(tmp_path) -> None:
    from isval_sym.errors import SpecError
    from isval_sym.manifest import load_manifest
    m = tmp_path / "m.yaml"
    m.write_text(f"implementations:\n  - spec: {ROOT / 'specs' / 'uniform_sphere.yaml'}\n"
                 f"    py: {ROOT / 'generated' / 'numpy' / 'uniform_sphere.py'}\n    precision: float32\n")
    assert load_manifest(str(m))[0].precision == "float32"
    m.write_text(m.read_text().replace("float32", "half"))
    with pytest.raises(SpecError):
        load_manifest(str(m))


# ----------------------------------------------------------------------------- constant names

def test_pi_written_as_3_14_is_named_so() -> None:
    k = math.pi / 3.14
    cr = constant_ratio(np.full(64, k) * (1 + 1e-13 * np.linspace(0, 1, 64)))
    assert cr is not None and cr["named"].startswith("pi/3.14")
    assert name_constant(math.pi / (22 / 7), rel=1e-9).startswith("pi/(22/7)")
    assert name_constant(3.1416 / math.pi, rel=1e-9).startswith("3.1416/pi")
    # never named more loosely than the estimate: (79/8)/pi**2 is 4e-5 away
    assert name_constant(k, rel=1e-9) != "(79/8)/pi**2"
    assert name_constant(1.0 + 3e-5, rel=1e-9) is None
