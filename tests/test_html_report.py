"""--html: the page, its pictures and the outlined regions, checked against known bugs.

The failing regions are read back from the data the page embeds (the same shapes the
pictures outline) and compared with where each bug is: the lower-hemisphere pdf of
cosine_hemisphere_pdf_lower_hemisphere (mass the sampler never delivers, z < 0), the
concentric branch bug (ratio 2 where |2u2-1| > |2u1-1|), the z = |1 - 2u1| fold (upper
hemisphere twice, lower never).  A real headless chromium then loads each page.
"""
from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from isval_sym import pictures
from isval_sym.outlines import outlines, parse_cell_name, parse_value
from isval_sym.spec import load_spec

from cli_each import isval_each

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"


def page_data(page: Path) -> dict:
    m = re.search(r'<script type="application/json" id="isval-data">(.*?)</script>', page.read_text(), re.S)
    assert m, "page has no isval-data blob"
    return json.loads(m.group(1))


# ----------------------------------------------------------------------------- fast: parsing


def test_parse_values_and_cell_names() -> None:
    assert parse_value("3π/2") == pytest.approx(1.5 * math.pi)
    assert parse_value("π") == pytest.approx(math.pi) and parse_value("-π/4") == pytest.approx(-math.pi / 4)
    assert parse_value("0") == 0.0 and parse_value("-∞") == -math.inf and parse_value("0.125") == 0.125
    assert parse_cell_name("z∈[-1,-0.5), φ∈[3π/2,2π)") == {"z": [-1.0, -0.5],
                                                           "φ": [pytest.approx(1.5 * math.pi),
                                                                 pytest.approx(2 * math.pi)]}
    assert parse_cell_name("x∈[0.5,1), y∈[-0.5,0)") == {"x": [0.5, 1.0], "y": [-0.5, 0.0]}
    assert parse_cell_name("sub-triangle 3 (barycentric b0∈[0,0.25], b1∈[0.5,0.75])") is None


def test_outlines_classify_holes_and_multiple_cover() -> None:
    doc = {"checks": [
        {"check": "coverage", "status": "FAILED", "where": {
            "over_covered": [{"kind": "cell", "name": "z∈[0,0.5), φ∈[0,π/2)", "ratio": 2.0, "sample": 0.125,
                              "pdf": 0.0625},
                             {"kind": "interval", "name": "z∈[0,1)", "ratio": 2.0}],
            "under_covered": [{"kind": "cell", "name": "z∈[-1,-0.5), φ∈[0,π/2)", "ratio": 0.0, "sample": 0.0,
                               "pdf": 0.0625}],
            "u_cells": [{"cell": {"u1": [0, 0.25], "u2": [0, 0.25]}, "fail_fraction": 1.0}],
            "bbox": {"u1": [0.1, 0.2], "u2": [0.0, 0.3]},
            "fold_pairs": [{"u": {"u1": 0.1, "u2": 0.2}, "u_prime": {"u1": 0.9, "u2": 0.2}, "x": [0, 0, 1]}]}},
        {"check": "identity", "status": "VERIFIED", "where": {"u_cells": [{"cell": {}, "fail_fraction": 0}]}}]}
    kinds = [(s["space"], s["kind"]) for s in outlines(doc)]
    assert kinds == [("u", "u_cell"), ("u", "bbox"), ("u", "fold_pair"),
                     ("support", "multiply_covered"), ("support", "hole")]


def test_residual_grid_is_where_the_concentric_branch_bug_is() -> None:
    spec = load_spec(str(ROOT / "specs/broken/concentric_disk_branch_bug.yaml"))
    r = pictures.residual_grid(spec)
    t = (np.arange(pictures.RESOLUTION) + 0.5) / pictures.RESOLUTION
    U1, U2 = np.meshgrid(t, t)
    a, b = np.abs(2 * U1 - 1), np.abs(2 * U2 - 1)
    assert np.all(np.abs(r[b > a + 0.02] - 1.0) < 1e-9)      # ratio 2 there: residual 1
    assert np.all(r[a > b + 0.02] < 1e-9)                     # the other branch is right


def test_param_slice_residual_is_zero_for_a_correct_spec_and_not_for_a_broken_one() -> None:
    good = pictures.residual_param_grid(load_spec(str(ROOT / "specs/ggx_isotropic.yaml")))
    bad = pictures.residual_param_grid(load_spec(str(ROOT / "specs/broken/ggx_alpha_squared_confusion.yaml")))
    assert good.shape == bad.shape == (pictures.RESOLUTION, pictures.RESOLUTION)
    assert np.nanmax(good) < 1e-9
    assert np.nanmin(bad) > 1e-6
    assert pictures.residual_param_grid(load_spec(str(ROOT / "specs/uniform_sphere.yaml"))) is None


# ----------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("html")
    runs = {
        "lower": ("prove", "specs/broken/cosine_hemisphere_pdf_lower_hemisphere.yaml", "-j", "1"),
        "branch": ("prove", "specs/broken/concentric_disk_branch_bug.yaml", "-j", "1"),
        "fold": ("check-impl", "specs/uniform_sphere.yaml", "--c", "tests/impls/folds/abs_sphere.c",
                 "--points", "4096", "--json"),
    }
    found = {}
    # the three commands forked from one warmed interpreter (cli_each: cli.main per argv, as `isval` runs it)
    done = isval_each([[*args, "--html", str(out / key)] for key, args in runs.items()], ROOT, timeout=900)
    for (key, args), res in zip(runs.items(), done):
        assert res.returncode in (0, 1), res.stderr
        found[key] = out / key / "index.html"
        assert found[key].is_file(), res.stderr
        if "--json" in args:
            (out / f"{key}.json").write_text(res.stdout)
            found[f"{key}_json"] = out / f"{key}.json"
    return found


def support_shapes(data: dict, kind: str, check: str | None = None) -> list[dict]:
    return [s for r in data["reports"] for s in r["outlines"]
            if s["space"] == "support" and s["kind"] == kind and (check is None or s["check"] == check)]


@pytest.mark.slow
def test_lower_hemisphere_pdf_outlines_holes_below_the_equator(pages: dict[str, Path]) -> None:
    data = page_data(pages["lower"])
    assert data["reports"][0]["verdict"] == "FAILED" and data["reports"][0]["expectation_met"] is True
    holes = support_shapes(data, "hole", "normalisation")
    assert len(holes) == 8                                    # every z < 0 cell of the 4x4 grid
    assert all(h["box"]["z"][1] <= 0 for h in holes)
    assert all(s["box"]["z"][0] >= 0 for s in support_shapes(data, "multiply_covered"))
    assert any(f.endswith("_support_normalisation.png") for f in data["reports"][0]["figures"])


@pytest.mark.slow
def test_concentric_branch_bug_outlines_the_wrong_branch(pages: dict[str, Path]) -> None:
    data = page_data(pages["branch"])
    cells = [s for s in data["reports"][0]["outlines"] if s["check"] == "identity" and s["kind"] == "u_cell"]
    full = [c for c in cells if c["fail_fraction"] == 1.0]
    assert full, cells
    for c in full:      # the whole cell is in the |a| <= |b| branch (a = 2u1-1, b = 2u2-1)
        (x0, x1), (y0, y1) = c["box"]["u1"], c["box"]["u2"]
        amax = max(abs(2 * x0 - 1), abs(2 * x1 - 1))
        bmin = 0.0 if y0 <= 0.5 <= y1 else min(abs(2 * y0 - 1), abs(2 * y1 - 1))
        assert bmin >= amax, c
    worst = [s["u"] for s in data["reports"][0]["outlines"] if s["check"] == "identity" and s["kind"] == "worst"]
    assert worst and all(abs(2 * w["u2"] - 1) > abs(2 * w["u1"] - 1) for w in worst)


@pytest.mark.slow
def test_folded_implementation_outlines_the_fold(pages: dict[str, Path]) -> None:
    data = page_data(pages["fold"])
    twice, holes = support_shapes(data, "multiply_covered"), support_shapes(data, "hole")
    assert twice and holes
    assert all(s["box"]["z"][0] >= 0 and s["ratio"] == pytest.approx(2.0, rel=0.2) for s in twice)
    assert all(s["box"]["z"][1] <= 0 for s in holes)
    pairs = [s for s in data["reports"][0]["outlines"] if s["kind"] == "fold_pair"]
    assert pairs
    for p in pairs:     # z = |1 - 2u1|: u1 and 1 - u1 meet at the same point of the upper hemisphere
        assert p["u"]["u1"] + p["u_prime"]["u1"] == pytest.approx(1.0, abs=1e-6)
        assert p["x"][2] > 0


@pytest.mark.slow
def test_report_command_rebuilds_the_page_from_json(pages: dict[str, Path], tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    res, res_bad = isval_each([["report", str(pages["fold_json"]), "--html", str(tmp_path / "again")],
                               ["report", str(bad), "--html", str(tmp_path / "x")]], ROOT, timeout=600)
    assert res.returncode == 0, res.stderr
    again, first = page_data(tmp_path / "again" / "index.html"), page_data(pages["fold"])
    assert again["reports"][0]["outlines"] == first["reports"][0]["outlines"]
    assert again["reports"][0]["figures"] == first["reports"][0]["figures"]
    res = res_bad
    assert res.returncode == 2 and res.stderr.strip() == f"isval: error: {bad}: results: expected the output " \
        "of isval prove/check-impl --json"


def _chromium_ok() -> bool:
    if not os.path.exists(CHROMIUM):
        return False
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(not _chromium_ok(), reason="needs /usr/bin/chromium and playwright (.ci/run installs both)")
def test_pages_load_in_headless_chromium(pages: dict[str, Path]) -> None:
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            for key, page_path in pages.items():
                if page_path.suffix != ".html":
                    continue
                page = browser.new_page()
                errors: list[str] = []
                page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
                page.goto(page_path.as_uri(), wait_until="load")
                images = page.evaluate("Array.from(document.images).map(i => "
                                       "({src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}))")
                assert errors == [], (key, errors)
                assert len(images) >= 2, (key, images)
                assert all(im["ok"] for im in images), (key, images)
                blob = json.loads(page.evaluate("document.getElementById('isval-data').textContent"))
                assert blob == page_data(page_path)
                assert sorted(im["src"] for im in images) == sorted(f for r in blob["reports"] for f in r["figures"])
                page.close()
        finally:
            browser.close()

