"""The header-only C harness isval_check.h (isval_sym/data), its example and its agreement
with the Python FD engine.

C drivers live in tests/harness_c/: ``samplers.c`` (correct and broken hand-written
samplers, one JSON result per check), ``points.c`` (per-point classification for the
cross-check with isval_sym.fd) and ``specs_driver.c.j2`` (every spec's generated
reference).
"""
from __future__ import annotations

import glob
import json
import math
import os
import re
import shutil
import subprocess

import jinja2
import numpy as np
import pytest
import sympy as sp

from isval_sym import fd
from isval_sym.cprint import CPrinter
from isval_sym.harness import harness_path, write_harness
from isval_sym.qmc import sobol
from isval_sym.spec import load_spec

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HERE = os.path.join(ROOT, "tests", "harness_c")
INCLUDE = os.path.join(ROOT, "isval_sym", "data")
STRICT_C = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
STRICT_CXX = ["g++", "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic"]
H_DOUBLE = 2.0 ** -11


def _build(out: str, sources: list[str], compiler: list[str], extra: list[str] = (),
           includes: list[str] = ()) -> str:
    cmd = compiler + ["-O2", "-I" + INCLUDE] + ["-I" + i for i in includes] + list(extra) + \
        list(sources) + ["-o", out, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def _results(text: str) -> dict[str, dict]:
    out = {}
    for line in text.splitlines():
        if line.strip():
            d = json.loads(line)
            out[d["name"]] = d
    return out


@pytest.fixture(scope="module")
def samplers_exe(tmp_path_factory) -> str:
    """``samplers.c`` built once (strict C99, -O2) for every test that runs it."""
    return _build(str(tmp_path_factory.mktemp("h") / "samplers"), [os.path.join(HERE, "samplers.c")], STRICT_C)


@pytest.fixture(scope="module")
def points_exe(tmp_path_factory) -> str:
    """``points.c`` built once (strict C99, -O2) for every case that runs it."""
    return _build(str(tmp_path_factory.mktemp("pts") / "pts"), [os.path.join(HERE, "points.c")], STRICT_C)


@pytest.fixture(scope="module")
def samplers(samplers_exe: str) -> dict[str, dict]:
    proc = subprocess.run([samplers_exe, "16384"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return _results(proc.stdout)


# --------------------------------------------------------------------------- compile
@pytest.mark.parametrize("compiler,ext", [(STRICT_C, "c"), (STRICT_CXX, "cpp")])
def test_header_compiles_strict_in_two_translation_units(tmp_path, compiler, ext):
    """C99 and C++11 with -Wall -Wextra -Werror -pedantic; two TUs link (internal linkage)."""
    unit = (
        '#include "isval_check.h"\n'
        "static void s(const double *u, const double *p, double *x) { (void)p; x[0] = u[0]; }\n"
        "static double q(const double *x, const double *p) { (void)x; (void)p; return 1.0; }\n"
        "int run_%s(void) { isval_config c; isval_result r; isval_point pt; double u[1] = {0.5};\n"
        "  isval_config_init(&c, 1, 1); c.sample = s; c.pdf = q; c.points = 64;\n"
        "  isval_check(&c, &r); isval_print_report(&r, stdout); isval_print_json(&r, stdout);\n"
        "  isval_check_point(&c, u, NULL, &pt);\n"
        "  return r.verdict == ISVAL_VERDICT_PASS && pt.status == ISVAL_PASS ? 0 : 1; }\n")
    (tmp_path / f"a.{ext}").write_text(unit % "a")
    (tmp_path / f"b.{ext}").write_text(unit % "b" + "int run_a(void);\n"
                                       "int main(void) { return run_a() + run_b(); }\n")
    exe = _build(str(tmp_path / "t"), [str(tmp_path / f"a.{ext}"), str(tmp_path / f"b.{ext}")], compiler)
    proc = subprocess.run([exe], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout
    assert '"verdict": "PASS"' in proc.stdout


def test_sanitizers_run_clean(tmp_path):
    """-fsanitize=address,undefined over every driver case (incl. NaN, pdf 0, errors)."""
    exe = _build(str(tmp_path / "san"), [os.path.join(HERE, "samplers.c")], STRICT_C,
                 ["-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"])
    proc = subprocess.run([exe, "1024"], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "runtime error" not in proc.stderr and "Sanitizer" not in proc.stderr
    assert len(_results(proc.stdout)) == 35


# --------------------------------------------------------------------------- verdicts
CORRECT = ["cos_hemi", "cos_hemi_f", "concentric", "concentric_f", "sphere_f", "angles", "angles_f",
           "linear_input", "cone", "cone_f", "box_muller", "box_muller_f", "box_muller_log_u_ref", "sphere"]


@pytest.mark.parametrize("name", CORRECT)
def test_correct_samplers_pass_with_zero_failures(samplers, name):
    r = samplers[name]
    assert r["verdict"] == "PASS", r["message"]
    assert r["failing"] == 0 and r["counts"]["FAIL"] == 0
    assert r["points"] == 16384 and r["max_pass_score"] < 1.0
    assert r["counts"]["PASS"] >= 0.9 * r["points"]
    assert r["edges"]["failing"] == 0 and r["edges"]["warnings"]["count"] == 0, r["edges"]


def test_vanishing_input_density_is_no_mass_not_a_failure(samplers):
    """p_in = 8 max(0, u - 1/2): where p_in = 0 and the left side is 0 the points are NO_MASS (they were
    PDF_ZERO, a false failure of a correct pair) and the 90 % is of the points with input mass;
    a pdf with mass there FAILs (it was UNRESOLVED).  Python's fd has the same classes."""
    ok, bad = samplers["ramp_input"], samplers["bug_ramp_mass"]
    assert ok["verdict"] == "PASS", ok["message"]
    assert ok["failing"] == 0 and 0.45 < ok["counts"]["NO_MASS"] / ok["points"] < 0.55
    assert ok["counts"]["PASS"] >= 0.9 * (ok["points"] - ok["counts"]["NO_MASS"])
    assert bad["verdict"] == "FAIL" and bad["counts"]["NO_MASS"] == 0
    assert 0.45 < bad["counts"]["FAIL"] / bad["points"] < 0.55
    assert fd.STATUS_NAMES[fd.NO_MASS] == "NO_MASS" and fd.NO_MASS == 6


def test_stage1_shortcut_counts(samplers):
    """Smooth correct samplers are mostly passed by stage 1 (9 of 15 sampler calls); a
    sampler that is wrong everywhere never is; stage-1 passes are PASS points."""
    for name in ("cos_hemi", "concentric", "angles", "cone", "box_muller"):
        r = samplers[name]
        assert 0.9 * r["points"] <= r["cheap_pass"] <= r["counts"]["PASS"], name
    for name in CORRECT + ["bug_branch", "bug_cone_param", "bug_nan", "bug_pdf_zero"]:
        assert samplers[name]["cheap_pass"] <= samplers[name]["counts"]["PASS"], name
    assert samplers["bug_no_inv_pi"]["cheap_pass"] == 0 and samplers["bug_twice_f"]["cheap_pass"] == 0


def test_precision_and_evidence_recorded(samplers):
    assert samplers["cos_hemi"]["precision"] == "float64" and samplers["cos_hemi"]["eps"] == 2.0 ** -52
    assert samplers["cos_hemi_f"]["precision"] == "float32" and samplers["cos_hemi_f"]["h"] == 1 / 64
    assert samplers["cos_hemi"]["h"] == H_DOUBLE
    assert samplers["cos_hemi"]["generator"] == "sobol-joe-kuo+digital-shift"
    assert samplers["cos_hemi"]["seed"] == 1


# --------------------------------------------------------------------------- edge probes
U_HI = {"float64": 1.0 - 2.0 ** -53, "float32": 1.0 - 2.0 ** -24}


def test_edge_probes_cover_corners_and_midpoints_at_every_param_point(samplers):
    """check-impl's probe set: n = 2: 9^2 - 7^2 = 32 probes (u_k in {0, 1/8, ..., 7/8, U_HI},
    one at an edge) per param grid point (lo, centre, hi); with a param also the 4 corners at
    each of the 16384 QMC points' params (ISVAL_EDGES_ALL)."""
    assert samplers["cos_hemi"]["edges"]["probes"] == 32 and samplers["cos_hemi"]["edges"]["mode"] == "all"
    assert samplers["linear_input"]["edges"]["probes"] == 2
    assert samplers["cone"]["edges"]["probes"] == 4 * 16384 + 3 * 32
    assert samplers["err_dims"]["edges"]["probes"] == 0


@pytest.mark.parametrize("name,prec,u1", [("bug_box_muller_log_u", "float64", 0.0),
                                          ("bug_nan_hi_f", "float32", 1.0 - 2.0 ** -24),
                                          ("bug_nan", "float64", 1.0 - 2.0 ** -53)])
def test_nan_at_an_edge_fails_naming_the_point(samplers, name, prec, u1):
    """log(u1) at u1 = 0; a float sampler NaN at the float edge 1 - 2^-24 only (its identity
    holds at every QMC point); NaN for u1 > 0.9: FAIL, the probe's u in the message."""
    r = samplers[name]
    e = r["edges"]
    assert r["verdict"] == "FAIL" and r["precision"] == prec
    assert e["failing"] == 9 and e["counts"]["nonfinite_sample"] == 9      # u1 = u1*, u2 at its 9 levels
    first = e["failures"][0]
    assert first["kind"] == "nonfinite_sample" and first["u"] == [u1, 0.0]
    named = re.search(r"first: nonfinite_sample at u=\(([^)]*)\)", r["message"])
    assert named and [float(v) for v in named.group(1).split(",")] == [u1, 0.0], r["message"]
    if name == "bug_nan_hi_f":
        assert r["failing"] == 0 and r["counts"]["PASS"] >= 0.9 * r["points"]


def test_nan_at_an_edge_for_some_params_names_u_and_params(samplers):
    """NaN at u1 = 0 for cos_max > 0.8 only: found at the per-point corners (the QMC params
    above 0.8) and at the grid's hi = 0.9; the message names u and params."""
    r = samplers["bug_cone_nan_edge"]
    e = r["edges"]
    assert r["verdict"] == "FAIL" and r["failing"] == 0
    assert e["failing"] > 0 and all(f["params"][0] > 0.8 and f["u"][0] == 0.0 for f in e["failures"])
    named = re.search(r"first: nonfinite_sample at u=\(([^)]*)\) params=\(([^)]*)\)", r["message"])
    assert named, r["message"]
    assert float(named.group(1).split(",")[0]) == 0.0 and float(named.group(2)) > 0.8
    # 4 corners per point, 2 of them at u1 = 0: about 2 x (1/8 of 16384) failing + 9 x 3 on the grid
    assert 0.8 * 2 * 16384 / 8 < e["failing"] < 1.2 * 2 * 16384 / 8 + 27


def test_reference_singular_at_the_edge_skips_those_probes(samplers):
    """log(u1) with c.reference = the spec's T (itself Inf/NaN at u1 = 0, as the generated
    Box-Muller reference): those 9 probes are skipped, not failed (as check-impl does)."""
    e = samplers["box_muller_log_u_ref"]["edges"]
    assert e["reference"] and e["skipped_reference_nonfinite"] == 9 and e["failing"] == 0
    assert samplers["bug_box_muller_log_u"]["edges"]["skipped_reference_nonfinite"] == 0


def test_negative_pdf_at_an_edge_fails(samplers):
    r = samplers["bug_pdf_negative_edge"]
    assert r["verdict"] == "FAIL" and r["failing"] == 0
    assert r["edges"]["counts"]["negative_pdf"] == 9 and r["edges"]["failures"][0]["u"][0] == 0.0
    assert "negative_pdf at u=(0, 0)" in r["message"]


@pytest.mark.parametrize("name,prec,dist", [("sphere_edge_roundoff", "float64", 1e-10),
                                            ("sphere_edge_roundoff_f", "float32", 2e-5)])
def test_rounding_off_the_support_at_a_corner_warns_but_passes(samplers, name, prec, dist):
    """Off S^2 by 1e-10 (double) / 2e-5 (float) at u1 = 0: above the support band (64 eps),
    below the edge bound 8 sqrt(eps): a warning with its distance, verdict PASS."""
    r = samplers[name]
    e, model = r["edges"], r["precision_model"]
    assert r["verdict"] == "PASS" and e["failing"] == 0 and e["support"]
    assert e["warnings"]["count"] == 9 and e["warnings"]["bound"] == model["edge_bound"]
    assert model["support_band"] < e["warnings"]["max_distance"] <= model["edge_bound"]
    assert e["warnings"]["max_distance"] == pytest.approx(dist, rel=0.01)
    w = e["warnings"]["worst"][0]
    assert w["kind"] == "warning" and w["u"][0] == 0.0 and w["distance"] == e["warnings"]["max_distance"]
    assert "warning: 9 edge sample(s) just off the support" in r["message"]


@pytest.mark.parametrize("name,dist", [("bug_sphere_edge_off", 1e-3), ("bug_sphere_edge_off_f", 1e-2)])
def test_far_off_the_support_at_a_corner_fails(samplers, name, dist):
    r = samplers[name]
    e = r["edges"]
    assert r["verdict"] == "FAIL" and r["failing"] == 0
    assert e["counts"]["outside_support"] == 9 and e["warnings"]["count"] == 0
    f = e["failures"][0]
    assert f["kind"] == "outside_support" and f["distance"] == pytest.approx(dist, rel=0.01)
    assert f["distance"] > r["precision_model"]["edge_bound"]
    assert "outside_support at u=(0, 0), distance" in r["message"]


@pytest.mark.parametrize("name,prec", [("cos_hemi", "float64"), ("cos_hemi_f", "float32"),
                                       ("cone", "float64"), ("cone_f", "float32")])
def test_precision_model_is_check_impls_field_by_field(samplers, name, prec):
    """The harness prints precision.Tolerance's model: same fields, names and values."""
    from isval_sym.precision import Tolerance
    r = samplers[name]
    tol = Tolerance(prec)
    want = tol.model()
    assert set(r["precision_model"]) == set(want)
    for key, value in want.items():
        assert r["precision_model"][key] == value, key
    assert r["precision_model"]["fd_step"] == r["h"] and r["precision_model"]["eps"] == r["eps"]
    assert r["precision_model_summary"] == tol.summary()


def test_report_prints_the_precision_model_and_edge_findings(samplers_exe):
    from isval_sym.precision import Tolerance
    out = subprocess.run([samplers_exe, "1024", "report"], capture_output=True, text=True).stdout
    hemi = out[out.index("isval check cos_hemi:"):out.index("isval check cos_hemi_f:")]
    assert "  precision model: " + Tolerance("float64").summary() + "\n" in hemi
    assert "edge probes (all): 32 at u_k in {0, 1/8, ..., 7/8, 1-2^-53}" in hemi
    assert "support: not tested (no c.support)" in hemi
    hemi_f = out[out.index("isval check cos_hemi_f:"):out.index("isval check concentric:")]
    assert "  precision model: " + Tolerance("float32").summary() + "\n" in hemi_f
    warn = out[out.index("isval check sphere_edge_roundoff:"):out.index("isval check sphere_edge_roundoff_f:")]
    assert "warnings 9 (max distance 1e-10" in warn and "    warning u=(0, " in warn
    assert "cond from the reference" in warn
    bad = out[out.index("isval check bug_sphere_edge_off:"):out.index("isval check bug_sphere_edge_off_f:")]
    assert "FAIL --" in bad and "    outside_support u=(0, " in bad and "distance=0.001" in bad


def test_edges_option_off_and_bad_value(tmp_path):
    """c.edges = ISVAL_EDGES_OFF runs no probe (the log(u1) Box-Muller then passes: its
    identity holds inside); an unknown value is a config error."""
    src = tmp_path / "e.c"
    src.write_text(
        '#include <math.h>\n#include <stdio.h>\n#include "isval_check.h"\n#include "test_samplers.h"\n'
        "static void bm(const double *u, const double *p, double *x) { const double r = sqrt(-2.0 * log(u[0]));\n"
        "  (void)p; x[0] = r * cos(2.0 * PI * u[1]); x[1] = r * sin(2.0 * PI * u[1]); }\n"
        "static double g(const double *x, const double *p) { (void)p;\n"
        "  return exp(-(x[0] * x[0] + x[1] * x[1]) / 2.0) / (2.0 * PI); }\n"
        "int main(void) { isval_config c; isval_result r; int v[3];\n"
        "  isval_config_init(&c, 2, 2); c.sample = bm; c.pdf = g; c.points = 256;\n"
        "  v[0] = isval_check(&c, &r); c.edges = ISVAL_EDGES_OFF; v[1] = isval_check(&c, &r);\n"
        "  printf(\"%d %d %ld\\n\", v[0], v[1], r.edge_probes); c.edges = 7; v[2] = isval_check(&c, &r);\n"
        "  printf(\"%d %s\\n\", v[2], r.message); return 0; }\n")
    exe = _build(str(tmp_path / "e"), [str(src)], STRICT_C, includes=[HERE])
    out = subprocess.run([exe], capture_output=True, text=True).stdout.splitlines()
    assert out[0] == "1 0 0"
    assert out[1].startswith("3 config error: edges must be")


def test_edge_probe_counts_in_higher_dimensions(tmp_path):
    """n = 3: 9^3 - 7^3 = 386 probes; n = 5: u_k in {0, 1/2, U_HI}, 3^5 - 1 = 242 at each
    of the 3 param points of 3 params (lo corner, hi corner, centre) and, ISVAL_EDGES_ALL,
    no per-point corners (n > 3); the identity map x = u passes with all of them."""
    src = tmp_path / "d.c"
    src.write_text(
        '#include <stdio.h>\n#include "isval_check.h"\n'
        "static void id(const double *u, const double *p, double *x) { int j; (void)p;\n"
        "  for (j = 0; j < 5; ++j) x[j] = u[j]; }\n"
        "static double one(const double *x, const double *p) { (void)x; (void)p; return 1.0; }\n"
        "int main(void) { static const double lo[3] = {0, 0, 0}, hi[3] = {1, 2, 3};\n"
        "  isval_config c; isval_result r; int v;\n"
        "  isval_config_init(&c, 3, 3); c.sample = id; c.pdf = one; c.points = 128;\n"
        "  v = isval_check(&c, &r); printf(\"%d %ld\\n\", v, r.edge_probes);\n"
        "  isval_config_init(&c, 5, 5); c.sample = id; c.pdf = one; c.points = 128;\n"
        "  c.n_params = 3; c.param_lo = lo; c.param_hi = hi;\n"
        "  v = isval_check(&c, &r); printf(\"%d %ld\\n\", v, r.edge_probes);\n"
        "  v = isval_check_edges(&c, &r); printf(\"%d %ld %s\\n\", v, r.edge_probes, r.message); return 0; }\n")
    exe = _build(str(tmp_path / "d"), [str(src)], STRICT_C)
    out = subprocess.run([exe], capture_output=True, text=True).stdout.splitlines()
    assert out == ["0 386", "0 726", "0 726 726 edge probes pass"]


def test_concentric_kinks_are_discontinuities_not_failures(samplers):
    for name in ("concentric", "concentric_f"):
        r = samplers[name]
        assert r["counts"]["DISCONTINUITY"] > 0 and r["failing"] == 0
        # straddle bands of width ~4h around the two diagonals (h = 2^-11 or 2^-6)
        assert r["counts"]["DISCONTINUITY"] < (0.01 if name == "concentric" else 0.06) * r["points"]


def test_float_near_singularities_never_fails(samplers):
    """Float round-off near poles/rims is UNRESOLVED or PASS, never FAIL."""
    for name in ("sphere_f", "angles_f", "cos_hemi_f", "conc_hemi_f"):
        r = samplers[name]
        assert r["failing"] == 0, name
        assert r["counts"]["UNRESOLVED"] > 0, name
    assert samplers["conc_hemi_f"]["verdict"] in ("PASS", "INCONCLUSIVE")


def test_branch_bug_fails_in_that_branch(samplers):
    r = samplers["bug_branch"]
    assert r["verdict"] == "FAIL" and r["failing"] > 0.4 * r["points"]
    assert r["u_cells_joint"] and r["bins"] == 4
    by_cell = {c["index"]: c for c in r["u_cells"]}
    for c1 in range(4):
        for c2 in range(4):
            a = [abs(2 * c1 / 4 - 1), abs(2 * (c1 + 1) / 4 - 1)]
            b = [abs(2 * c2 / 4 - 1), abs(2 * (c2 + 1) / 4 - 1)]
            cell = by_cell.get(c1 + 4 * c2, {"failing": 0, "count": 1})
            if min(a) >= max(b):        # entirely in the correct |a| > |b| branch
                assert cell["failing"] == 0, (c1, c2)
            if max(a) <= min(b):        # entirely in the buggy branch
                assert cell["failing"] == cell["count"], (c1, c2)
    for pt in r["worst"]:
        u1, u2 = pt["u"]
        assert abs(2 * u1 - 1) <= abs(2 * u2 - 1)
        assert pt["status"] == "FAIL" and pt["ratio"] == pytest.approx(2.0, rel=1e-6)


def test_constant_factor_bugs_fail_everywhere(samplers):
    r = samplers["bug_no_inv_pi"]
    assert r["verdict"] == "FAIL" and r["counts"]["PASS"] == 0
    assert r["worst"][0]["ratio"] == pytest.approx(math.pi, rel=1e-6)
    r = samplers["bug_twice_f"]
    assert r["verdict"] == "FAIL" and r["counts"]["PASS"] == 0 and r["precision"] == "float32"
    assert r["worst"][0]["ratio"] == pytest.approx(2.0, rel=1e-3)


def test_param_bug_localised_in_param_bins(samplers):
    r = samplers["bug_cone_param"]
    assert r["verdict"] == "FAIL" and r["p_names"] == ["cos_max"]
    failing_bins = {c["index"] for c in r["p_cells"] if c["failing"]}
    assert failing_bins == {3}                       # cos_max in [0.7, 0.9)
    assert r["bbox"]["p_lo"][0] > 0.7 and r["bbox"]["p_hi"][0] <= 0.9
    for pt in r["worst"]:
        assert pt["params"][0] > 0.7 and pt["ratio"] == pytest.approx(1.5, rel=1e-6)


def test_nonfinite_and_pdf_zero_are_failures(samplers):
    r = samplers["bug_nan"]
    assert r["verdict"] == "FAIL" and r["counts"]["NONFINITE"] > 0 and r["counts"]["FAIL"] == 0
    assert r["bbox"]["u_lo"][0] > 0.9 - 4 * H_DOUBLE      # NaN for u1 > 0.9 (or its stencil)
    assert r["worst"][0]["status"] == "NONFINITE"
    r = samplers["bug_pdf_zero"]
    assert r["verdict"] == "FAIL" and r["counts"]["PDF_ZERO"] > 0
    assert all(pt["x"][0] < -0.5 for pt in r["worst"])


@pytest.mark.parametrize("name,words", [("err_dims", "n must be"), ("err_weight", "weight"),
                                        ("err_lebesgue", "lebesgue"), ("err_float_missing", "sample_f")])
def test_bad_configs_are_errors(samplers, name, words):
    r = samplers[name]
    assert r["verdict"] == "ERROR" and words in r["message"]
    assert sum(r["counts"].values()) == 0


def test_report_names_worst_points_regions_and_counts(samplers_exe):
    out = subprocess.run([samplers_exe, "4096", "report"], capture_output=True, text=True).stdout
    block = out[out.index("isval check bug_branch:"):out.index("isval check bug_no_inv_pi")]
    assert "FAIL --" in block and "counts: PASS" in block and "DISCONTINUITY" in block
    assert "failing u-cells (4 bins per axis, joint)" in block
    assert "u1 in [0.25, 0.5) x u2 in [0, 0.25): 256/256 failing (100.0%)" in block
    assert "bounding box of failing set" in block and "worst failing points" in block
    assert "ratio=2 " in block and "seed 1" in block and "tol = 8*" in block
    assert "tol = 8*est + noise" in block and "passed by stage 1" in block
    cone = out[out.index("isval check bug_cone_param:"):out.index("isval check bug_nan")]
    assert "failing param bins:" in cone and "cos_max in [0.7, 0.9)" in cone


# --------------------------------------------------------------------------- same method as fd.py
def _numpy_samplers():
    def concentric(U, P, bug=False):
        a, b = 2 * U[:, 0] - 1, 2 * U[:, 1] - 1
        m = np.abs(a) > np.abs(b)
        with np.errstate(all="ignore"):
            phi = np.where(m, np.pi / 4 * (b / a), np.pi / 2 - (np.pi / 2 if bug else np.pi / 4) * (a / b))
        r = np.where(m, a, b)
        return np.stack([r * np.cos(phi), r * np.sin(phi)], 1)

    def cos_hemi(U, P):
        r, phi = np.sqrt(U[:, 0]), 2 * np.pi * U[:, 1]
        return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - U[:, 0])], 1)

    def sphere_f(U, P):
        U = U.astype(np.float32)
        z = np.float32(1) - np.float32(2) * U[:, 0]
        r = np.sqrt(np.maximum(np.float32(0), np.float32(1) - z * z))
        phi = np.float32(2 * np.pi) * U[:, 1]
        return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1).astype(np.float64)

    disk = lambda x, P: np.full(len(x), 1 / np.pi)
    return {
        "concentric": (concentric, disk, 2, "lebesgue", "float64"),
        "bug_branch": (lambda U, P: concentric(U, P, True), disk, 2, "lebesgue", "float64"),
        "cos_hemi": (cos_hemi, lambda x, P: x[:, 2] / np.pi, 3, "surface", "float64"),
        "sphere_f": (sphere_f, lambda x, P: np.full(len(x), np.float32(1 / (4 * np.pi)), dtype=np.float64),
                     3, "surface", "float32"),
    }


@pytest.mark.parametrize("case", ["concentric", "bug_branch", "cos_hemi", "sphere_f"])
def test_point_classes_agree_with_python_engine(points_exe, case):
    """isval_check_point() and fd.fd_identity() classify the same points alike."""
    u = fd.quantise(sobol(2, 4096, 11))
    sample, pdf, m, measure, prec = _numpy_samplers()[case]
    py = fd.fd_identity(sample, pdf, u, np.zeros((len(u), 0)), m=m, measure=measure, precision=prec)
    text = "\n".join(f"{a:.17g} {b:.17g}" for a, b in u)
    out = subprocess.run([points_exe, case], input=text, capture_output=True, text=True).stdout.split()
    c_status = np.array(out[0::3], dtype=int)
    assert len(c_status) == len(u)
    agree = np.mean(c_status == py.status)
    assert agree >= 0.995, (agree, np.bincount(c_status, minlength=6), py.counts())
    # never a pass in one and a failure in the other
    bad = lambda s: np.isin(s, fd.BAD)
    assert not np.any((c_status == fd.PASS) & bad(py.status))
    assert not np.any(bad(c_status) & (py.status == fd.PASS))
    if case == "concentric":    # kinks on the diagonals: discontinuous points straddle them
        disc = u[c_status == fd.DISCONTINUITY]
        assert len(disc) > 0
        dist = np.minimum(np.abs(disc[:, 0] - disc[:, 1]), np.abs(disc[:, 0] + disc[:, 1] - 1))
        assert dist.max() <= 4 * H_DOUBLE


# --------------------------------------------------------------------------- example and module
def test_example_make_test(tmp_path):
    """examples/c builds with cc and exits 0: correct samplers pass, the broken one fails."""
    ex = tmp_path / "example"
    shutil.copytree(os.path.join(ROOT, "examples", "c"), ex, ignore=shutil.ignore_patterns("build"))
    gen = os.path.join(ROOT, "generated", "c")     # committed and in sync (gen --check)
    proc = subprocess.run(["make", "-C", str(ex), "test", "CC=cc", f"ISVAL_INCLUDE={INCLUDE}",
                           f"GENERATED={gen}", f"ROOT={ROOT}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "OK: 0 unexpected result(s)" in proc.stdout
    assert "ok: buggy_concentric_disk fails, in the |2u1-1| <= |2u2-1| branch only" in proc.stdout
    assert proc.stdout.count("ok: ") == 6


def test_harness_path_and_write_harness(tmp_path):
    path = harness_path()
    assert os.path.samefile(path, os.path.join(INCLUDE, "isval_check.h"))
    dest = write_harness(str(tmp_path / "out" / "dir"))
    assert dest.endswith("isval_check.h")
    with open(dest, "rb") as a, open(path, "rb") as b:
        assert a.read() == b.read()


# --------------------------------------------------------------------------- every spec's reference
def _c_expr(expr: sp.Expr, spec, arrays: dict[str, tuple]) -> str:
    names = {s: f"{arr}[{i}]" for arr, syms in arrays.items() for i, s in enumerate(syms)}
    return CPrinter("double", names).doprint(expr)


def _spec_entry(spec) -> dict:
    measure = {"lebesgue": "ISVAL_LEBESGUE", "surface": "ISVAL_SURFACE", "density": "ISVAL_DENSITY"}
    entry = {"name": spec.name, "n": spec.n, "m": spec.m, "n_params": len(spec.params),
             "lo": [repr(p.lo_f) for p in spec.params], "hi": [repr(p.hi_f) for p in spec.params],
             "measure": measure[spec.measure.kind], "weight": None, "p_in": None}
    if spec.measure.kind == "density":
        entry["weight"] = _c_expr(spec.measure.density, spec,
                                  {"x": spec.outputs, "params": spec.param_symbols})
    if sp.sympify(spec.input_pdf) != 1:
        entry["p_in"] = _c_expr(spec.input_pdf, spec, {"u": spec.inputs, "params": spec.param_symbols})
    entry["margin"] = _margin_terms(spec)
    return entry


def _margin_terms(spec) -> "list[str] | None":
    """C terms whose minimum is ``domains.margin`` (the relative signed margin, >= 0 inside,
    as check-impl computes it; the sphere's "inside within the band" is the harness's band):
    box bounds ±(x_k - b)/(1 + |x_k| + |b|), where-relations g/(1 + |a| + |b|) (±1 for an
    (in)equation), the unit sphere -| |x| - 1 |.  None for the triangle domain (not tested)."""
    arrays = {"x": spec.outputs, "params": spec.param_symbols}
    terms = []
    if spec.support.domain == "triangle":
        return None
    if spec.support.domain == "sphere":
        terms.append("isval_margin_unit_sphere(x, params)")
    for sym, lo, hi in spec.support.box:
        for bound, sign in ((lo, 1), (hi, -1)):
            if bound in (sp.oo, -sp.oo):
                continue
            terms.append(_c_expr(sign * (sym - bound) / (1 + sp.Abs(sym) + sp.Abs(bound)), spec, arrays))
    for rel in spec.support.where:
        if not isinstance(rel, sp.core.relational.Relational) or isinstance(rel, (sp.Eq, sp.Ne)):
            terms.append(f"(({_c_expr(rel, spec, arrays)}) ? 1.0 : -1.0)")
            continue
        a, b = rel.lhs, rel.rhs
        g = a - b if isinstance(rel, (sp.StrictGreaterThan, sp.GreaterThan)) else b - a
        terms.append(f"({_c_expr(g, spec, arrays)}) / ({_c_expr(1 + sp.Abs(a) + sp.Abs(b), spec, arrays)})")
    return terms


@pytest.fixture(scope="module")
def spec_results(tmp_path_factory) -> tuple[dict[str, dict], dict[str, object]]:
    tmp = tmp_path_factory.mktemp("specs")
    from isval_sym.mixture_prove import is_mixture_path   # multi-lobe specs: test_harness_mixture
    paths = sorted(p for p in glob.glob(os.path.join(ROOT, "specs", "*.yaml")) +
                   glob.glob(os.path.join(ROOT, "specs", "broken", "*.yaml")) if not is_mixture_path(p))
    specs = [load_spec(p) for p in paths]
    # the committed generated/c headers: test_codegen's test_repo_generated_in_sync and
    # `isval gen --check` prove they are what the specs generate (not generated again here)
    gen = os.path.join(ROOT, "generated", "c")
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(HERE), undefined=jinja2.StrictUndefined)
    (tmp / "driver.c").write_text(env.get_template("specs_driver.c.j2").render(
        specs=[_spec_entry(s) for s in specs]))
    exe = _build(str(tmp / "driver"), [str(tmp / "driver.c")], STRICT_C,
                 includes=[gen, os.path.join(gen, "broken")])
    proc = subprocess.run([exe, "4096"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return _results(proc.stdout), {s.name: s for s in specs}


def test_every_correct_reference_passes(spec_results):
    results, specs = spec_results
    correct = [s for s in specs.values() if s.expect is None or s.expect.verdict != "FAILED"]
    assert len(correct) >= 15
    for s in correct:
        for prec in ("double", "float"):
            r = results[f"{s.name}/{prec}"]
            assert r["verdict"] == "PASS" and r["failing"] == 0, (s.name, prec, r["message"], r["worst"][:1])
            e = r["edges"]    # edge probes: no failure, no warning (support tested except triangles)
            assert e["probes"] > 0 and e["failing"] == 0 and e["warnings"]["count"] == 0, (s.name, prec, e)
            assert e["reference"] and e["support"] == (s.support.domain != "triangle"), s.name
    # the Box-Muller reference is itself Inf/NaN at u1 = 0: those probes are skipped
    assert results["box_muller/float"]["edges"]["skipped_reference_nonfinite"] == 9


def test_every_broken_identity_reference_fails(spec_results):
    """Broken specs whose expect.check is "identity" FAIL; the others (normalisation,
    coverage/fold, sign) are out of scope for a local pointwise check."""
    results, specs = spec_results
    broken = [s for s in specs.values() if s.expect is not None and s.expect.verdict == "FAILED"
              and s.expect.check == "identity"]
    assert len(broken) >= 8
    for s in broken:
        for prec in ("double", "float"):
            r = results[f"{s.name}/{prec}"]
            assert r["verdict"] == "FAIL" and r["failing"] > 0, (s.name, prec, r["message"])
            if s.expect.ratio is not None and prec == "double" and r["worst"][0]["status"] == "FAIL":
                assert r["worst"][0]["ratio"] == pytest.approx(s.expect.ratio, rel=1e-4), s.name


def test_stage1_pass_costs_nine_sampler_calls(tmp_path):
    """n = 2, interior point, smooth correct sampler: stage 1 decides with T(u) and T(u ± t/2 e_k),
    T(u ± t e_k) (1 + 4n = 9 calls); a point near the concentric disk's anti-diagonal kink
    (distance t/3, where the 4th difference vanishes) takes the full stencil (> 9 calls)."""
    src = tmp_path / "calls.c"
    src.write_text(
        '#include <stdio.h>\n#include "isval_check.h"\n#include "test_samplers.h"\n'
        "static long calls;\n"
        "static void hemi(const double *u, const double *p, double *x) { ++calls; cos_hemi(u, p, x); }\n"
        "static void disk(const double *u, const double *p, double *x) { ++calls; concentric(u, p, x); }\n"
        "int main(void) { isval_config c; isval_point pt; double u[2] = {0.3, 0.6};\n"
        "  double v[2] = {0.25, 0.75 - 0x1.55p-13};  /* u1 + u2 = 1 - 1.33 * 2^-13 ~ 1 - t/3 */\n"
        "  int s; isval_config_init(&c, 2, 3); c.sample = hemi; c.pdf = cos_hemi_pdf;\n"
        "  s = isval_check_point(&c, u, NULL, &pt); printf(\"%d %ld\\n\", s, calls);\n"
        "  isval_config_init(&c, 2, 2); c.sample = disk; c.pdf = disk_pdf; calls = 0;\n"
        "  s = isval_check_point(&c, v, NULL, &pt); printf(\"%d %ld\\n\", s, calls); return 0; }\n")
    exe = _build(str(tmp_path / "calls"), [str(src)], STRICT_C, includes=[HERE])
    out = subprocess.run([exe], capture_output=True, text=True).stdout.split()
    assert out[:2] == ["0", "9"]
    assert int(out[2]) == fd.DISCONTINUITY and int(out[3]) > 9
