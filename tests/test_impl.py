"""check-impl: correct hand-written samplers pass, each mutant is caught by the right check.

Implementations live in tests/impls/ (correct, double and float) and
tests/impls/mutants/ (one realistic bug each).  All runs use 2^12 points.
"""
from __future__ import annotations

import glob
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

from isval_sym import check_impl
from isval_sym.isolate import ImplLoadError, UserCodeError, open_c, open_py

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
IMPLS = ROOT / "tests" / "impls"
MUT = IMPLS / "mutants"
PTS = 2 ** 12


def run(spec: str, target: Path, **kw):
    key = "py" if target.suffix == ".py" else "c"
    kw.setdefault("points", PTS)
    return check_impl(str(SPECS / f"{spec}.yaml"), **{key: str(target)}, **kw)


def status(rep) -> dict[str, str]:
    return {c.check: c.status for c in rep.checks}


def tmp_dirs() -> set[str]:
    return set(glob.glob(os.path.join(tempfile.gettempdir(), "isval_impl_*")))


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """A temp dir of this test's own, so that check-impl runs of other tests (xdist workers)
    cannot add ``isval_impl_*`` directories to what ``tmp_dirs`` sees."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


# ----------------------------------------------------------------------------- correct implementations

CORRECT = [
    ("cosine_hemisphere", "cosine_hemisphere.c", False),
    ("cosine_hemisphere", "cosine_hemisphere_f.c", True),
    ("concentric_disk", "concentric_disk.c", False),
    ("concentric_disk", "concentric_disk_f.c", True),
    ("ggx_isotropic", "ggx_isotropic.c", False),
    ("ggx_isotropic", "ggx_isotropic_f.c", True),
    ("uniform_cone", "uniform_cone.c", False),
    ("uniform_cone", "uniform_cone_f.c", True),
    ("uniform_sphere", "uniform_sphere.c", False),
    ("ggx_anisotropic", "ggx_anisotropic.c", False),
    ("beckmann", "beckmann.c", False),
    ("cosine_hemisphere", "cosine_hemisphere.py", False),
    ("ggx_isotropic", "ggx_isotropic.py", False),
    ("concentric_disk", "concentric_disk.py", False),
]


@pytest.mark.parametrize("spec,fname,flt", CORRECT, ids=[f for _, f, _ in CORRECT])
def test_correct_implementation_has_no_false_positive(spec, fname, flt):
    rep = run(spec, IMPLS / fname, use_float=flt, compare_samples=True)
    st = status(rep)
    assert rep.verdict != "FAILED" and rep.verdict != "ERROR", (rep.verdict, rep.error, st)
    assert "FAILED" not in st.values(), st
    for check in ("self-consistency", "pdf-vs-reference", "sample-vs-reference", "sanity", "coverage"):
        assert st[check] == "VERIFIED", (check, [c.message for c in rep.checks if c.check == check])
    # evidence names points, generator, seed, precision and the tolerance
    ev = next(c for c in rep.checks if c.check == "pdf-vs-reference").evidence
    assert ev["points"] == PTS and ev["seed"] == 0 and "Sobol" in ev["generator"]
    assert ev["precision"] == ("float32" if flt else "float64") and "eps" in ev["tolerance"]


def test_inverse_correct_and_wrong():
    good = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.c", inverse="cosine_hemisphere_inverse")
    assert status(good)["inverse"] == "VERIFIED"
    bad = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.c", inverse="cosine_hemisphere_inverse_atan")
    st = status(bad)
    assert bad.verdict == "FAILED" and st["inverse"] == "FAILED"
    assert st["self-consistency"] == st["pdf-vs-reference"] == st["sanity"] == "VERIFIED"
    # atan instead of atan2: wrong exactly where x < 0, i.e. phi in (pi/2, 3pi/2): u2 in (1/4, 3/4)
    w = next(c for c in bad.checks if c.check == "inverse").where
    lo, hi = w["bbox"]["u2"]
    assert 0.24 < lo and hi < 0.76


# ----------------------------------------------------------------------------- mutants

# (spec, file, must fail, must pass)
MUTANTS = [
    ("concentric_disk", "concentric_branch_bug.c", {"self-consistency", "coverage"},
     {"pdf-vs-reference", "sanity"}),
    ("uniform_sphere", "uniform_sphere_pdf101.c", {"self-consistency", "pdf-vs-reference", "normalisation"},
     {"sanity"}),
    ("ggx_isotropic", "ggx_alpha_remap.c", {"self-consistency"},
     {"pdf-vs-reference", "normalisation", "sanity"}),
    ("uniform_cone", "uniform_cone_pdf_outside.c", {"pdf-vs-reference"},
     {"self-consistency", "sanity", "coverage"}),
    ("uniform_sphere", "uniform_sphere_fold.c", {"coverage"},
     {"self-consistency", "pdf-vs-reference", "normalisation", "sanity"}),
    ("ggx_anisotropic", "ggx_aniso_swapped_pdf.c", {"self-consistency", "pdf-vs-reference"}, {"sanity"}),
    ("ggx_isotropic", "ggx_returned_pdf.py", {"sanity"},
     {"self-consistency", "pdf-vs-reference", "normalisation", "coverage"}),
    ("beckmann", "beckmann_log_u.c", {"sanity"}, {"self-consistency", "pdf-vs-reference", "coverage"}),
    ("cosine_hemisphere", "cosine_hemisphere_area.c", {"self-consistency", "pdf-vs-reference", "normalisation"},
     {"sanity"}),
]


@pytest.fixture(scope="module")
def mutant_reports():
    return {f: run(s, MUT / f) for s, f, _, _ in MUTANTS}


@pytest.mark.parametrize("spec,fname,fails,passes", MUTANTS, ids=[m[1] for m in MUTANTS])
def test_mutant_flagged_by_the_right_check(mutant_reports, spec, fname, fails, passes):
    rep = mutant_reports[fname]
    st = status(rep)
    assert rep.verdict == "FAILED", st
    for c in fails:
        assert st[c] == "FAILED", (c, st)
    for c in passes:
        assert st[c] == "VERIFIED", (c, st, [x.message for x in rep.checks if x.check == c])
    for c in rep.checks:
        if c.status == "FAILED":
            assert c.where, c.check         # every failure is localised
            assert c.message


def test_branch_bug_localised_to_its_wedge(mutant_reports):
    w = next(c for c in mutant_reports["concentric_branch_bug.c"].checks if c.check == "self-consistency").where
    # the buggy branch is |b| >= |a| (a = 2u1-1, b = 2u2-1): every worst point lies in it
    for pt in w["worst"]:
        a, b = 2 * pt["u"]["u1"] - 1, 2 * pt["u"]["u2"] - 1
        assert abs(b) >= abs(a) - 0.01, pt
    # and no failing u-cell lies wholly inside the correct |a| > |b| wedges
    for cell in w["u_cells"]:
        (a0, a1), (b0, b1) = cell["cell"]["u1"], cell["cell"]["u2"]
        wholly_wide = (a1 <= 0.25 or a0 >= 0.75) and (b0 >= 0.25 and b1 <= 0.75)
        assert not wholly_wide, cell


def test_alpha_bug_localised_to_alpha_above_half(mutant_reports):
    w = next(c for c in mutant_reports["ggx_alpha_remap.c"].checks if c.check == "self-consistency").where
    lo, hi = w["bbox"]["alpha"]
    assert lo > 0.5 and hi <= 1.0
    assert all(c["cell"]["alpha"][1] > 0.5 for c in w["param_cells"])     # no cell wholly below 0.5


def test_pdf101_names_constant_ratio(mutant_reports):
    rep = mutant_reports["uniform_sphere_pdf101.c"]
    w = next(c for c in rep.checks if c.check == "pdf-vs-reference").where
    assert abs(w["at_own_samples"]["constant_ratio"]["ratio"] - 0.0804 * 4 * np.pi) < 1e-6
    assert "too large" in w["at_own_samples"]["constant_ratio"]["meaning"]


def test_pdf_outside_image_localised_off_the_cone(mutant_reports):
    c = next(c for c in mutant_reports["uniform_cone_pdf_outside.c"].checks if c.check == "pdf-vs-reference")
    w = c.where["over_support"]
    assert w["outside_support"]["failing"] == w["failing"] > 0
    assert c.where.get("at_own_samples") is None and c.where.get("at_reference_samples") is None
    for pt in w["worst"]:          # every worst point has z < cos_theta_max, where the pdf must be 0
        assert pt["x"][2] < pt["params"]["cos_theta_max"] and pt["pdf_ref"] == 0 and pt["pdf_impl"] > 0


def test_table_prints_nested_localisation(mutant_reports):
    """pdf-vs-reference localises per part (own samples, reference samples, whole support);
    the table prints each part under its name (issue 9: it used to print only the message)."""
    from isval_sym.report import format_table
    rep = mutant_reports["uniform_cone_pdf_outside.c"]
    lines = format_table([rep]).splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("  pdf-vs-reference: FAILED"))
    block = lines[at + 1:next(i for i in range(at + 1, len(lines)) if not lines[i].startswith("    "))]
    assert "    over support:" in block
    assert any(ln.startswith("      failing points: ") for ln in block)
    assert any(ln.startswith("      off the support: ") for ln in block)
    assert any(ln.startswith("      worst: params=") and "pdf_ref=0.0" in ln for ln in block)


def test_nan_at_boundary_localised_to_u1_zero(mutant_reports):
    c = next(c for c in mutant_reports["beckmann_log_u.c"].checks if c.check == "sanity")
    w = c.where["nonfinite_sample"]
    assert w["bbox"]["u1"] == [0.0, 0.0] and w["at_edges"] == w["failing"]


def test_returned_pdf_mismatch_is_reported(mutant_reports):
    c = next(c for c in mutant_reports["ggx_returned_pdf.py"].checks if c.check == "sanity")
    assert "returned_pdf_differs" in c.where and "differs from pdf(x)" in c.message


def test_fold_is_reported_by_coverage(mutant_reports):
    c = next(c for c in mutant_reports["uniform_sphere_fold.c"].checks if c.check == "coverage")
    assert "over-covered" in c.message and "under-covered" in c.message


# ----------------------------------------------------------------------------- crashes, hangs, errors

def test_segfault_is_a_failed_check_with_the_point(private_tmp):
    before = tmp_dirs()
    rep = run("uniform_cone", MUT / "uniform_cone_crash.c")
    st = status(rep)
    assert rep.verdict == "FAILED"
    sc = next(c for c in rep.checks if c.check == "self-consistency")
    assert sc.status == "FAILED" and "SIGSEGV" in sc.message and "uniform_cone_sample" in sc.message
    assert sc.where["crash_point"]["u"][0] > 0.99          # the crashing branch
    assert st["normalisation"] != "FAILED"                 # the pdf alone is fine
    assert tmp_dirs() <= before


def test_infinite_loop_hits_the_time_limit():
    rep = run("uniform_disk_polar", MUT / "uniform_disk_loop.c", user_timeout=1.0)
    sc = next(c for c in rep.checks if c.check == "self-consistency")
    assert rep.verdict == "FAILED" and sc.status == "FAILED"
    assert "did not return within 1 s" in sc.message and "uniform_disk_polar_sample" in sc.message
    u = sc.where["crash_point"]["u"]
    assert (2 * u[0] - 1) ** 2 + (2 * u[1] - 1) ** 2 >= 1.0   # a rejected candidate
    # later checks that call the sampler fail at once with the same finding (the code is
    # poisoned), not after another time-out each: a time-out takes >= 1 s however idle the
    # machine, a poisoned call a few microseconds
    later = [c for c in rep.checks if c.check in ("pdf-vs-reference", "sanity", "coverage")]
    assert later and all(c.status == "FAILED" and c.message == sc.message for c in later)
    assert all(c.seconds < 1.0 for c in later), [(c.check, c.seconds) for c in later]


def test_python_exception_is_a_failed_check():
    rep = run("cosine_hemisphere", MUT / "cosine_hemisphere_exc.py")
    assert rep.verdict == "FAILED"
    for c in rep.checks:
        if c.check in ("self-consistency", "pdf-vs-reference", "normalisation", "sanity"):
            assert c.status == "FAILED" and "TypeError" in c.message and "pdf raised" in c.message


def test_compile_error_is_a_clean_error(private_tmp):
    before = tmp_dirs()
    rep = run("cosine_hemisphere", MUT / "compile_error.c")
    assert rep.verdict == "ERROR" and rep.checks == []
    assert "compile_error.c:5" in rep.error and "error:" in rep.error
    assert len(rep.error.splitlines()) <= 9
    assert tmp_dirs() <= before


def test_missing_symbol_is_named():
    rep = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.c", pdf="cosine_hemisphere_pdf_v2")
    assert rep.verdict == "ERROR" and "cosine_hemisphere_pdf_v2" in rep.error
    rep = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.c", sample="bad name;")
    assert rep.verdict == "ERROR" and "invalid C symbol" in rep.error


def test_python_module_import_error_and_missing_function(tmp_path):
    bad = tmp_path / "broken_impl.py"
    bad.write_text("import numpy as np\nraise RuntimeError('no GPU here')\n")
    rep = run("cosine_hemisphere", bad)
    assert rep.verdict == "ERROR" and "RuntimeError: no GPU here" in rep.error
    rep = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.py", pdf="pdf_v2")
    assert rep.verdict == "ERROR" and "pdf_v2" in rep.error


def test_python_bad_shape_and_prints(tmp_path):
    mod = tmp_path / "chatty_impl.py"
    mod.write_text(
        "import numpy as np\n"
        "print('hello from user code')\n"
        "def sample(u, params):\n"
        "    print('sampling', len(u))\n"
        "    r = np.sqrt(u[:, 0]); phi = 2 * np.pi * u[:, 1]\n"
        "    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u[:, 0])])\n"  # (3, N): wrong
        "def pdf(x, params):\n"
        "    return x[:, 2] / np.pi\n")
    rep = run("cosine_hemisphere", mod)
    sc = next(c for c in rep.checks if c.check == "self-consistency")
    assert rep.verdict == "FAILED" and sc.status == "FAILED" and "expected (" in sc.message
    assert next(c for c in rep.checks if c.check == "normalisation").status != "FAILED"


def test_isolated_worker_batches_and_poisons():
    with open_c(str(IMPLS / "mutants" / "uniform_cone_crash.c"),
                symbols={"sample": "uniform_cone_sample", "pdf": "uniform_cone_pdf"},
                m=3, n=2, timeout=5) as iso:
        u = np.array([[0.1, 0.2], [0.5, 0.5]])
        P = np.array([[0.5], [0.5]])
        x, ret = iso.sample(u, P)
        assert ret is None and x.shape == (2, 3) and abs(x[0, 2] - (0.9 + 0.1 * 0.5)) < 1e-15
        calls = iso.calls
        with pytest.raises(UserCodeError) as e1:
            iso.sample(np.array([[0.1, 0.2], [0.995, 0.5]]), P)
        assert e1.value.kind == "crash" and e1.value.point == 1
        with pytest.raises(UserCodeError):          # poisoned: no second crash
            iso.sample(u, P)
        assert iso.calls == calls + 1
        assert np.allclose(iso.pdf(x, P), 1 / (2 * np.pi * 0.5))   # pdf still served (respawned)


def test_open_py_rejects_missing_file():
    with pytest.raises(ImplLoadError):
        open_py(str(IMPLS / "nope.py"), symbols={"sample": "sample", "pdf": "pdf"}, m=3, n=2)


def test_chi2_is_informational_for_impls():
    rep = run("cosine_hemisphere", IMPLS / "cosine_hemisphere.c", chi2=True)
    st = status(rep)
    assert st["chi2"] == "INFO" and rep.verdict == "VERIFIED"
    chi = next(c for c in rep.checks if c.check == "chi2")
    assert chi.evidence["samples"] > 0 and 1e-4 < chi.evidence["p_value"] <= 1.0
