"""Hostile and odd input to the loader and parser: bounded constants, strict YAML, ASCII only,
escaped file names, non-regular files, and loading + derivation under the budget.

Attacks that would hang on a regression run in a subprocess (or a forked child) with a generous
timeout, so a regression fails instead of hanging; no test asserts on wall-clock time.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import sympy as sp

from isval_sym.errors import SpecError, printable
from isval_sym.exprparse import MAX_CONST_BITS, parse_expression
from isval_sym.spec import load_spec, load_spec_text
import cli_each
from cli_each import isval_each
from specbuild import DISK_YAML

GUARD_S = 300  # a regression that hangs fails after this long instead of hanging the suite

GOOD = DISK_YAML


def _isval(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return cli_each.isval(*args, cwd=cwd, timeout=GUARD_S)


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    """Exit 2 with exactly one ``isval: error:`` line and no traceback; returns that line."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("isval: error:")]
    assert len(lines) == 1, proc.stderr
    return lines[0]


# --- constant size ---------------------------------------------------------------------------

# (expression, a word the refusal must contain): each would build a number of thousands to
# billions of digits (or hang in sympy) if it were folded.
CONSTANT_ATTACKS = [
    ("((((10**30)**64)**64)**64)**64", "bits"),
    ("((2**64)**64)**64", "bits"),
    ("(10**30)**64", "bits"),
    ("(3*x*10**29)**64", "bits"),                       # the coefficient of a product is powered out
    ("(10**30)**40 * (10**30)**40", "bits"),           # each factor fits, the product does not
    ("(10**29 + 1)**60 / (10**29)**60", "bits"),
    ("exp(100000*log(3))", "exp"),                     # exp(k*log(a)) folds to a**k
    ("exp(10**6*log((10**29 + 1)/10**29))", "exp"),    # |k*log(a)| is tiny, a**k is not
    ("E**(10**6*log((10**29 + 1)/10**29))", "exp"),
    ("exp(x + 100000*log(3))", "exp"),                 # folds beside a symbolic term too
    ("E**(x - 100000*log(3))", "exp"),
    ("9**9**9**9", "exponent"),
    ("2**(10**30)", "exponent"),
    ("1e999999999", "exponent"),
    ("1.5e-999999", "exponent"),
    ("0x" + "f" * 3000, "digits"),
    ("1" * 3999, "digits"),
    ("0." + "1" * 100, "digits"),
    ("log(0)", "defined"),
    ("1/log(0)", "defined"),                           # 1/zoo would fold to 0
    ("0*log(0)", "defined"),
    ("oo - oo", "defined"),
    ("exp(oo)", "infinite"),
    ("x + oo", "infinite"),
    ("0**-1", "defined"),
]

_PARSE_ALL = """
import json, sys
import sympy as sp
from isval_sym.errors import SpecError
from isval_sym.exprparse import parse_expression
x = sp.Symbol("x", real=True)
out = []
for text in json.loads(sys.stdin.read()):
    try:
        parse_expression(text, {"x": x}, file="f.yaml", field="pdf")
        out.append(None)
    except SpecError as err:
        out.append(str(err))
print(json.dumps(out))
"""


def test_every_constant_size_attack_is_refused_before_it_is_built() -> None:
    proc = subprocess.run([sys.executable, "-c", _PARSE_ALL], input=json.dumps([a for a, _ in CONSTANT_ATTACKS]),
                          capture_output=True, text=True, timeout=GUARD_S)
    assert proc.returncode == 0, proc.stderr
    for (text, word), msg in zip(CONSTANT_ATTACKS, json.loads(proc.stdout)):
        assert msg is not None, f"{text[:60]} was accepted"
        assert msg.startswith("f.yaml: pdf: ") and "\n" not in msg, msg
        assert word in msg, (text[:60], msg)


@pytest.mark.parametrize("text", ["2**64 * 3**40", "(2*x)**64", "(sqrt(2)*x)**64", "exp(700*log(2))",
                                  "(10**30)**10 / (10**30)**9", "exp(-20)", "1e-300", "x**64**1"])
def test_constants_within_the_bound_are_kept(text: str) -> None:
    x = sp.Symbol("x", real=True)
    value = parse_expression(text, {"x": x}, file="f", field="pdf")
    assert max((int(a.p).bit_length() for a in value.atoms(sp.Rational)), default=0) <= MAX_CONST_BITS


def test_constant_attacks_through_the_cli_exit_2(tmp_path: Path) -> None:
    """A 4000-digit integer, log(0) and a power tower as YAML values: one error line each, exit 2,
    from prove, check-impl and gen (``cli.main``; ``python -m isval_sym`` is covered below)."""
    cases = {"digits": "1" * 3990, "log0": "log(0)", "tower": "'((((10**30)**64)**64)**64)**64'",
             "param": None}
    for name, pdf in cases.items():
        text = GOOD.replace("pdf: 1/(pi*radius**2)", f"pdf: {pdf}") if pdf else \
            GOOD.replace("radius: [0.5, 2]", "radius: [0.5, " + "9" * 4000 + "]")
        (tmp_path / f"{name}.yaml").write_text(text)
    argvs = [cmd + [f"{name}.yaml"] for name in cases
             for cmd in (["prove", "-q"], ["check-impl", "--py", "nosuch_module"], ["gen", "-o", str(tmp_path / "g")])]
    for argv, proc in zip(argvs, isval_each(argvs, tmp_path, GUARD_S)):
        line = _one_error_line(proc)
        assert f"{argv[-1]}: " in line, (argv, line)
    # the real entry point, once per command (the same main() behind it)
    for cmd in (["prove", "-q"], ["gen", "-o", str(tmp_path / "g")]):
        assert "tower.yaml: " in _one_error_line(_isval(*cmd, "tower.yaml", cwd=tmp_path))


def test_infinite_bounds_are_still_allowed() -> None:
    text = GOOD.replace("box: {x: [-radius, radius], y: [-radius, radius]}", "box: {x: [-oo, oo], y: [-oo, oo]}")
    spec = load_spec_text(text)
    assert spec.support.box[0][1:] == (-sp.oo, sp.oo)


# --- exact decimals ----------------------------------------------------------------------------

@pytest.mark.parametrize("text, value", [
    ("0.1", sp.Rational(1, 10)), ("1.5e-3", sp.Rational(3, 2000)), (".5", sp.Rational(1, 2)),
    ("2.", sp.Integer(2)), ("1_0.2_5", sp.Rational(41, 4)),
    ("0.12345678901234567890", sp.Rational(12345678901234567890, 10 ** 20)),
    ("-3.14159265358979323846", -sp.Rational(314159265358979323846, 10 ** 20)),
])
def test_a_decimal_is_the_exact_rational_it_writes(text: str, value: sp.Expr) -> None:
    assert parse_expression(text, {}, file="f", field="c") == value


def test_yaml_decimals_are_read_from_their_text() -> None:
    text = GOOD.replace("radius: [0.5, 2]", "radius: [0.50000000000000000001, 2]")
    assert load_spec_text(text).params[0].lo == sp.Rational(5 * 10 ** 19 + 1, 10 ** 20)


# --- strict YAML ---------------------------------------------------------------------------------

@pytest.mark.parametrize("text, where", [
    (GOOD + "pdf: 1\n", "pdf"),                                                            # top level
    (GOOD.replace("  radius: [0.5, 2]", "  radius: [0.5, 2]\n  radius: [1, 2]"), "radius"),  # params
    (GOOD.replace("{x: [-radius, radius], y: [-radius, radius]}",
                  "{x: [-radius, radius], y: [-radius, radius], x: [0, 1]}"), "x"),       # flow map
    (GOOD.replace("  - r: radius*sqrt(u1)", "  - {r: radius*sqrt(u1), r: 1}"), "r"),      # a let entry
    (GOOD.replace("  domain: box", "  domain: box\n  domain: box"), "domain"),              # same value
    (GOOD + '"pdf": 1\n', "pdf"),                                                          # quoted
])
def test_a_repeated_key_is_refused_at_every_level(text: str, where: str) -> None:
    with pytest.raises(SpecError) as info:
        load_spec_text(text, "d.yaml")
    assert str(info.value).startswith("d.yaml: yaml: line ") and f"duplicate key '{where}'" in str(info.value)


def test_merge_keys_are_refused() -> None:
    with pytest.raises(SpecError, match="merge keys"):
        load_spec_text(GOOD.replace("measure: lebesgue", "measure: lebesgue\n<<: {pdf: 1}"))


# --- ASCII only ------------------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, field", [
    ("- x: r*cos(phi)", "- x: r*cos(ｐhi)", "output.x"),            # fullwidth p, NFKC-maps to p
    ("pdf: 1/(pi*radius**2)", "pdf: 1/(ｐｉ*radius**2)", "pdf"),
    ("- phi: 2*pi*u2", "- phi: 2*pi*u\u2082", "let.phi"),           # subscript two, NFKC-maps to 2
    ("- phi: 2*pi*u2", "- phi: 2*\u03c0*u2", "let.phi"),            # greek pi
    ("- r: radius*sqrt(u1)", "- ｒ: radius*sqrt(u1)", "let"),       # a declared name
    ("pdf: 1/(pi*radius**2)", "pdf: 1/(pi*radius**2)\u00a0", "pdf"),
])
def test_non_ascii_is_refused_not_normalised(old: str, new: str, field: str) -> None:
    with pytest.raises(SpecError) as info:
        load_spec_text(GOOD.replace(old, new), "a.yaml")
    assert str(info.value).startswith(f"a.yaml: {field}")
    assert "ASCII" in str(info.value) or "not a valid name" in str(info.value)


# --- printable paths -------------------------------------------------------------------------------

def test_printable_escapes_what_a_terminal_acts_on() -> None:
    assert printable("a\nb\r\x1b[2J\udcff\u202e") == "a\\nb\\r\\x1b[2J\\udcff\\u202e"
    assert printable("plain name ü.yaml") == "plain name ü.yaml"
    err = SpecError("x\ny.yaml", "let.a\rb", "bad\x00thing")
    assert "\n" not in str(err) and "\r" not in str(err) and "\x00" not in str(err)


def test_file_names_with_control_characters_are_escaped_everywhere(tmp_path: Path) -> None:
    bad = "evil\nisval: error: forged\r.yaml"
    (tmp_path / bad).write_text(GOOD.replace("pdf: 1/(pi*radius**2)", "pdf: log(0)"))
    (tmp_path / "bell\x07.yaml").write_text("name: [unclosed\n")
    for args in (["prove", "-j", "1", "."], ["prove", "--json", "."]):
        proc = _isval(*args, cwd=tmp_path)
        assert proc.returncode == 2
        for stream in (proc.stdout, proc.stderr):
            assert "\r" not in stream and "\x07" not in stream
            assert not any(ln.startswith("isval: error: forged") for ln in stream.splitlines())
        if "--json" in args:
            names = {r["path"] for r in json.loads(proc.stdout)["results"]}
            assert os.path.join(".", bad) in names     # JSON keeps the real name, escaped by JSON
        else:
            assert "evil\\nisval: error: forged\\r.yaml" in proc.stderr
    line = _one_error_line(_isval("check-impl", bad, "--py", "m", cwd=tmp_path))
    assert "evil\\nisval" in line


# --- non-regular files -----------------------------------------------------------------------------

@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs mkfifo")
def test_a_fifo_named_like_a_spec_is_refused_without_blocking(tmp_path: Path) -> None:
    (tmp_path / "good.yaml").write_text(GOOD)
    os.mkfifo(tmp_path / "x.yaml")
    with pytest.raises(SpecError, match=r"x.yaml: file: not a regular file \(a FIFO\)"):
        load_spec(str(tmp_path / "x.yaml"))
    proc = _isval("prove", "-q", "--points", "256", "--coverage-points", "256", str(tmp_path), cwd=tmp_path)
    line = _one_error_line(proc)
    assert "x.yaml: file: not a regular file (a FIFO)" in line
    assert "good.yaml" in proc.stdout   # the regular spec beside it is still proved


def test_a_device_is_refused() -> None:
    with pytest.raises(SpecError, match="not a regular file"):
        load_spec("/dev/zero")


# --- loading and derivation under the budget -------------------------------------------------------

def _let_chain(n: int) -> str:
    """Each let squares the previous one plus a sum: the tree of a_{n-1} has ~2^n nodes."""
    lets = "\n".join(["  - a0: u1 + u2"] + [f"  - a{k}: a{k - 1}**2 + a{k - 1} + u1" for k in range(1, n)])
    return textwrap.dedent("""\
        name: chain
        description: a let chain whose derivative is exponentially large
        inputs: [u1, u2]
        let:
        LETS
        output:
          - x: u1
          - y: u2 + aLAST/10**30
        measure: lebesgue
        pdf: 1
        support:
          domain: box
          box: {x: [0, 1], y: [0, 1]}
        """).replace("LETS", lets).replace("LAST", str(n - 1))


def _nested_radical_triangle(depth: int) -> str:
    """A triangle whose vertices are distinct nested radicals: validating its area is costly."""
    def rad(k: int) -> str:
        r = f"sqrt({k})"
        for j in range(depth):
            r = f"sqrt({k + j + 1} + {r})"
        return f"'{r}'"
    rows = [[rad(2), rad(3), rad(5)], [rad(7), rad(11), rad(13)], [rad(17), rad(19), rad(23)]]
    verts = "[" + ", ".join("[" + ", ".join(row) + "]" for row in rows) + "]"
    return textwrap.dedent("""\
        name: tri
        description: nested radicals
        inputs: [u1, u2]
        let:
          - s: sqrt(u1)
        output:
          - x: u2*s
          - y: s*(1 - u2)
          - z: 0
        measure: surface
        pdf: 2
        support:
          domain: triangle
          vertices: VERTS
        """).replace("VERTS", verts)


@pytest.mark.parametrize("name, text", [("chain", _let_chain(40)), ("radicals", _nested_radical_triangle(18))])
def test_a_spec_too_costly_to_load_is_ended_by_the_budget(tmp_path: Path, name: str, text: str) -> None:
    """Each spec costs far more than the 8 s of CPU time loading gets (the chain over 40 s;
    the radicals 16 s at depth 18: at depth 12 they cost 6.5 to 8.2 s, and loaded within
    budget in one CI run).  The child is ended at 8 s either way, so the margin is free."""
    (tmp_path / f"{name}.yaml").write_text(text)
    from isval_sym.loading import LOAD_FLOOR_S
    proc = _isval("prove", "--timeout", "2", f"{name}.yaml", cwd=tmp_path)
    line = _one_error_line(proc)
    assert (f"{name}.yaml: spec: loading and derivation (--timeout) exceeded its budget of "
            f"{LOAD_FLOOR_S:g} s") in line
    assert "ERROR" in proc.stdout


def test_loading_under_a_limit_returns_the_same_spec() -> None:
    from isval_sym.loading import load_and_derive, load_limited
    path = str(Path(__file__).resolve().parent.parent / "specs" / "uniform_triangle_3d.yaml")
    spec, deriv = load_and_derive(path, timeout=GUARD_S)
    assert spec == load_spec(path) and load_limited(path) == spec
    assert deriv.J.shape == (3, 2)
    with pytest.raises(SpecError, match="No such file"):
        load_limited(path + ".missing")


@pytest.mark.parametrize("name, text", [("chain", _let_chain(40)), ("radicals", _nested_radical_triangle(12))])
def test_gen_ends_a_spec_too_costly_to_load_or_print_by_its_budget(tmp_path: Path, name: str, text: str) -> None:
    """``isval gen`` loads and prints each spec in one child under ``--timeout``: a spec whose
    Jacobian is too costly to print (or to load) is one error line naming that limit."""
    (tmp_path / f"{name}.yaml").write_text(text)
    proc = _isval("gen", "--timeout", "2", f"{name}.yaml", "-o", "out", cwd=tmp_path)
    assert proc.returncode == 2
    line = _one_error_line(proc)
    assert f"{name}.yaml: spec: loading and code generation (--timeout) exceeded its budget of 2 s" in line
    assert not (tmp_path / "out").exists()
