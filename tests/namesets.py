"""Name universes for the name-shadowing tests, and spec documents that use many names.

``python_names()``: every name numpy, scipy.special, mpmath, Python's builtins and keywords
define, plus every identifier sympy's numeric printers know or emit (``printer_names()``).
``c_names()``: every identifier and macro the C and C++ standard headers define on this
machine (``gcc``/``g++ -E``, all the compile modes of :data:`MODES`), plus the static
``isval_sym.names`` table.  Only names the spec format can spell are kept.
"""
from __future__ import annotations

import builtins
import functools
import keyword
import re
import shutil
import subprocess

from isval_sym import names as isv_names
from isval_sym.exprparse import IDENT, MAX_NAME

GCC = shutil.which("gcc")
GXX = shutil.which("g++")
_TOKEN = re.compile(r"\b[A-Za-z][A-Za-z0-9_]*\b")

C_HEADERS = ("math.h", "stdio.h", "stdlib.h", "complex.h", "float.h")
CXX_HEADERS = ("cmath", "cstdio", "cstdlib", "cfloat", "math.h", "stdio.h", "stdlib.h", "float.h")
WARN = ["-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-Wfloat-conversion"]
#: (compiler, language, flags): C99/C11/C++11/C++17, each with and without -D_GNU_SOURCE,
#: plus gcc's default (GNU) mode, where ``typeof`` is a keyword
MODES = [(cc, lang, [std] + gnu)
         for cc, lang, stds in (("gcc", "c", ("-std=c99", "-std=c11")),
                                ("g++", "c++", ("-std=c++11", "-std=c++17")))
         for std in stds for gnu in ([], ["-D_GNU_SOURCE"])] + [("gcc", "c", ["-std=gnu11"])]


def spellable(name: str) -> bool:
    return bool(IDENT.match(name)) and len(name) <= MAX_NAME


def printer_names() -> set[str]:
    """Identifiers sympy's lambdify printers know or emit for the expression language."""
    import sympy as sp
    from sympy.printing import numpy as spnp
    from sympy.printing import pycode

    out: set[str] = set()
    for mod in (spnp, pycode):
        for attr in dir(mod):
            if attr.startswith("_known"):
                table = getattr(mod, attr)
                for k, v in table.items():
                    out |= set(_TOKEN.findall(f"{k} {v}"))
    x, y = sp.symbols("x y", real=True)
    probe = [sp.Piecewise((x, x < y), (y, True)) + sp.Min(x, y) + sp.Max(x, 1) + sp.Mod(x, 2)
             + sp.atan2(y, x) + sp.sign(x) + sp.Abs(y) + sp.floor(x) + sp.erf(x) + sp.erfinv(y / 9)
             + sp.E ** x + sp.E + sp.pi + sp.Rational(1, 3) + sp.sqrt(x) + sp.real_root(x, 3)
             + sp.Heaviside(x) + sp.oo * 0 + sp.asinh(x) + x ** y,
             sp.And(x > 1, sp.Or(y <= 2, sp.Not(x >= y)))]
    import inspect
    for modules in (["scipy", "numpy"], "mpmath", "numpy", "math"):
        for e in probe:
            out |= set(_TOKEN.findall(inspect.getsource(sp.lambdify((x, y), e, modules))))
    return out


@functools.lru_cache(maxsize=1)
def python_names() -> frozenset[str]:
    import mpmath
    import numpy
    import scipy.special

    raw = set(dir(numpy)) | set(dir(scipy.special)) | set(dir(mpmath)) | set(dir(builtins))
    raw |= set(keyword.kwlist) | set(keyword.softkwlist) | printer_names()
    return frozenset(n for n in raw if spellable(n))


def _preprocess(cc: str, lang: str, flags: list[str], headers: tuple[str, ...]) -> set[str]:
    src = "".join(f"#include <{h}>\n" for h in headers)
    out: set[str] = set()
    macros = subprocess.run([cc, "-x", lang, *flags, "-E", "-dM", "-"], input=src,
                            capture_output=True, text=True, check=True).stdout
    out |= {line.split()[1].split("(")[0] for line in macros.splitlines()
            if line.startswith("#define ")}
    if lang == "c":  # C++ headers' bodies are template code: macros are what leaks there
        body = subprocess.run([cc, "-x", lang, *flags, "-E", "-P", "-"], input=src,
                              capture_output=True, text=True, check=True).stdout
        out |= set(_TOKEN.findall(body))
    return out


@functools.lru_cache(maxsize=1)
def c_names() -> frozenset[str]:
    raw = set(isv_names.C_LIBRARY) | set(isv_names.C_KEYWORDS)
    for cc, lang, flags in MODES:
        if shutil.which(cc):
            raw |= _preprocess(cc, lang, flags, C_HEADERS if lang == "c" else CXX_HEADERS)
    return frozenset(n for n in raw if spellable(n))


def chunks(names: list[str], size: int) -> list[list[str]]:
    return [names[i:i + size] for i in range(0, len(names), size)]


def balanced_sum(terms: list[str]) -> str:
    """``t1 + ... + tk`` bracketed as a balanced tree (nesting ~log2 k, within MAX_DEPTH)."""
    if len(terms) == 1:
        return terms[0]
    h = len(terms) // 2
    return f"({balanced_sum(terms[:h])} + {balanced_sum(terms[h:])})"


def spec_doc(name: str, inp: str, params: list[str], out: str, lets: list[str]) -> dict:
    """A correct spec on [0, C] with C = sum(params) + E + 1/3 > 0, x = C*min(u, 2) (through
    the ``lets``, each min(u, 2)), pdf = 1/C where atan2(x, 1) >= 0: it uses E, a rational,
    Min, atan2, a Piecewise and a relation, so every evaluator prints its own names for them."""
    S = " + ".join(params) if params else "1"
    C = f"({S} + E + 1/3)"
    body = balanced_sum(lets) if lets else f"min({inp}, 2)"
    doc = {"name": name, "description": "name-shadowing test spec",
           "inputs": [inp], "params": {p: [1, 2] for p in params},
           "let": [{v: f"min({inp}, 2)"} for v in lets],
           "output": [{out: f"{C}*({body})/{max(len(lets), 1)}"}],
           "measure": "lebesgue",
           "pdf": f"where(atan2({out}, 1) >= 0, 1/{C}, 0)",
           "support": {"domain": "box", "box": {out: [0, C]}, "where": [f"{out} > -1"]}}
    if not lets:
        del doc["let"]
    return doc
