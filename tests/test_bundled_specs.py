"""Every bundled spec gives its expected verdict through the real CLI, with evidence."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from isval_sym.spec import find_specs, load_spec

ROOT = Path(__file__).resolve().parents[1]
SPECS = find_specs(str(ROOT / "specs"))


def _strip_times(obj):
    if isinstance(obj, dict):
        return {k: _strip_times(v) for k, v in obj.items() if k not in ("seconds", "tried")}
    if isinstance(obj, list):
        return [_strip_times(v) for v in obj]
    return obj


def test_library_has_required_samplers() -> None:
    names = {load_spec(p).name for p in SPECS}
    for required in ("uniform_disk_polar", "concentric_disk", "uniform_sphere", "uniform_hemisphere",
                     "cosine_hemisphere", "uniform_cone", "uniform_spherical_cap", "phong_lobe",
                     "ggx_isotropic", "ggx_anisotropic", "beckmann", "uniform_triangle", "box_muller",
                     "truncated_exponential"):
        assert required in names, required
    broken = [p for p in SPECS if "/broken/" in p.replace("\\", "/")]
    assert len(broken) >= 10


@pytest.mark.parametrize("path", SPECS, ids=[Path(p).stem for p in SPECS])
def test_spec_gives_expected_verdict(library: dict, path: str) -> None:
    rel = str(Path(path).relative_to(ROOT))
    (rep,) = [r for r in library["results"] if r["path"] == rel]
    spec = load_spec(path)
    assert spec.expect is not None, "every bundled spec declares its expected verdict"
    assert rep["assumptions"] == spec.assumptions()
    checks = {c["check"]: c for c in rep["checks"]}
    if spec.expect.verdict == "FAILED":
        assert rep["verdict"] == "FAILED", rep
        # a multi-lobe spec has one result per branch for identity/sign/inverse/coverage: the failing one
        failing = next((c for c in rep["checks"] if c["check"] == spec.expect.check and c["status"] == "FAILED"),
                       checks[spec.expect.check])
        assert failing["status"] == "FAILED", failing
        where = failing.get("where") or {}
        assert where, "a failure must say where"
        if spec.expect.diagnosis == "constant_ratio":
            assert where["constant_ratio"]["ratio"] == pytest.approx(spec.expect.ratio, rel=1e-6)
        if spec.expect.check == "coverage":
            assert checks["identity"]["status"] in ("PROVED", "VERIFIED"), "a fold passes the local identity"
            assert where.get("over_covered") and where.get("under_covered")
    else:
        assert rep["verdict"] in ("PROVED", "VERIFIED"), rep
        if spec.expect.verdict == "PROVED":
            assert rep["verdict"] == "PROVED", {k: v["status"] for k, v in checks.items()}
    for c in rep["checks"]:
        if c["status"] == "VERIFIED" and c["method"] != "qmc (via identity ratio)":
            ev = c["evidence"]
            assert "points" in ev or "replicates" in ev, c  # numeric verdicts name their evidence
    assert rep["expectation_met"] is True


def test_library_exit_code_is_zero_when_all_expectations_met(library: dict) -> None:
    assert library["_returncode"] == 0
    assert library["exit_code"] == 0


def test_output_is_deterministic(library: dict) -> None:
    """A second run (one job, in its own process) gives the shared library run's reports (a
    pool of workers) byte for byte, times and attempt logs aside."""
    few = [p for p in SPECS if Path(p).stem in ("cosine_hemisphere", "concentric_disk")][:2]
    broken = [p for p in SPECS if "/broken/" in p.replace("\\", "/")][:1]
    rels = [str(Path(p).relative_to(ROOT)) for p in few + broken]
    cmd = [sys.executable, "-m", "isval_sym", "prove", *rels, "--json", "--quiet", "-j", "1"]
    run = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    again = _strip_times(json.loads(run.stdout)["results"])
    first = {r["path"]: r for r in _strip_times(library["results"])}
    assert [r["path"] for r in again] == rels
    assert again == [first[p] for p in rels]


def test_every_verified_sampler_says_why_it_is_not_proved(library_reports: dict) -> None:
    """A VERIFIED verdict of prove names each check short of PROVED and a missing
    inverse; PROVED and FAILED verdicts carry no such list."""
    for path, rep in library_reports.items():
        why = rep["not_proved_because"]
        if rep["verdict"] != "VERIFIED":
            assert why == [], path
            continue
        assert why, path
        short = {c["check"] for c in rep["checks"] if c["status"] not in ("PROVED", "INFO", "SKIPPED")}
        assert all(any(f"{name} " in w for w in why) for name in short), (path, why)
        if not any(c["check"] == "inverse" for c in rep["checks"]):
            assert any("no inverse declared" in w for w in why), (path, why)
    lambert = library_reports["specs/literature/concentric_lambert_sphere.yaml"]["not_proved_because"]
    assert lambert[-1] == ("no inverse declared: injectivity rests on the numeric coverage check "
                           "(declare `inverse:` to prove it)")
    assert [w.split(":")[0] for w in lambert[:-1]] == ["coverage VERIFIED"]
