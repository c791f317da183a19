"""The command line as a user meets it: exit codes, JSON, budgets, gen --check, check-impl."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def isval(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "isval_sym", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


# A correct 1-D sampler whose pdf hides 0 behind sin(3x) = 3 sin x - 4 sin^3 x raised to
# a high power: every simplification strategy stalls, numerics see exactly 1.
STALL = textwrap.dedent("""\
    name: stall
    description: identity sampler with a pdf that is 1 in a form sympy cannot simplify quickly
    inputs: [u]
    output:
      - x: u
    measure: lebesgue
    pdf: 1 + (sin(3*x) - 3*sin(x) + 4*sin(x)**3)**40*exp(x)**7/(1 + x**2)**5
    support:
      domain: box
      box: {x: [0, 1]}
    """)


def test_stalling_spec_returns_within_budget_with_numeric_verdict(tmp_path: Path) -> None:
    spec = tmp_path / "stall.yaml"
    spec.write_text(STALL)
    budget = 3.0
    res = isval("prove", str(spec), "--timeout", str(budget), "--json", "--quiet", "-j", "1")
    doc = json.loads(res.stdout)
    (rep,) = doc["results"]
    checks = {c["check"]: c for c in rep["checks"]}
    assert checks["identity"]["status"] == "VERIFIED", checks["identity"]
    assert checks["identity"]["method"] == "qmc"
    assert checks["identity"]["evidence"]["points"] >= 4096
    assert "precision" in checks["identity"]["evidence"]
    tried = checks["identity"]["evidence"]["symbolic"]["tried"]
    assert tried and all(t.get("ended_by") or t.get("outcome") for t in tried), tried
    assert res.returncode == 0


def test_json_is_machine_readable_and_names_evidence() -> None:
    res = isval("prove", "specs/broken/cosine_hemisphere_missing_inv_pi.yaml", "--json", "--quiet")
    assert res.returncode == 0  # fails exactly as its expect block says
    doc = json.loads(res.stdout)
    (rep,) = doc["results"]
    assert rep["verdict"] == "FAILED" and rep["expectation_met"] is True
    ident = [c for c in rep["checks"] if c["check"] == "identity"][0]
    assert ident["status"] == "FAILED"
    assert ident["where"]["constant_ratio"]["named"] == "pi"
    assert ident["where"]["worst"], "counterexamples are listed"
    assert rep["assumptions"] == ["0 < u1 < 1", "0 < u2 < 1"]


def _no_constants(name: str) -> None:
    raise ValueError(f"non-standard JSON constant {name}")


def test_json_is_strict_even_with_infinite_ratios() -> None:
    """A negative pdf makes region masses <= 0, so the sample/pdf ratios of the support
    cells that the normalisation failure names are infinite: they come out as the strings
    "inf"/"-inf", never as bare Infinity."""
    res = isval("prove", "specs/broken/uniform_cone_sign_flip.yaml", "--json", "--quiet")
    assert res.returncode == 0
    doc = json.loads(res.stdout, parse_constant=_no_constants)
    norm = [c for c in doc["results"][0]["checks"] if c["check"] == "normalisation"][0]
    assert norm["status"] == "FAILED"
    assert any(row["ratio"] == "inf" for row in norm["where"]["over_covered"])


def test_a_wrong_spec_without_expectation_exits_1(tmp_path: Path) -> None:
    text = (ROOT / "specs/broken/hemisphere_two_to_one.yaml").read_text()
    text = text[:text.index("expect:")]
    spec = tmp_path / "two_to_one.yaml"
    spec.write_text(text)
    res = isval("prove", str(spec), "--quiet")
    assert res.returncode == 1
    assert "constant ratio" in res.stdout and "= 2" in res.stdout
    assert "u-cell" in res.stdout or "bounding box" in res.stdout


def test_table_prints_assumptions_and_progress() -> None:
    res = isval("prove", "specs/ggx_isotropic.yaml", "specs/uniform_disk_polar.yaml")
    assert res.returncode == 0
    assert "[1/2]" in res.stderr and "[2/2]" in res.stderr
    assert "assumptions: 0 < u1 < 1, 0 < u2 < 1, 1/20 <= alpha <= 1" in res.stdout
    assert "PROVED" in res.stdout


def test_explain_shows_jacobian_and_product() -> None:
    res = isval("prove", "specs/uniform_disk_polar.yaml", "--explain", "--quiet")
    assert res.returncode == 0
    assert "J: Matrix(" in res.stdout and "product: 1" in res.stdout


def test_gen_check_detects_stale_output(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    res = isval("gen", "specs/cosine_hemisphere.yaml", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert isval("gen", "specs/cosine_hemisphere.yaml", "-o", str(out), "--check").returncode == 0
    header = out / "c" / "cosine_hemisphere.h"
    header.write_text(header.read_text() + "\n/* edited */\n")
    res = isval("gen", "specs/cosine_hemisphere.yaml", "-o", str(out), "--check")
    assert res.returncode == 1 and "stale" in res.stdout


def test_repository_generated_tree_is_in_sync() -> None:
    res = isval("gen", "--check")
    assert res.returncode == 0, res.stdout + res.stderr


def test_gen_harness_writes_header(tmp_path: Path) -> None:
    res = isval("gen", "--harness", str(tmp_path))
    assert res.returncode == 0
    assert (tmp_path / "isval_check.h").read_text().startswith("/*")


def test_check_impl_cli_exit_codes(tmp_path: Path) -> None:
    ok = isval("check-impl", "specs/cosine_hemisphere.yaml", "--c", "tests/impls/cosine_hemisphere.c",
               "--points", "4096", "--json")
    assert ok.returncode == 0, ok.stdout[-2000:] + ok.stderr
    assert json.loads(ok.stdout)["results"][0]["verdict"] == "VERIFIED"
    bad = isval("check-impl", "specs/uniform_sphere.yaml", "--c", "tests/impls/mutants/uniform_sphere_pdf101.c",
                "--points", "4096")
    assert bad.returncode == 1
    assert "self-consistency: FAILED" in bad.stdout
    err = isval("check-impl", "specs/cosine_hemisphere.yaml", "--c", "tests/impls/mutants/compile_error.c")
    assert err.returncode == 2
    assert "Traceback" not in err.stderr and "compile_error.c:5" in err.stderr
    assert len(err.stderr.strip().splitlines()) == 1, err.stderr
    usage = isval("check-impl", "specs/cosine_hemisphere.yaml")
    assert usage.returncode == 2 and "--c" in usage.stderr


def test_a_spec_named_twice_is_proved_once(tmp_path: Path) -> None:
    """``prove specs/ specs/broken/`` proves each broken spec once (specs/ already holds them)."""
    from isval_sym.cli import _once_each
    d = tmp_path / "specs"
    (d / "broken").mkdir(parents=True)
    for p in (d / "a.yaml", d / "broken" / "b.yaml"):
        p.write_text("x")
    got = _once_each([str(d / "a.yaml"), str(d / "broken" / "b.yaml"), str(d / "broken" / "b.yaml"),
                      str(d / "broken" / ".." / "a.yaml"), str(d / "broken" / "c.yaml")])
    assert got == [str(d / "a.yaml"), str(d / "broken" / "b.yaml"), str(d / "broken" / "c.yaml")]
