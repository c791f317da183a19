"""Property-based fuzzing of the expression parser and the spec loader (hypothesis).

Every input either loads (or parses) or is refused with a one-line SpecError naming the
file; nothing raises anything else, and nothing runs past a generous hard limit (each
property runs in a forked child killed at ``LIMIT_S``, so a hang fails the test instead of
hanging it; a fork per example would cost more than the examples).  Valid random specs from the grammar also go through derivation and the
numeric identity check (numpy and mpmath evaluators) without an internal error.

Runs are reproducible: ``derandomize=True`` fixes the examples, bounded in number.
"""
from __future__ import annotations

import os
import textwrap

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isval_sym.budget import run_limited
from cli_each import isval_each
from specbuild import DISK_YAML

LIMIT_S = 900.0   # far above a property's cost (seconds); only a hang reaches it

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

GOOD = DISK_YAML

FUNCS1 = ["sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
          "sqrt", "cbrt", "exp", "log", "Abs", "abs", "sign", "floor", "erf", "erfinv"]
FUNCS2 = ["atan2", "Min", "Max", "min", "max", "Mod"]


def expressions(names: list[str], small: bool = False) -> st.SearchStrategy[str]:
    """Random expressions of the spec grammar over ``names`` (``small``: literals below 2**53)."""
    ints = st.integers(0, 2 ** 53 if small else 10 ** 40).map(str)
    decimals = st.tuples(st.integers(0, 10 ** 6), st.text("0123456789", min_size=1, max_size=6 if small else 25)) \
        .map(lambda t: f"{t[0]}.{t[1]}")
    sci = st.tuples(st.integers(1, 9), st.integers(-500 if not small else -30, 500 if not small else 15)) \
        .map(lambda t: f"{t[0]}e{t[1]}")
    leaves = st.sampled_from(names + ["pi", "E"] + ([] if small else ["oo"])) | ints | decimals | sci

    def extend(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
        comp = st.tuples(inner, st.sampled_from(["<", "<=", ">", ">="]), inner).map(" ".join)
        return (st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**"]), inner).map(lambda t: f"({t[0]} {t[1]} {t[2]})")
                | inner.map(lambda e: f"-{e}")
                | st.tuples(st.sampled_from(FUNCS1), inner).map(lambda t: f"{t[0]}({t[1]})")
                | st.tuples(st.sampled_from(FUNCS2), inner, inner).map(lambda t: f"{t[0]}({t[1]}, {t[2]})")
                | st.tuples(comp, inner, inner).map(lambda t: f"where({t[0]}, {t[1]}, {t[2]})"))
    return st.recursive(leaves, extend, max_leaves=12)


def _outcome(fn, *args) -> tuple[str, str]:
    """("ok"|"spec-error", detail) from ``fn(*args)``; any other exception fails the property."""
    from isval_sym.errors import SpecError
    try:
        fn(*args)
        return ("ok", "")
    except SpecError as err:
        detail = str(err)
    assert "\n" not in detail and "\r" not in detail, detail
    return ("spec-error", detail)


def _limited(prop) -> None:
    """Run the hypothesis property ``prop`` in a child killed after LIMIT_S; fail on its failure."""
    status, value = run_limited(prop, timeout=LIMIT_S)
    assert status != "timeout", f"{prop.__name__} ran past {LIMIT_S} s"
    assert status == "ok", value


def _parse(text: str) -> None:
    import sympy as sp

    from isval_sym.exprparse import parse_expression
    names = {k: sp.Symbol(k, real=True) for k in ("x", "y", "p")}
    parse_expression(text, names, file="f.yaml", field="pdf")


@settings(max_examples=60, **SETTINGS)
@given(expressions(["x", "y", "p"]))
def _prop_random_expressions_parse_or_are_refused(text: str) -> None:
    kind, detail = _outcome(_parse, text)
    if kind == "spec-error":
        assert detail.startswith("f.yaml: pdf: "), detail


def test_random_expressions_parse_or_are_refused() -> None:
    _limited(_prop_random_expressions_parse_or_are_refused)


@settings(max_examples=60, **SETTINGS)
@given(st.lists(st.sampled_from(list("xyp0123456789.eE+-*/()<>=,_ ") + [
    "**", "sqrt(", "log(", "exp(", "oo", "pi", "\uff58", "\n", "\x00", "where(", "1e400", "\u00e9"]), max_size=40)
    .map("".join))
def _prop_random_text_parses_or_is_refused(text: str) -> None:
    _outcome(_parse, text)


def test_random_text_parses_or_is_refused() -> None:
    _limited(_prop_random_text_parses_or_is_refused)


def _load(text: str) -> None:
    from isval_sym.spec import load_spec_text
    load_spec_text(text, "fuzz.yaml")


yaml_scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20) \
    | st.sampled_from(["u1", "x", "1/pi", "box", "sphere", "lebesgue", "surface", "log(0)", "9**9**9"])
yaml_docs = st.recursive(yaml_scalars, lambda inner: st.lists(inner, max_size=4)
                         | st.dictionaries(st.sampled_from(["name", "description", "inputs", "output", "pdf",
                                                            "measure", "support", "let", "params", "domain",
                                                            "box", "x", "u1", "expect", "verdict"]) | st.text(max_size=5),
                                           inner, max_size=6), max_leaves=20)


@settings(max_examples=60, **SETTINGS)
@given(yaml_docs)
def _prop_random_yaml_documents_load_or_are_refused(doc) -> None:
    kind, detail = _outcome(_load, yaml.safe_dump(doc, allow_unicode=True))
    if kind == "spec-error":
        assert detail.startswith("fuzz.yaml: "), detail


def test_random_yaml_documents_load_or_are_refused() -> None:
    _limited(_prop_random_yaml_documents_load_or_are_refused)


@st.composite
def mutated_good(draw) -> str:
    """GOOD with one line replaced, duplicated, deleted or cut, or a random text spliced in."""
    lines = GOOD.splitlines()
    k = draw(st.integers(0, len(lines) - 1))
    op = draw(st.sampled_from(["replace-value", "duplicate", "delete", "cut", "splice"]))
    if op == "replace-value" and ":" in lines[k]:
        head = lines[k].split(":", 1)[0]
        lines[k] = f"{head}: {draw(expressions(['x', 'y', 'u1', 'u2', 'r', 'phi', 'radius']))}"
    elif op == "duplicate":
        lines.insert(k, lines[k])
    elif op == "delete":
        del lines[k]
    elif op == "cut":
        lines[k] = lines[k][:draw(st.integers(0, len(lines[k])))]
    else:
        lines[k] = lines[k] + draw(st.text(max_size=10))
    return "\n".join(lines) + "\n"


@settings(max_examples=60, **SETTINGS)
@given(mutated_good())
def _prop_mutated_specs_load_or_are_refused(text: str) -> None:
    _outcome(_load, text)


def test_mutated_specs_load_or_are_refused() -> None:
    _limited(_prop_mutated_specs_load_or_are_refused)


# --- valid random specs from the grammar: no internal error through derivation and numerics -------

def _check_valid(text: str) -> None:
    from isval_sym.derive import derive
    from isval_sym.numeric import check_identity
    from isval_sym.spec import load_spec_text
    spec = load_spec_text(text, "valid.yaml")
    res = check_identity(spec, derive(spec), points=64, mp_points=4)
    assert res.status in ("VERIFIED", "FAILED", "UNKNOWN"), res.status


@st.composite
def valid_specs(draw) -> str:
    """A box spec whose outputs and pdf are random grammar expressions (literals below 2**53 and
    1e15: larger integers reach numpy as Python ints, a known evaluator defect, see test_spec_exact.py)."""
    e_u = expressions(["u1", "u2"], small=True)
    e_x = expressions(["x", "y"], small=True)
    return textwrap.dedent(f"""\
        name: fuzz
        description: random
        inputs: [u1, u2]
        output:
          - x: '{draw(e_u)}'
          - y: '{draw(e_u)}'
        measure: lebesgue
        pdf: '{draw(e_x)}'
        support:
          domain: box
          box: {{x: [-1, 1], y: [-1, 1]}}
        """)


@settings(max_examples=12, **SETTINGS)
@given(valid_specs())
def _prop_valid_random_specs_give_no_internal_error(text: str) -> None:
    _outcome(_check_valid, text)


def test_valid_random_specs_give_no_internal_error() -> None:
    _limited(_prop_valid_random_specs_give_no_internal_error)


# --- the command line: one error line (exit 2) or a verdict ----------------------------------------

CLI_GUARD_S = 600  # a subprocess that hangs fails after this long


CLI_EXAMPLES = 6


def _cli_examples() -> list[str]:
    """The mutated specs hypothesis draws for this test (derandomized: the same every run)."""
    texts: list[str] = []

    @settings(max_examples=CLI_EXAMPLES, **SETTINGS)
    @given(mutated_good())
    def collect(text: str) -> None:
        texts.append(text)

    collect()
    return texts


@pytest.mark.slow
def test_cli_gives_one_error_line_or_a_verdict(tmp_path_factory) -> None:
    """Outside this test process (prove forks its own budgeted children): ``cli.main`` on each
    of hypothesis' mutated specs, each in its own fork of one warmed interpreter
    (tests/cli_each.py: one interpreter start instead of one per example)."""
    texts = _cli_examples()
    assert len(set(texts)) > 1
    d = tmp_path_factory.mktemp("fuzz")
    argvs = []
    for k, text in enumerate(texts):
        path = os.path.join(d, f"spec{k}.yaml")
        with open(path, "w", encoding="utf-8", errors="surrogatepass") as fh:
            fh.write(text)
        argvs.append(["prove", "-q", "-j", "1", "--timeout", "1", "--points", "64", "--coverage-points", "256",
                      path])
    for argv, proc in zip(argvs, isval_each(argvs, d, CLI_GUARD_S)):
        rc, out, err = proc.returncode, proc.stdout, proc.stderr
        assert "Traceback" not in err and "internal error" not in err + out, (argv[-1], err)
        if rc == 2:
            assert len([ln for ln in err.splitlines() if ln.startswith("isval: error:")]) == 1, err
        else:
            assert rc in (0, 1) and any(v in out for v in ("PROVED", "VERIFIED", "FAILED", "UNKNOWN")), out
