"""The command line as a user meets it: exit codes, JSON, budgets, gen --check, check-impl.

Most commands run in forks of one warmed interpreter (``cli_each``: ``cli.main(argv)``
per command, as ``python -m isval_sym`` runs it), so the module pays one sympy import, not
one per command; check-impl's exit codes 0/1/2 run as real processes (the program's own
``sys.exit``).
The JSON of ``prove`` on bundled specs is read from the session's shared ``library`` run
(``isval prove specs --json``, parsed strictly: no bare NaN/Infinity anywhere).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import cli_each
from cli_each import isval_each

ROOT = Path(__file__).resolve().parents[1]


def isval(*args: str, timeout: float = 300, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return cli_each.isval(*args, cwd=cwd, timeout=timeout)


def isval_process(*args: str, timeout: float = 300, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m isval_sym`` started as a program."""
    return subprocess.run([sys.executable, "-m", "isval_sym", *args], cwd=cwd, capture_output=True,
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


STALL_BUDGET = 3.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, subprocess.CompletedProcess]:
    """One interpreter, these commands in this order (the stalling spec first, so no sympy
    cache warmed by another command helps its symbolic search)."""
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "stall.yaml").write_text(STALL)
    text = (ROOT / "specs/broken/hemisphere_two_to_one.yaml").read_text()
    (tmp / "two_to_one.yaml").write_text(text[:text.index("expect:")])
    argvs = {
        "stall": ["prove", str(tmp / "stall.yaml"), "--timeout", str(STALL_BUDGET), "--json", "--quiet",
                  "-j", "1"],
        "wrong": ["prove", str(tmp / "two_to_one.yaml"), "--quiet"],
        "table": ["prove", "specs/ggx_isotropic.yaml", "specs/uniform_disk_polar.yaml"],
        "explain": ["prove", "specs/uniform_disk_polar.yaml", "--explain", "--quiet"],
        "harness": ["gen", "--harness", str(tmp / "harness")],
    }
    got = dict(zip(argvs, isval_each(list(argvs.values()), ROOT, timeout=900)))
    got["harness_dir"] = tmp / "harness"      # type: ignore[assignment]
    return got


def test_stalling_spec_returns_within_budget_with_numeric_verdict(runs) -> None:
    res = runs["stall"]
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


def test_json_is_machine_readable_and_names_evidence(library_reports) -> None:
    """(The library run's exit status 0 says this spec fails exactly as its expect block says.)"""
    rep = library_reports["specs/broken/cosine_hemisphere_missing_inv_pi.yaml"]
    assert rep["verdict"] == "FAILED" and rep["expectation_met"] is True
    ident = [c for c in rep["checks"] if c["check"] == "identity"][0]
    assert ident["status"] == "FAILED"
    assert ident["where"]["constant_ratio"]["named"] == "pi"
    assert ident["where"]["worst"], "counterexamples are listed"
    assert rep["assumptions"] == ["0 < u1 < 1", "0 < u2 < 1"]


def test_json_is_strict_even_with_infinite_ratios(library_reports) -> None:
    """A negative pdf makes region masses <= 0, so the sample/pdf ratios of the support
    cells that the normalisation failure names are infinite: they come out as the strings
    "inf"/"-inf", never as bare Infinity (conftest parses the library's JSON refusing those)."""
    rep = library_reports["specs/broken/uniform_cone_sign_flip.yaml"]
    assert rep["expectation_met"] is True
    norm = [c for c in rep["checks"] if c["check"] == "normalisation"][0]
    assert norm["status"] == "FAILED"
    assert any(row["ratio"] == "inf" for row in norm["where"]["over_covered"])


def test_a_wrong_spec_without_expectation_exits_1(runs) -> None:
    res = runs["wrong"]
    assert res.returncode == 1
    assert "constant ratio" in res.stdout and "= 2" in res.stdout
    assert "u-cell" in res.stdout or "bounding box" in res.stdout


def test_table_prints_assumptions_and_progress(runs) -> None:
    res = runs["table"]
    assert res.returncode == 0
    assert "[1/2]" in res.stderr and "[2/2]" in res.stderr
    assert "assumptions: 0 < u1 < 1, 0 < u2 < 1, 1/20 <= alpha <= 1" in res.stdout
    assert "PROVED" in res.stdout


def test_explain_shows_jacobian_and_product(runs) -> None:
    res = runs["explain"]
    assert res.returncode == 0
    assert "J: Matrix(" in res.stdout and "product: 1" in res.stdout


def test_gen_check_detects_stale_output(tmp_path: Path) -> None:
    """gen and gen --check with their defaults (specs/ -> generated/ in the working
    directory): 0 when in sync, 1 naming the stale file.
    The repository's own generated/ tree is compared with what its specs generate once per
    session, by test_codegen's test_repo_generated_in_sync."""
    (tmp_path / "specs").mkdir()
    shutil.copy(ROOT / "specs" / "cosine_hemisphere.yaml", tmp_path / "specs")
    gen, check = isval_each([["gen"], ["gen", "--check"]], tmp_path, timeout=300)
    assert gen.returncode == 0, gen.stderr
    assert check.returncode == 0 and "generated: up to date (1 specs)" in check.stdout, check.stdout
    header = tmp_path / "generated" / "c" / "cosine_hemisphere.h"
    header.write_text(header.read_text() + "\n/* edited */\n")
    res = isval("gen", "--check", cwd=tmp_path)
    assert res.returncode == 1 and "stale: generated/c/cosine_hemisphere.h" in res.stdout, res.stdout


def test_gen_harness_writes_header(runs) -> None:
    assert runs["harness"].returncode == 0
    assert (runs["harness_dir"] / "isval_check.h").read_text().startswith("/*")


def test_check_impl_cli_exit_codes(tmp_path: Path) -> None:
    # the float32 corpus' point counts (tests/float32_corpus.POINTS): every check keeps its
    # false-alarm bound, and the 1 % pdf error is still FAILED by self-consistency
    few = ["--points", "4096", "--fd-points", "4096", "--normalisation-points", "8192",
           "--coverage-points", "8192"]
    ok = isval_process("check-impl", "specs/cosine_hemisphere.yaml", "--c", "tests/impls/cosine_hemisphere.c",
               *few, "--json")
    assert ok.returncode == 0, ok.stdout[-2000:] + ok.stderr
    assert json.loads(ok.stdout)["results"][0]["verdict"] == "VERIFIED"
    bad = isval_process("check-impl", "specs/uniform_sphere.yaml", "--c", "tests/impls/mutants/uniform_sphere_pdf101.c",
                *few)
    assert bad.returncode == 1
    assert "self-consistency: FAILED" in bad.stdout
    err = isval_process("check-impl", "specs/cosine_hemisphere.yaml", "--c", "tests/impls/mutants/compile_error.c")
    assert err.returncode == 2
    assert "Traceback" not in err.stderr and "compile_error.c:5" in err.stderr
    assert len(err.stderr.strip().splitlines()) == 1, err.stderr
    usage = isval_process("check-impl", "specs/cosine_hemisphere.yaml")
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
