"""Triangle in space (support domain ``triangle``): loader, quadrature, cells, checks.

The bundled spec specs/uniform_triangle_3d.yaml samples the triangle (0,0,0), (1,0,0),
(0,1,h), h in [0, 2], area sqrt(1 + h²)/2; specs/broken/triangle_3d_projected_area.yaml
uses the xy-projected area (pdf 2), ratio sqrt(1 + h²).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import cli_each
from isval_sym import check_impl, codegen
from isval_sym import domains as domain
from isval_sym.domains import triangle as triangle_domain
from isval_sym.compiled import compiled
from isval_sym.coverage import check_coverage
from isval_sym.errors import SpecError
from isval_sym.qmc import replicate_seeds
from isval_sym.spec import load_spec, load_spec_text
from isval_sym.symbolic import prove_normalisation
from isval_sym.budget import Budget

ROOT = Path(__file__).resolve().parent.parent
GOOD = ROOT / "specs" / "uniform_triangle_3d.yaml"
BROKEN = ROOT / "specs" / "broken" / "triangle_3d_projected_area.yaml"
TEXT = GOOD.read_text()
VERTS = "vertices: [[0, 0, 0], [1, 0, 0], [0, 1, h]]"


def area(h: float) -> float:
    return math.sqrt(1 + h * h) / 2


def good():
    return load_spec(str(GOOD))


def with_verts(verts: str, text: str = TEXT):
    assert VERTS in text
    return load_spec_text(text.replace(VERTS, verts), "t.yaml")


# ----------------------------------------------------------------------------- loader

def test_loads_vertices_as_param_expressions():
    s = good()
    assert s.support.domain == "triangle" and len(s.support.vertices) == 3
    h = s.params[0].symbol
    assert s.support.vertices[2] == (0, 1, h)
    assert all(len(v) == 3 for v in s.support.vertices)


@pytest.mark.parametrize("verts,field,words", [
    ("vertices: [[0, 0, 0], [1, 0, 0]]", "support.vertices", "three vertices"),
    ("vertices: [[0, 0, 0], [1, 0, 0], [0, 1]]", "support.vertices[2]", "three coordinates"),
    ("vertices: [[0, 0, 0], [1, 0, 0], [0, 1, x]]", "support.vertices[2][2]", "params only"),
    ("vertices: [[0, 0, 0], [u1, 0, 0], [0, 1, h]]", "support.vertices[1][0]", "params only"),
    ("vertices: [[0, 0, 0], [1, 0, q], [0, 1, h]]", "support.vertices[1][2]", "unknown name"),
    ("vertices: [[0, 0, 0], [1, 1, 1], [2, 2, 2]]", "support.vertices", "zero area"),
    ("vertices: [[0, 0, 0], [1, 0, 0], [0, 1, 'sqrt(-1)']]", "support.vertices[2][2]", "finite real"),
    ("vertices: 3", "support.vertices", "three vertices"),
])
def test_vertex_errors_name_the_field(verts, field, words):
    with pytest.raises(SpecError) as err:
        with_verts(verts)
    assert err.value.field == field and words in err.value.message
    assert "\n" not in str(err.value)


def test_domain_combination_errors():
    no_verts = TEXT.replace(VERTS, "")
    with pytest.raises(SpecError) as err:
        load_spec_text(no_verts, "t.yaml")
    assert err.value.field == "support.vertices"
    with pytest.raises(SpecError) as err:       # triangle needs measure surface
        load_spec_text(TEXT.replace("measure: surface", "measure: lebesgue"), "t.yaml")
    assert err.value.field in ("output", "support.domain")
    with pytest.raises(SpecError) as err:       # vertices on a sphere domain
        load_spec_text(TEXT.replace("domain: triangle", "domain: sphere"), "t.yaml")
    assert err.value.field == "support.vertices"
    with pytest.raises(SpecError) as err:
        load_spec_text(TEXT.replace(VERTS, VERTS + "\n  box: {x: [0, 1]}"), "t.yaml")
    assert err.value.field == "support.box"


# ----------------------------------------------------------------------------- domain

def rqmc(spec, f, params, n=2 ** 12, r=8, warp=False):
    vals = []
    for s in replicate_seeds(5, r):
        S = domain.sample_support(spec, params, n, s, warp=warp)
        vals.append(np.sum(S.weight * np.where(S.inside, f(S.x), 0.0)))
    return float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(r))


@pytest.mark.parametrize("h", [0.0, 0.7, 2.0])
def test_area_and_first_moments(h):
    s = good()
    P = np.array([h])
    S = domain.sample_support(s, P, 4096, 0)
    assert S.x.shape == (4096, 3) and S.n_cells == 16 and len(S.cell_names) == 16
    assert np.isclose(S.weight.sum(), area(h), rtol=1e-13)        # constant integrand: exact
    # every point on the triangle: z = h y, b1, b2 >= 0, b1 + b2 <= 1
    assert np.allclose(S.x[:, 2], h * S.x[:, 1], atol=1e-15)
    assert np.all(S.x[:, :2] >= -1e-15) and np.all(S.x[:, 0] + S.x[:, 1] <= 1 + 1e-15)
    # ∫ x dA = area/3 (centroid (1/3, 1/3, h/3)); ∫ z² dA = area·h²/6
    for warp in (False, True):
        for f, want in ((lambda x: x[:, 0], area(h) / 3), (lambda x: x[:, 2], area(h) * h / 3),
                        (lambda x: x[:, 2] ** 2, area(h) * h * h / 6),
                        (lambda x: x[:, 0] * x[:, 1], area(h) / 12)):
            m, se = rqmc(s, f, P, warp=warp)
            assert abs(m - want) <= 6 * se + 1e-12, (warp, m, want, se)
            assert se < 2e-3


def test_general_triangle_with_param_vertices():
    text = TEXT.replace(VERTS, "vertices: [[1, 2, 3], ['1 + h', 2, 3.5], [0, '2 + h', 3]]")
    s = load_spec_text(text, "t.yaml")
    P = np.array([1.5])
    v = np.array([[1, 2, 3], [2.5, 2, 3.5], [0, 3.5, 3]], dtype=float)
    A = np.linalg.norm(np.cross(v[1] - v[0], v[2] - v[0])) / 2
    S = domain.sample_support(s, P, 2 ** 13, 3)
    assert np.isclose(S.weight.sum(), A, rtol=1e-13)
    m, se = rqmc(s, lambda x: x[:, 1], P)
    assert abs(m - A * v[:, 1].mean()) <= 6 * se + 1e-12
    counts = np.bincount(S.cell, minlength=16)
    assert S.cell.min() >= 0 and np.all(np.abs(counts / len(S.x) - 1 / 16) < 2e-3)
    assert np.allclose(triangle_domain.geometry(s, P).vertices, v)


def test_cells_equal_area_and_consistent():
    s = good()
    for h in (0.0, 1.3):
        P = np.array([h])
        for k in (2, 3, 4):
            S = domain.sample_support(s, P, 2 ** 14, 1, cells_per_axis=k)
            assert S.n_cells == k * k
            assert np.array_equal(S.cell, domain.cell_of(s, S.x, P, k))
            frac = np.bincount(S.cell, weights=S.weight, minlength=k * k) / area(h)
            assert np.all(np.abs(frac - 1 / k ** 2) < 2e-3), frac       # equal area
    names = domain.sample_support(s, np.array([1.0]), 16, 0).cell_names
    assert names[0] == "sub-triangle 0 (barycentric b0∈[0.75,1], b1∈[0,0.25], b2∈[0,0.25])"
    assert len(set(names)) == 16


def test_cell_centroids_and_outside_points():
    s = good()
    P = np.array([1.0])
    k = 4
    # centroids of up cells (i, j): b1 = (i + 1/3)/k, b2 = (j + 1/3)/k; down: (i + 2/3)/k, (j + 2/3)/k
    pts, want = [], []
    for j in range(k):
        for i in range(k - j):
            for down in ((0, 1) if i + j <= k - 2 else (0,)):
                b1, b2 = (i + (1 + down) / 3) / k, (j + (1 + down) / 3) / k
                pts.append([b1, b2, b2])
                want.append(len(want))
    assert np.array_equal(domain.cell_of(s, np.array(pts), P, k), want)
    bad = np.array([[0.2, 0.2, 0.2 + 1e-4],       # off the plane
                    [0.6, 0.6, 0.6],              # b1 + b2 > 1
                    [-0.01, 0.5, 0.5],            # b1 < 0
                    [np.nan, 0.1, 0.1],
                    [1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 0.0]])   # vertices: inside
    assert domain.cell_of(s, bad, P, k).tolist() == [-1, -1, -1, -1, 6, 15, 0]
    # round-off band: 1e-9 off the plane or across an edge still counts as on the triangle
    assert domain.cell_of(s, np.array([[0.3, 0.3, 0.3 + 1e-9], [-1e-9, 0.5, 0.5]]), P, k).min() >= 0


def test_where_mask_and_where_restricted_integral():
    text = TEXT.replace(VERTS, VERTS + "\n  where: ['x > y']")
    s = load_spec_text(text, "t.yaml")
    P = np.array([0.5])
    S = domain.sample_support(s, P, 2 ** 12, 0)
    assert np.array_equal(S.inside, S.x[:, 0] > S.x[:, 1])
    m, se = rqmc(s, lambda x: np.ones(len(x)), P)
    assert abs(m - area(0.5) / 2) <= 6 * se + 1e-12


def test_degenerate_at_params_is_spec_error():
    with pytest.raises(SpecError) as err:           # zero area for every h: a load error
        with_verts("vertices: [[0, 0, 0], [1, 0, 0], [h, 0, 0]]")
    assert err.value.field == "support.vertices"
    s = with_verts("vertices: [[0, 0, 0], [1, 0, 0], [0, 'h - 1', 0]]")   # degenerate at h = 1 only
    assert domain.sample_support(s, np.array([0.5]), 16, 0).weight.sum() == pytest.approx(0.25)
    with pytest.raises(SpecError) as err:
        domain.sample_support(s, np.array([1.0]), 16, 0)
    assert err.value.field == "support.vertices" and "degenerate" in err.value.message


# ----------------------------------------------------------------------------- symbolic normalisation

def test_symbolic_normalisation_of_triangle():
    res = prove_normalisation(good(), Budget(8.0))
    assert res.status == "PROVED", res.message
    assert "triangle" in res.evidence["coordinates"]
    res = prove_normalisation(load_spec(str(BROKEN)), Budget(8.0))
    assert res.status == "FAILED" and "sqrt(h**2 + 1)" in res.evidence["integral"]
    half = load_spec_text(TEXT.replace(VERTS, VERTS + "\n  where: ['x > y']"), "t.yaml")
    res = prove_normalisation(half, Budget(8.0))
    assert res.status in ("FAILED", "UNKNOWN")      # only half the mass: never PROVED
    if res.status == "FAILED":
        assert res.evidence["value"] == pytest.approx(0.5)


# ----------------------------------------------------------------------------- prove (CLI)

def test_cli_verdicts():
    res = cli_each.isval("prove", str(GOOD.relative_to(ROOT)), str(BROKEN.relative_to(ROOT)), "--json", "--quiet",
                         "-j", "1", cwd=ROOT, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    good_r, bad_r = doc["results"]
    assert good_r["verdict"] == "PROVED"
    assert {c["check"]: c["status"] for c in good_r["checks"]} == {
        "identity": "PROVED", "sign": "PROVED", "normalisation": "PROVED", "inverse": "PROVED"}
    assert bad_r["verdict"] == "FAILED" and bad_r["expectation_met"] is True
    ident = next(c for c in bad_r["checks"] if c["check"] == "identity")
    assert ident["status"] == "FAILED"
    w = ident["where"]
    assert "constant_ratio" not in w or not w["constant_ratio"]
    # the ratio is sqrt(1 + h^2): the worst points sit at large h and say so
    for pt in w["worst"]:
        assert pt["ratio"] == pytest.approx(math.sqrt(1 + pt["params"]["h"] ** 2), rel=1e-6)
        assert pt["params"]["h"] > 1.5
    assert {c["cell"]["h"][0] for c in w["param_cells"]} >= {0.5, 1.0, 1.5}
    norm = next(c for c in bad_r["checks"] if c["check"] == "normalisation")
    assert norm["status"] == "FAILED"


# ----------------------------------------------------------------------------- coverage

FOLD = TEXT.replace("  - b1: u2*s\n  - b2: s*(1 - u2)",
                    "  - v: Min(u2, 1 - u2)\n  - b1: v*s\n  - b2: s*(1 - v)") \
    .replace("name: uniform_triangle_3d", "name: fold_triangle_3d") \
    .replace("expect: {verdict: PROVED}", "expect: {verdict: FAILED, check: coverage, diagnosis: fold}")


def test_coverage_passes_for_correct_spec():
    res = check_coverage(good(), points=2 ** 13)
    assert res.status == "VERIFIED", res.message
    assert res.evidence["n_cells"] == 16


def test_coverage_catches_fold_on_triangle(tmp_path):
    assert "Min(u2, 1 - u2)" in FOLD
    path = tmp_path / "fold_triangle_3d.yaml"
    path.write_text(FOLD)
    s = load_spec(str(path))
    res = check_coverage(s, points=2 ** 13)
    assert res.status == "FAILED"
    w = res.where
    # u2 <= 1/2 only: b1 <= b2 covered twice, b1 > b2 never
    assert w["over_covered"] and w["under_covered"]
    for row in w["over_covered"]:
        assert row["name"].startswith("sub-triangle")
    assert any(abs(r["ratio"] - 2.0) < 0.1 for r in w["over_covered"])
    assert any(r["ratio"] == 0.0 for r in w["under_covered"])
    names = domain.sample_support(s, np.zeros(1), 16, 0).cell_names
    # cells are identified by index; check the geometry through their centroids
    over = {r["cell"] for r in w["over_covered"]}
    under = {r["cell"] for r in w["under_covered"]}
    assert not over & under and len(names) == 16
    pair = w["fold_pairs"][0]
    sf = compiled(s).T
    P = np.array([list(w["params"].values())])
    a = sf(np.array([list(pair["u"].values())]), P)
    b = sf(np.array([list(pair["u_prime"].values())]), P)
    assert np.linalg.norm(a - b) < 1e-4


# ----------------------------------------------------------------------------- impl and codegen

def test_check_impl_of_hand_written_c():
    rep = check_impl(str(GOOD), c=str(ROOT / "tests" / "impls" / "uniform_triangle_3d.c"),
                     points=2 ** 12, compare_samples=True)
    st = {c.check: c.status for c in rep.checks}
    assert rep.verdict == "VERIFIED", st
    for check in ("self-consistency", "pdf-vs-reference", "sample-vs-reference", "sanity", "coverage"):
        assert st[check] == "VERIFIED", (check, st)


def test_check_impl_catches_projected_area_pdf(tmp_path):
    src = (ROOT / "tests" / "impls" / "uniform_triangle_3d.c").read_text()
    bad = tmp_path / "bad.c"
    bad.write_text(src.replace("return 2.0 / sqrt(g22);", "return 2.0;"))
    rep = check_impl(str(GOOD), c=str(bad), points=2 ** 12)
    st = {c.check: c.status for c in rep.checks}
    assert rep.verdict == "FAILED"
    assert st["self-consistency"] == st["pdf-vs-reference"] == st["normalisation"] == "FAILED"
    assert st["sanity"] == "VERIFIED"


def test_support_margin_triangle():
    s = good()
    x = np.array([[0.2, 0.3, 0.3], [0.6, 0.6, 0.6], [0.2, 0.2, 0.3], [0.2, 0.3, 0.3 + 1e-12]])
    P = np.ones((4, 1))
    m = domain.margin(s, x, P, 1e-9)
    assert m[0] == pytest.approx(0.2) and m[1] < 0 and m[2] < -1e-9 and m[3] > 0


def test_codegen_support_pdf_uses_barycentric_conditions():
    s = good()
    f = sp.lambdify(tuple(s.outputs) + s.param_symbols, codegen.support_pdf(s), "numpy")
    h = 1.5
    want = 1 / area(h)
    assert f(0.2, 0.3, 0.3 * h, h) == pytest.approx(want)
    assert f(0.6, 0.6, 0.6 * h, h) == 0          # b1 + b2 > 1
    assert f(-0.1, 0.3, 0.3 * h, h) == 0         # b1 < 0
    assert f(0.3, -0.1, -0.1 * h, h) == 0        # b2 < 0
    assert "triangle in R^3 (area measure) with vertices (0, 0, 0), (1, 0, 0), (0, 1, h)" in \
        "".join(codegen.generate(s, "c").values())


def test_margin_of_all_rows_at_once_equals_the_per_row_triangles() -> None:
    """The vectorised margin (every row's triangle evaluated at once) equals the per-row path."""
    import numpy as np
    from isval_sym.domains import triangle as tri
    from isval_sym.spec import load_spec
    spec = load_spec(str(Path(__file__).resolve().parents[1] / "specs" / "uniform_triangle_3d.yaml"))
    rng = np.random.default_rng(1)
    N = 500
    P = rng.uniform(0, 2, (N, len(spec.params)))
    x = rng.normal(size=(N, 3))
    fast = tri._margin_all_rows(spec, x, P, 1e-9)
    slow = np.empty(N)
    for sel, pv in tri.grouped_by_params(P, N):
        b, off = tri.barycentric(spec, x[sel], pv)
        slow[sel] = np.where(off <= 1e-9, np.min(b, axis=1), -off)
    assert fast is not None
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-15)
