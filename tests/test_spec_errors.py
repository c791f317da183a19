"""Bad input: every malformed or malicious spec gives exit 2 and one line naming file and field."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

import cli_each
from isval_sym.errors import SpecError
from isval_sym.exprparse import parse_expression
from isval_sym.spec import load_spec, load_spec_text
from specbuild import DISK_YAML

GOOD = DISK_YAML   # the shared valid spec that the cases below mutate


def _with(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


# (description, spec text, field that the message must name)
CASES = [
    ("malformed yaml", "name: [unclosed\n", "yaml"),
    ("not a map", "- just\n- a list\n", "yaml"),
    ("unknown top key", GOOD + "colour: red\n", "colour"),
    ("unknown support key", _with(GOOD, "  domain: box", "  domain: box\n  shape: round"), "support.shape"),
    ("missing pdf", _with(GOOD, "pdf: 1/(pi*radius**2)\n", ""), "pdf"),
    ("undefined symbol", _with(GOOD, "- x: r*cos(phi)", "- x: r*cos(psi)"), "output.x"),
    ("pdf in terms of u", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: u1/pi"), "pdf"),
    ("pdf uses a let", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: r/pi"), "pdf"),
    ("__import__", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: __import__('os').system('touch PWNED')"), "pdf"),
    ("attribute access", _with(GOOD, "- phi: 2*pi*u2", "- phi: u2.__class__"), "let.phi"),
    ("huge power", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: 9**9**9**9"), "pdf"),
    ("deep nesting", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: " + "(" * 10000 + "x" + ")" * 10000), "pdf"),
    ("deep unary", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: " + "-" * 3000 + "x"), "pdf"),
    ("too large", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: " + "+".join(["x"] * 3000)), "pdf"),
    ("lambda", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: '(lambda: 1)()'"), "pdf"),
    ("string literal", _with(GOOD, "pdf: 1/(pi*radius**2)", "pdf: \"'abc'\""), "pdf"),
    ("dimension mismatch", _with(GOOD, "  - y: r*sin(phi)\n", ""), "output"),
    ("surface with m == n", _with(GOOD, "measure: lebesgue", "measure: surface"), "output"),
    ("bad name", _with(GOOD, "inputs: [u1, u2]", "inputs: [u1, '2u']"), "inputs[1]"),
    ("reserved name", _with(GOOD, "inputs: [u1, u2]", "inputs: [u1, sin]"), "inputs[1]"),
    ("duplicate name", _with(GOOD, "- phi: 2*pi*u2", "- u1: 2*pi*u2"), "let.u1"),
    ("empty param range", _with(GOOD, "radius: [0.5, 2]", "radius: [2, 0.5]"), "params.radius"),
    ("param range not constant", _with(GOOD, "radius: [0.5, 2]", "radius: [u1, 2]"), "params.radius"),
    ("box misses a coordinate", _with(GOOD, ", y: [-radius, radius]}", "}"), "support.box.y"),
    ("where is not a condition", _with(GOOD, 'where: ["x**2 + y**2 < radius**2"]', 'where: ["x + y"]'),
     "support.where[0]"),
    ("yaml alias bomb", "a: &a [1, 2]\nb: [*a, *a]\n", "yaml"),
    ("bad expect", GOOD + "expect: {verdict: MAYBE}\n", "expect.verdict"),
    ("sphere with 2 outputs", _with(GOOD, "  domain: box", "  domain: sphere"), "support.domain"),
]


@pytest.mark.parametrize("desc,text,field", CASES, ids=[c[0] for c in CASES])
def test_bad_spec_is_one_line_error_naming_field(desc: str, text: str, field: str) -> None:
    with pytest.raises(SpecError) as info:
        load_spec_text(text, "bad.yaml")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"bad.yaml: {field}:"), msg


def test_good_spec_loads() -> None:
    spec = load_spec_text(GOOD, "good.yaml")
    assert spec.n == 2 and spec.m == 2
    assert [str(s) for s in spec.outputs] == ["x", "y"]
    assert spec.params[0].symbol.is_positive
    assert "0.5 <= radius <= 2" not in spec.assumptions()  # exact rationals are printed
    assert "1/2 <= radius <= 2" in spec.assumptions()
    r = spec.params[0].symbol
    u1 = spec.inputs[0]
    assert sp.simplify(spec.transform[0] - r * sp.sqrt(u1) * sp.cos(2 * sp.pi * spec.inputs[1])) == 0


def test_expressions_build_piecewise_and_conditions() -> None:
    u = sp.Symbol("u", positive=True)
    e = parse_expression("where(u < 0.5, 2*u, 2 - 2*u)", {"u": u}, file="f", field="g")
    assert isinstance(e, sp.Piecewise)
    e2 = parse_expression("2*u if u < 1/2 else 2 - 2*u", {"u": u}, file="f", field="g")
    assert e == e2
    assert parse_expression("0.1", {}, file="f", field="g") == sp.Rational(1, 10)


def _run_cli(tmp_path: Path, text: str) -> subprocess.CompletedProcess:
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    return cli_each.isval("prove", str(spec), "--quiet", cwd=tmp_path, timeout=120)


CLI_CASES = [c for c in CASES if c[0] in ("__import__", "huge power", "deep nesting", "malformed yaml",
                                          "unknown top key", "dimension mismatch")]


@pytest.mark.parametrize("desc,text,field", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_exit_2_one_line_and_executes_nothing(tmp_path: Path, desc: str, text: str, field: str) -> None:
    res = _run_cli(tmp_path, text)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and "Traceback" not in res.stdout
    err_lines = [ln for ln in res.stderr.splitlines() if ln.startswith("isval: error:")]
    assert len(err_lines) == 1 and f"bad.yaml: {field}:" in err_lines[0], res.stderr
    assert not (tmp_path / "PWNED").exists()


def test_cli_usage_error_is_exit_2() -> None:
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove"], capture_output=True, text=True)
    assert res.returncode == 2
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove", "/nonexistent/spec.yaml"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "no such file" in res.stderr
    assert "Traceback" not in res.stderr


def test_unreadable_and_binary_files(tmp_path: Path) -> None:
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SpecError, match="bin.yaml: file: not UTF-8"):
        load_spec(str(p))
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (300 * 1024))
    with pytest.raises(SpecError, match="big.yaml: file: larger than"):
        load_spec(str(big))
    assert os.path.exists(big)


def test_a_loaded_spec_is_kept_by_text_and_path_and_an_error_never_is(tmp_path: Path) -> None:
    """load_spec_text keeps what it loaded (immutable): the same text at the same path is the
    same object; another path or another text is loaded afresh; a text that does not load
    raises every time; a multi-lobe spec (it reads its branch files) is never kept."""
    root = Path(__file__).resolve().parents[1]
    text = (root / "specs" / "uniform_disk_polar.yaml").read_text()
    a = load_spec_text(text, "a.yaml")
    assert load_spec_text(text, "a.yaml") is a
    b = load_spec_text(text, "b.yaml")
    assert b is not a and b.path == "b.yaml" and b.transform == a.transform
    assert load_spec_text(text.replace("Uniform", "uniform"), "a.yaml") is not a
    bad = text.replace("pdf:", "pdf: (", 1)
    for _ in range(2):
        with pytest.raises(SpecError):
            load_spec_text(bad, "a.yaml")
    mix = root / "specs" / "mixtures" / "diffuse_ggx.yaml"
    assert load_spec(str(mix)) is not load_spec(str(mix))
