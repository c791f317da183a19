"""User symbols never reach an evaluator under a name it can confuse with its own.

- ``safe_lambdify``: a param called ``e`` (with ``E`` in the formula), ``mpf``, ``select``,
  ``minimum``, an output called ``greater`` or ``arctan2`` evaluate exactly as neutral names.
- ``mangle`` always ends, and its result is safe and unique.
- Every name numpy, scipy.special, mpmath, sympy's printers, Python, and the C/C++ headers
  define (``namesets``) is either refused by the loader with a one-line "reserved" error
  (exit 2), or accepted, and then: the spec's numeric face (numpy and mpmath) equals that of
  the same spec with neutral names; specs built from evaluator names hold under
  ``isval prove``; generated C compiles in every mode of ``namesets.MODES`` after the
  standard headers, and generated NumPy imports and agrees with the reference.
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess

import mpmath
import numpy as np
import pytest
import sympy as sp
import yaml

import cli_each
import namesets
from isval_sym import codegen, names
from isval_sym.compiled import compiled, lambdify_mp
from isval_sym.errors import SpecError
from isval_sym.exprparse import check_name
from isval_sym.spec import load_spec

RTOL = 1e-13


def _isval(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return cli_each.isval(*args, timeout=timeout)


def _accepted(universe) -> list[str]:
    out = []
    for n in sorted(universe):
        try:
            check_name(n, "f", "field")
            out.append(n)
        except SpecError:
            pass
    return out


# ---------------------------------------------------------------------------
# the mechanism
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("modules", [["scipy", "numpy"], "numpy", "mpmath", "math"])
def test_safe_lambdify_ignores_evaluator_names(modules):
    e, mpf, select, minimum, greater, arctan2 = sp.symbols(
        "e mpf select minimum greater arctan2", positive=True)
    a = sp.symbols("a0:6", positive=True)
    expr = (sp.E * e + sp.Rational(1, 3) * mpf + sp.Piecewise((select, minimum < 2), (greater, True))
            + sp.Min(minimum, arctan2) + sp.atan2(greater, arctan2) + sp.Max(e, mpf))
    args = (e, mpf, select, minimum, greater, arctan2)
    f = names.safe_lambdify(args, expr, modules)
    g = sp.lambdify(a, expr.xreplace(dict(zip(args, a))), modules)
    vals = (1.5, 1.25, 0.75, 1.0, 2.5, 0.5)
    assert float(f(*vals)) == pytest.approx(float(g(*vals)), rel=1e-15)
    assert float(f(*vals)) == pytest.approx(float(expr.subs(dict(zip(args, vals)))), rel=1e-14)


def test_safe_lambdify_is_a_drop_in():
    x, y = sp.symbols("x y", real=True)
    f = names.safe_lambdify([x, y], [x + y, x * y], "numpy")
    assert f(2.0, 3.0) == [5.0, 6.0]
    g = names.safe_lambdify(x, sp.sqrt(x ** 2), "numpy")   # one symbol, assumptions kept
    assert g(-2.0) == 2.0
    assert names.positional((x,), x + y) == {x: sp.Symbol("_isv0", real=True),
                                             y: sp.Symbol("_isv1", real=True)}
    t = x * sp.Rational(1, 10 ** 12)     # renaming keeps an unevaluated tree as built
    raw = sp.Add(sp.Add(1, t, evaluate=False), -1, evaluate=False) / t
    assert names.safe_lambdify((x,), raw, "numpy")(0.3) == sp.lambdify((x,), raw, "numpy")(0.3) != 1.0
    mp = names.safe_lambdify((x,), sp.Rational(1, 3) + x, "mpmath")
    with mpmath.workdps(40):
        assert abs(mp(mpmath.mpf(0)) - mpmath.mpf(1) / 3) < mpmath.mpf(10) ** -39


@pytest.mark.parametrize("name", ["isval_x", "ISVAL_PI", "Isval_", "disk_x", "foo_N_IN",
                                  "x_HAS_INVERSE", "__", "_isval_q", "sin", "NULL", "typeof"])
def test_mangle_ends_and_is_safe(name):
    pre, suf = ("isval_",), ("_N_IN", "_N_OUT", "_N_PARAMS", "_HAS_INVERSE")
    taken = {name + "_", "v_" + name}
    n = names.mangle(name, codegen.RESERVED, taken, pre, suf)
    assert names.is_safe(n, codegen.RESERVED, pre, suf) and n not in taken
    assert names.mangle("u1", codegen.RESERVED, (), pre, suf) == "u1"
    with pytest.raises(ValueError):
        names.mangle("x", (), (), ("v",))


def test_parser_shares_the_table():
    from isval_sym import exprparse
    assert names.SPEC_RESERVED <= exprparse.RESERVED
    assert names.C_KEYWORDS <= codegen.RESERVED and names.PY_RESERVED <= codegen.RESERVED
    for word in ("typeof", "M_PIl", "MAXFLOAT", "FP_INT_UPWARD", "SNAN", "NULL", "I", "complex"):
        assert word in codegen.RESERVED, word


# ---------------------------------------------------------------------------
# every name: refused clearly, or handled by every evaluator
# ---------------------------------------------------------------------------
def test_loader_refuses_reserved_names_in_one_line(tmp_path):
    universe = namesets.python_names() | namesets.c_names() | {"numpy", "mpmath", "E", "np"}
    refused = sorted(set(universe) - set(_accepted(universe)))
    assert {"int", "class", "lambda", "numpy", "mpmath", "sin", "E", "pi"} <= set(refused)
    for i, n in enumerate(refused):
        path = tmp_path / f"r{i}.yaml"
        path.write_text(yaml.safe_dump(namesets.spec_doc(f"r{i}", "u", ["a", n], "x", [])))
        with pytest.raises(SpecError) as err:
            load_spec(str(path))
        assert "reserved" in str(err.value) and f"params.{n}" in str(err.value), n
    r = _isval("prove", "-q", str(tmp_path / "r0.yaml"))
    assert r.returncode == 2
    assert r.stderr.count("isval: error:") == 1 and "Traceback" not in r.stderr


def _neutral(doc_names: list[str]) -> dict[str, str]:
    return {n: f"q{i}" for i, n in enumerate(doc_names)}


def _write(tmp_path, name: str, inp: str, params: list[str], out: str, lets: list[str]) -> str:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(namesets.spec_doc(name, inp, params, out, lets), sort_keys=False))
    return str(path)


def _face(spec, u, P):
    """T, pdf (numpy) and the pdf in mpmath at the first point."""
    x = compiled(spec).T(u, P)
    pdf = compiled(spec).pdf(x, P)
    fmp = lambdify_mp(spec.pdf, tuple(spec.outputs) + spec.param_symbols)
    with mpmath.workdps(30):
        v = fmp(*[mpmath.mpf(float(t)) for t in list(x[0]) + list(P)])
    return x, pdf, float(v)


FACE_SHARDS = 4


def test_accepted_names_include_the_evaluators_own():
    acc = _accepted(namesets.python_names())
    assert {"e", "mpf", "select", "minimum", "greater", "arctan2", "amin", "where"} & set(acc) \
        >= {"e", "mpf", "select", "minimum", "greater", "arctan2", "amin"}


@pytest.mark.parametrize("shard", range(FACE_SHARDS))
def test_numeric_face_ignores_every_python_name(tmp_path, shard):
    """Each accepted evaluator name, as input, output or param, evaluates exactly as a
    neutral name does (numpy T and pdf, mpmath pdf).  The groups of 10 names are dealt
    into FACE_SHARDS items (every group in exactly one), so xdist spreads them."""
    acc = _accepted(namesets.python_names())
    u = np.linspace(0.05, 0.95, 7).reshape(-1, 1)
    for k, group in enumerate(namesets.chunks(acc, 10)):
        if k % FACE_SHARDS != shard:
            continue
        group = group + [f"pad{i}" for i in range(10 - len(group))]
        inp, out, params = group[0], group[1], group[2:]
        spec = load_spec(_write(tmp_path, f"n{k}", inp, params, out, []))
        nm = _neutral(group)
        ref = load_spec(_write(tmp_path, f"m{k}", nm[inp], [nm[p] for p in params], nm[out], []))
        P = np.linspace(1.0, 2.0, len(params))
        got, want = _face(spec, u, P), _face(ref, u, P)
        for a, b, what in zip(got, want, ("T", "pdf", "mpmath pdf")):
            np.testing.assert_allclose(a, b, rtol=RTOL, err_msg=f"{what} with names {group}")


def _prove(paths: list[str]) -> list[dict]:
    r = _isval("prove", "-q", "--json", "--timeout", "20", *paths)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stdout[-2000:] + r.stderr[-2000:]
    reports = json.loads(r.stdout)["results"]
    assert len(reports) == len(paths)
    return reports


def test_prove_holds_with_the_evaluators_own_names(tmp_path):
    """Names seen to break prove (e with E, mpf, select, minimum, output greater, arctan2)
    and their neighbours hold; the slow test below covers every printer name."""
    acc = set(_accepted(namesets.python_names()))
    want = sorted((namesets.printer_names() | {"e", "mpf", "mpc", "select", "minimum", "greater",
                                                "arctan2", "amin", "amax", "heaviside"}) & acc)
    assert {"e", "mpf", "select", "minimum", "greater", "arctan2"} <= set(want)
    first = ["select", "greater", "e", "mpf", "minimum", "arctan2", "amin", "amax", "mpc",
             "heaviside"]
    assert set(first) <= set(want)
    for rep in _prove([_write(tmp_path, "p0", first[0], first[2:], first[1], [])]):
        assert rep["verdict"] in ("PROVED", "VERIFIED"), rep


@pytest.mark.slow
def test_prove_holds_with_every_printer_name(tmp_path):
    acc = set(_accepted(namesets.python_names()))
    want = sorted(namesets.printer_names() & acc)
    paths = []
    for k, g in enumerate(namesets.chunks(want, 10)):
        g = g + [f"pad{i}" for i in range(10 - len(g))]
        paths.append(_write(tmp_path, f"s{k}", g[0], g[2:], g[1], []))
    for rep in _prove(paths):
        assert rep["verdict"] in ("PROVED", "VERIFIED"), rep


def _generated_specs(tmp_path, universe: list[str]) -> list[str]:
    """Specs using every name of ``universe``: 1 input, 8 params, 1 output and as many
    lets as fit in one expression (MAX_CHARS)."""
    paths, i, k = [], 0, 0
    while i < len(universe):
        head = universe[i:i + 10]
        head = head + [f"pad{j}" for j in range(10 - len(head))]
        i += 10
        lets: list[str] = []
        while i < len(universe) and sum(len(v) + 5 for v in lets) < 2800:
            lets.append(universe[i])
            i += 1
        paths.append(_write(tmp_path, f"g{k}", head[0], head[2:], head[1], lets))
        k += 1
    return paths


def _compile_all(headers: list[str], workdir) -> None:
    for cc, lang, flags in namesets.MODES:
        if not namesets.GCC or not namesets.GXX:
            pytest.skip("needs gcc and g++")
        std = namesets.C_HEADERS if lang == "c" else namesets.CXX_HEADERS
        src = "".join(f"#include <{h}>\n" for h in std)
        src += "".join(f'#include "{h}"\n' for h in headers) + "int main(void) { return 0; }\n"
        path = os.path.join(workdir, "all." + ("c" if lang == "c" else "cpp"))
        with open(path, "w") as fh:
            fh.write(src)
        r = subprocess.run([cc, *flags, *namesets.WARN, "-fsyntax-only", path],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{cc} {' '.join(flags)}:\n{r.stderr[:3000]}"


@pytest.mark.slow
def test_generated_code_with_every_name_compiles_and_imports(tmp_path):
    universe = _accepted(namesets.python_names() | namesets.c_names())
    specdir = tmp_path / "specs"
    specdir.mkdir()
    paths = _generated_specs(specdir, universe)
    out = tmp_path / "gen"
    r = _isval("gen", "-o", str(out), str(specdir))
    assert r.returncode == 0, r.stderr[-2000:]
    headers = sorted(str(p) for p in (out / "c").glob("*.h"))
    assert len(headers) == len(paths)
    _compile_all(headers, str(tmp_path))
    u = np.linspace(0.05, 0.95, 5).reshape(-1, 1)
    P = np.linspace(1.0, 2.0, 8)
    for p in paths:
        spec = load_spec(p)
        mspec = importlib.util.spec_from_file_location(f"gen_{spec.name}",
                                                       out / "numpy" / f"{spec.name}.py")
        mod = importlib.util.module_from_spec(mspec)
        mspec.loader.exec_module(mod)
        x = mod.sample(u, P)
        np.testing.assert_allclose(x, compiled(spec).T(u, P), rtol=1e-12)
        np.testing.assert_allclose(mod.pdf(x, P), compiled(spec).pdf(x, P), rtol=1e-12)


def test_generated_code_with_header_names_compiles(tmp_path):
    """The names that broke headers before (typeof, M_PIl, MAXFLOAT, FP_INT_UPWARD, SNAN,
    NULL, I, complex ...) and generated-code prefixes/suffixes, in every mode (fast)."""
    words = ["typeof", "M_PIl", "MAXFLOAT", "FP_INT_UPWARD", "SNAN", "NULL", "I", "complex",
             "isval_mod", "ISVAL_PI", "g0_N_IN", "EOF", "stdin", "HUGE_VAL", "y0", "signgam",
             "linux", "unix", "fabs", "M_PI", "INFINITY", "NAN", "errno", "assert", "u", "x",
             "params", "t0", "sqrtf", "erfinv_"]
    words = _accepted(words)
    specdir = tmp_path / "specs"
    specdir.mkdir()
    paths = _generated_specs(specdir, words)
    out = tmp_path / "gen"
    r = _isval("gen", "-o", str(out), "--lang", "c", str(specdir))
    assert r.returncode == 0, r.stderr[-2000:]
    headers = sorted(str(p) for p in (out / "c").glob("*.h"))
    assert len(headers) == len(paths)
    _compile_all(headers, str(tmp_path))


def test_bundled_headers_compile_in_every_mode(tmp_path):
    """What the header comment claims: C99/C11/C++11/C++17, +/- _GNU_SOURCE, after the
    standard headers, for every generated header of the bundled specs."""
    root = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "generated", "c")
    headers = sorted(os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs if f.endswith(".h"))
    assert len(headers) > 20
    _compile_all(headers, str(tmp_path))
