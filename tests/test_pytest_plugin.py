"""The pytest plugin (isval_sym.pytest_plugin), the manifest format and assert_sampler.

pytest runs in a subprocess on temporary projects, so this suite's own session is not
the one under test.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from isval_sym.errors import SpecError
from isval_sym.manifest import load_manifest
from isval_sym.testing import assert_sampler

ROOT = Path(__file__).resolve().parents[1]
DISK = ROOT / "specs" / "uniform_disk_polar.yaml"
FOLD_SPEC = ROOT / "specs" / "broken" / "fold_abs_sphere.yaml"
QUADRANT_C = ROOT / "tests" / "impls" / "folds" / "quadrant_sign.c"
QUADRANT_PY = ROOT / "tests" / "impls" / "folds" / "quadrant_sign.py"


def pytest_run(cwd: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    # hypothesis's own plugin is not under test here (and costs each run an import)
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-p", "no:hypothesispytest",
                           *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def outcomes(junit: Path) -> dict[str, str]:
    """testcase name -> passed/failed/error/skipped from a --junitxml file."""
    out = {}
    for case in ET.parse(junit).getroot().iter("testcase"):
        kinds = [c.tag for c in case if c.tag in ("failure", "error", "skipped")]
        out[case.get("name")] = kinds[0] if kinds else "passed"
    return out


def write_manifest(tmp: Path, body: str) -> Path:
    path = tmp / "impls.yaml"
    path.write_text(textwrap.dedent(body))
    return path


# ----------------------------------------------------------------------------- manifest format


def test_manifest_resolves_paths_and_defaults(tmp_path: Path) -> None:
    path = write_manifest(tmp_path, f"""\
        implementations:
          - spec: {DISK}
            c: ../x/disk.c
            precision: float32
          - spec: disk.yaml
            py: my_pkg.samplers
            name: mine
            expect: {{verdict: FAILED, check: coverage}}
        """)
    a, b = load_manifest(str(path))
    assert a.name == "uniform_disk_polar[disk.c]" and a.c == str((tmp_path / "../x/disk.c").resolve())
    assert a.precision == "float32" and a.expect is None and a.points == 2 ** 14
    assert b.spec == str(tmp_path / "disk.yaml") and b.py == "my_pkg.samplers"     # a module name stays one
    assert b.expect is not None and (b.expect.verdict, b.expect.check) == ("FAILED", "coverage")


@pytest.mark.parametrize("body, field", [
    ("implementations:\n  - {spec: a.yaml, c: a.c, colour: red}\n", "implementations[0].colour"),
    ("implementations:\n  - {spec: a.yaml}\n", "implementations[0]"),
    ("implementations:\n  - {spec: a.yaml, c: a.c, py: a.py}\n", "implementations[0]"),
    ("implementations:\n  - {spec: a.yaml, py: a.py, precision: half}\n", "implementations[0].precision"),
    ("implementations:\n  - {spec: a.yaml, c: a.c, points: many}\n", "implementations[0].points"),
    ("implementations:\n  - {spec: a.yaml, c: a.c, expect: {verdict: PASS}}\n", "implementations[0].expect.verdict"),
    ("implementations:\n  - {spec: a.yaml, c: a.c}\n  - {spec: a.yaml, c: a.c}\n", "implementations[1].name"),
    ("implementations: []\n", "implementations"),
    ("implementations: [\n", "yaml"),
])
def test_bad_manifest_names_file_and_field(tmp_path: Path, body: str, field: str) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(body)
    with pytest.raises(SpecError) as err:
        load_manifest(str(path))
    assert err.value.file == str(path) and err.value.field == field


# ----------------------------------------------------------------------------- assert_sampler


def test_assert_sampler_raises_with_the_report_text() -> None:
    with pytest.raises(AssertionError) as err:
        assert_sampler(str(DISK), py=str(QUADRANT_PY), points=4096)
    text = str(err.value)
    assert "coverage: FAILED" in text and "over-covered" in text and "fold:" in text
    with pytest.raises(ValueError):
        assert_sampler(str(DISK), py=str(QUADRANT_PY), precision="double")


# ----------------------------------------------------------------------------- the plugin


def test_inert_without_isval(tmp_path: Path) -> None:
    """Without --isval (and no [tool.isval]) YAML files are not collected and nothing heavy is imported."""
    (tmp_path / "spec.yaml").write_text(DISK.read_text())
    (tmp_path / "test_plain.py").write_text(textwrap.dedent("""\
        import sys

        def test_nothing_heavy_loaded():
            assert "isval_sym.pytest_plugin" in sys.modules     # the plugin is loaded ...
            assert "sympy" not in sys.modules                    # ... and imported nothing heavy
            assert "isval_sym.prove" not in sys.modules
        """))
    res = pytest_run(tmp_path, "-q", "--junitxml", str(tmp_path / "j.xml"), str(tmp_path))
    assert res.returncode == 0, res.stdout + res.stderr
    assert outcomes(tmp_path / "j.xml") == {"test_nothing_heavy_loaded": "passed"}


def test_specs_and_manifest_as_items(tmp_path: Path) -> None:
    """A correct spec passes, a broken one that fails as its expect says passes, a folded
    implementation without expect fails with the localisation, -k and --junitxml work."""
    manifest = write_manifest(tmp_path, f"""\
        implementations:
          - name: quadrant_fold
            spec: {DISK}
            c: {QUADRANT_C}
            points: 4096
          - name: quadrant_fold_expected
            spec: {DISK}
            c: {QUADRANT_C}
            points: 4096
            expect: {{verdict: FAILED, check: coverage}}
        """)
    junit = tmp_path / "j.xml"
    res = pytest_run(tmp_path, "--isval", str(DISK), str(FOLD_SPEC), str(manifest), "-k", "not expected",
                     "--junitxml", str(junit), "-m", "isval", "--isval-html", str(tmp_path / "html"))
    got = outcomes(junit)
    assert got == {"uniform_disk_polar": "passed", "fold_abs_sphere": "passed", "quadrant_fold": "failure"}, \
        res.stdout[-3000:]
    assert res.returncode == 1
    assert "coverage: FAILED" in res.stdout and "over-covered" in res.stdout   # the CLI's localisation
    props = {(p.get("name"), p.get("value")) for p in ET.parse(junit).getroot().iter("property")}
    assert ("isval.check.coverage", "FAILED") in props and ("isval.verdict", "PROVED") in props
    assert "1 deselected" in res.stdout
    pages = sorted(p.parent.name for p in (tmp_path / "html").glob("*/index.html"))
    assert len(pages) == 3 and any("quadrant_fold" in p for p in pages), pages


def test_bad_manifest_is_a_collection_error(tmp_path: Path) -> None:
    manifest = write_manifest(tmp_path, "implementations:\n  - {spec: a.yaml, c: a.c, colour: red}\n")
    res = pytest_run(tmp_path, "--isval-manifest", str(manifest), "-q")
    assert res.returncode == 2 and "implementations[0].colour: unknown field" in res.stdout, res.stdout
    assert "Traceback" not in res.stdout


def test_tool_isval_table_collects_without_arguments(tmp_path: Path) -> None:
    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "disk.yaml").write_text(DISK.read_text())
    (tmp_path / "pyproject.toml").write_text('[tool.isval]\nspecs = ["specs"]\n')
    res = pytest_run(tmp_path, "--co", "-q")
    assert "specs/disk.yaml::disk" in res.stdout, res.stdout + res.stderr
    (tmp_path / "pyproject.toml").write_text('[tool.isval]\nspec = ["specs"]\n')
    res = pytest_run(tmp_path, "--co", "-q")
    assert res.returncode != 0 and "tool.isval.spec: unknown field" in res.stderr


def test_xdist_workers_rebuild_items_from_node_ids(tmp_path: Path) -> None:
    pytest.importorskip("xdist")
    junit = tmp_path / "j.xml"
    res = pytest_run(tmp_path, "--isval", str(DISK), str(FOLD_SPEC), "-n", "2", "--junitxml", str(junit))
    assert res.returncode == 0, res.stdout[-3000:]
    assert outcomes(junit) == {"uniform_disk_polar": "passed", "fold_abs_sphere": "passed"}


@pytest.mark.slow
def test_sample_project_runs() -> None:
    """examples/pytest: [tool.isval] specs + manifest and a user test file with assert_sampler."""
    project = ROOT / "examples" / "pytest"
    res = pytest_run(project, "-q", "-rA")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr
    for name in ("uniform_disk_polar", "disk_polar_c", "disk_polar_c_float", "disk_quadrant_sign_c",
                 "test_polar_disk_python", "test_quadrant_sign_bug_is_caught"):
        assert f"PASSED {name}" in res.stdout or f"::{name} PASSED" in res.stdout or \
            any(line.startswith("PASSED") and line.endswith(name) for line in res.stdout.splitlines()), \
            (name, res.stdout[-3000:])
    assert "6 passed" in res.stdout


# one broken showcase spec per kind of expected failure (check, diagnosis)
BROKEN_KINDS = ["missing_sin_theta", "cosine_hemisphere_missing_inv_pi", "cosine_hemisphere_pdf_lower_hemisphere",
                "fold_quadrant_sign", "uniform_cone_sign_flip"]


@pytest.mark.slow
def test_library_as_tests(tmp_path: Path) -> None:
    """pytest --isval: every spec of specs/broken/ (and two correct ones) is collected; the correct
    specs pass and a broken showcase spec of each kind of expected failure (identity region and
    constant ratio, normalisation, coverage fold, sign) passes because it fails as it expects.
    The pass rule is ``testing.holds`` = the expectation ``isval prove`` applies; every bundled
    spec's expectation is checked on the shared ``library`` run (test_bundled_specs)."""
    junit = tmp_path / "j.xml"
    chosen = [ROOT / "specs" / "broken", ROOT / "specs" / "cosine_hemisphere.yaml",
              ROOT / "specs" / "uniform_disk_polar.yaml"]
    broken = sorted(p.stem for p in (ROOT / "specs" / "broken").glob("*.yaml"))
    assert set(BROKEN_KINDS) <= set(broken)
    run = BROKEN_KINDS + ["cosine_hemisphere", "uniform_disk_polar"]
    res = pytest_run(ROOT, "--isval", *map(str, chosen), "--junitxml", str(junit), "-q",
                     "-k", " or ".join(run), timeout=3000)
    got = outcomes(junit)
    assert sorted(got) == sorted(run)
    assert {k: v for k, v in got.items() if v != "passed"} == {}, res.stdout[-4000:]
    assert f"{len(broken) - len(BROKEN_KINDS)} deselected" in res.stdout, res.stdout[-2000:]
    assert res.returncode == 0
