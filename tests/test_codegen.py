"""Generated reference code (``isval gen``) agrees with the spec and compiles cleanly.

Agreement criterion (all comparisons): for each output column with reference b
and candidate a, ``|a - b| <= rtol * (|b| + max|b|)`` at every point where the
reference is finite (and non-finite exactly where the reference is), i.e.
relative error ``rtol`` measured against the larger of the value and the
column's scale.  A wrong formula gives O(1) errors; the scale term only absorbs
last-bit differences amplified by cancellation near zeros of a coordinate.

- numpy vs sympy ``lambdify`` (float64): rtol = 1e-12
- C double vs numpy: rtol = 1e-12
- round trip (specs with an ``inverse``, bundled correct specs): numpy
  ``inverse(sample(u))`` = u within 1e-9 absolute (float64)
- C float (``_f``) vs C double at the same float-rounded inputs: the scaled error,
  in float ulps (2**-24), must be <= 4 * E + 16, where E is the same error of the
  generated NumPy module evaluated entirely in float32 (``dtype=numpy.float32``)
  against its float64 run.  Justification: a float evaluation of a formula errs
  by its own conditioning times the unit roundoff; cancellation-prone formulas
  (e.g. ``sin(phi)/sqrt(1 - cos(phi)**2)`` in a broken spec's jacobian) lose
  thousands of ulps in *any* float evaluation.  E measures that intrinsic loss
  independently of the C code (numpy's own float32 kernels), so the bound says
  "the C float twin is no worse than 4x an independent float32 evaluation, plus
  16 ulps for libm differences"; a wrong literal, formula or precision gives
  O(1) or ~1e-7-relative errors and fails it wherever the formula is well
  conditioned (E <= ~30 ulps for every bundled spec but one jacobian).

Points: scrambled Sobol (scipy.stats.qmc.Sobol, seed 20240917), 256 points in
[0,1)^(n + P), the last P coordinates mapped affinely onto the parameter ranges.
"""
from __future__ import annotations

import ast
import ctypes
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from isval_sym import codegen
from isval_sym.codegen import check_generated, generate, write_generated
from isval_sym.derive import derive
from isval_sym.errors import SpecError
from isval_sym.model import Measure, Param, Spec, Support
from isval_sym.names import safe_lambdify
from isval_sym.spec import load_spec

from conftest import session_dir

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC_DIR = os.path.join(ROOT, "specs")
SEED = 20240917
N_POINTS = 256
RTOL = 1e-12
FLOAT_ULP = 2.0 ** -24
GCC = shutil.which("gcc")
GXX = shutil.which("g++")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion",
           "-Wfloat-conversion", "-O2"]
CXX_FLAGS = ["-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion",
             "-Wfloat-conversion", "-O2"]


# ---------------------------------------------------------------------------
# hand-built specs covering the printer's features
# ---------------------------------------------------------------------------
def _spec(name, inputs, params, lets, outputs, raw, measure, pdf, support, inverse=None) -> Spec:
    subs: dict = {}
    for s, e in lets:
        subs[s] = e.xreplace(subs)
    transform = tuple(sp.sympify(e).xreplace(subs) for e in raw)
    return Spec(path=f"/nonexistent/{name}.yaml",
                source_sha256=hashlib.sha256(name.encode()).hexdigest(), name=name,
                description=f"hand-built test spec {name} */ ?? \\", inputs=tuple(inputs),
                input_pdf=sp.S.One, params=tuple(params), lets=tuple(lets),
                outputs=tuple(outputs), transform_raw=tuple(raw), transform=transform,
                measure=measure, pdf=pdf, support=support,
                inverse=None if inverse is None else tuple(sp.sympify(e) for e in inverse))


def hand_specs() -> list[Spec]:
    """Specs exercising lets, params (incl. Python/C++ keyword names), Piecewise,
    Mod, Min/Max, sign, Abs, atan2, floor, erf/erfinv, cbrt, half/large powers, and
    inverses (Mod, atan2, Piecewise, erf, 3/2 powers, params; features_t has none)."""
    u1, u2, u3 = sp.symbols("u1 u2 u3", positive=True)
    x, y, z = sp.symbols("x y z", real=True)
    r, phi = sp.symbols("r phi", real=True)
    out = [_spec("cosine_hemisphere_t", [u1, u2], [], [(r, sp.sqrt(u1)), (phi, 2 * sp.pi * u2)],
                 [x, y, z], [r * sp.cos(phi), r * sp.sin(phi), sp.sqrt(1 - u1)],
                 Measure("surface"), z / sp.pi, Support("sphere", where=(z > 0,)),
                 inverse=[x ** 2 + y ** 2, sp.Mod(sp.atan2(y, x) / (2 * sp.pi), 1)])]
    lam = sp.Symbol("lambda", positive=True)
    new = sp.Symbol("new", positive=True)   # a C++ keyword
    out.append(_spec("exponential_t", [u1], [Param("lambda", lam, sp.S.Half, sp.Integer(4)),
                                             Param("new", new, sp.Integer(1), sp.Integer(2))], [],
                     [x], [-sp.log(1 - u1) / lam * new / new], Measure("lebesgue"),
                     lam * sp.exp(-lam * x), Support("box", box=((x, sp.S.Zero, sp.oo),)),
                     inverse=[1 - sp.exp(-lam * x)]))
    s = sp.Symbol("s", real=True)
    out.append(_spec(
        "features_t", [u1, u2], [Param("s", s, sp.Integer(-1), sp.Integer(1))], [],
        [x, y],
        [sp.Mod(u1 + s, 1) + sp.Max(u1, sp.Rational(3, 10)) * u2 ** 11,
         sp.Piecewise((3 * u2 ** 2, u2 < sp.S.Half), (sp.sqrt(u2) * u1 ** sp.Rational(5, 2), True))
         + sp.Min(u1, u2) ** 2 + sp.Abs(s - u1) * sp.sign(u2 - sp.Rational(1, 3))],
        Measure("lebesgue"),
        sp.Abs(x - sp.Rational(1, 2)) * sp.sign(y - sp.Rational(1, 5)) + sp.atan2(y, x + 1)
        + sp.Min(x, y) + sp.floor(3 * x) + sp.Max(x, y ** 3) + sp.Float("0.1") * s
        + sp.Piecewise((x ** -3, (x > 0.2) & (y < 1)), (sp.E ** y, True)),
        Support("box", box=((x, sp.S.Zero, sp.Integer(2)), (y, sp.S.Zero, sp.Integer(2))))))
    mu, sigma = sp.Symbol("mu", real=True), sp.Symbol("sigma", positive=True)
    out.append(_spec(
        "gaussian_erfinv_t", [u1], [Param("mu", mu, sp.Integer(-1), sp.Integer(1)),
                                    Param("sigma", sigma, sp.S.Half, sp.Integer(2))], [],
        [x], [mu + sigma * sp.sqrt(2) * sp.erfinv(2 * u1 - 1)], Measure("lebesgue"),
        sp.exp(-(x - mu) ** 2 / (2 * sigma ** 2)) / (sigma * sp.sqrt(2 * sp.pi))
        * (1 + sp.erf(x - mu) - sp.erf(x - mu)), Support("box", box=((x, -sp.oo, sp.oo),)),
        inverse=[(1 + sp.erf((x - mu) / (sigma * sp.sqrt(2)))) / 2]))
    th = sp.Symbol("th", real=True)
    out.append(_spec(
        "ball_t", [u1, u2, u3], [], [(r, sp.cbrt(u1)), (th, sp.acos(1 - 2 * u2)), (phi, 2 * sp.pi * u3)],
        [x, y, z], [r * sp.sin(th) * sp.cos(phi), r * sp.sin(th) * sp.sin(phi), r * sp.cos(th)],
        Measure("lebesgue"), 3 / (4 * sp.pi) + 0 * x,
        Support("box", box=((x, -1, 1), (y, -1, 1), (z, -1, 1)), where=(x**2 + y**2 + z**2 < 1,)),
        inverse=[(x ** 2 + y ** 2 + z ** 2) ** sp.Rational(3, 2),
                 (1 - z / sp.sqrt(x ** 2 + y ** 2 + z ** 2)) / 2,
                 sp.Piecewise((sp.atan2(y, x) / (2 * sp.pi) + 1, sp.atan2(y, x) < 0),
                              (sp.atan2(y, x) / (2 * sp.pi), True))]))
    # names that collide with generated-code identifiers, macros or keywords
    n_in, dt = sp.Symbol("N_IN", positive=True), sp.Symbol("dtype", positive=True)
    q, linux = sp.Symbol("_q", real=True), sp.Symbol("linux", real=True)
    out.append(_spec("names_t", [n_in], [Param("dtype", dt, sp.Integer(1), sp.Integer(2))],
                     [(q, dt * n_in)], [linux], [q + 0 * n_in], Measure("lebesgue"),
                     1 / dt + 0 * linux, Support("box", box=((linux, sp.S.Zero, dt),)),
                     inverse=[linux / dt]))
    return out


_BUNDLED: list[tuple[Spec, str]] = []
_MIXTURE_OF: dict[str, object] = {}   # whole-sampler spec name -> its multi-lobe spec
_GENERATED: dict[tuple[str, str, str, str], str] = {}


def bundled() -> list[tuple[Spec, str]]:
    """(spec, subdir) for every bundled spec, loaded once."""
    from isval_sym.spec import load_spec
    if not _BUNDLED:
        from isval_sym.mixture import Mixture, branch_spec, flat_spec
        for p, sub in codegen.spec_files([SPEC_DIR]):
            spec = load_spec(p)
            if isinstance(spec, Mixture):   # generated as the whole sampler and one file per branch
                _BUNDLED.append((flat_spec(spec), sub))
                _MIXTURE_OF[spec.name] = spec
                _BUNDLED.extend((branch_spec(spec, i), sub) for i in range(len(spec.branches)))
            else:
                _BUNDLED.append((spec, sub))
    return _BUNDLED


def bundled_specs() -> list[Spec]:
    return [s for s, _ in bundled()]


_SHARED: list[Path] = []   # the session's directory of generated texts, shared by xdist workers


@pytest.fixture(scope="session", autouse=True)
def _shared_texts(tmp_path_factory: pytest.TempPathFactory) -> None:
    d = session_dir(tmp_path_factory) / "codegen-texts"
    d.mkdir(exist_ok=True)
    _SHARED[:] = [d]


def gen(spec: Spec, lang: str) -> str:
    """The one generated text of ``spec`` in ``lang`` (memoised per test session: in this
    process, and on disk for the other xdist workers, so each spec is printed once)."""
    key = (spec.path, spec.source_sha256, spec.name)
    if key + (lang,) not in _GENERATED:
        disk = _SHARED[0] / (hashlib.sha256(repr(key).encode()).hexdigest() + ".json") if _SHARED else None
        if disk is not None and disk.is_file():
            texts = json.loads(disk.read_text(encoding="utf-8"))
        else:
            prep = codegen.prepare(spec)   # shared by both languages, as in write_generated
            texts = {"c": codegen.render_c(spec, prep), "numpy": codegen.render_numpy(spec, prep)}
            if disk is not None:           # written whole, then renamed: a reader sees all or nothing
                part = disk.with_suffix(f".{os.getpid()}.part")
                part.write_text(json.dumps(texts), encoding="utf-8")
                os.replace(part, disk)
        _GENERATED[key + ("c",)] = texts["c"]
        _GENERATED[key + ("numpy",)] = texts["numpy"]
    return _GENERATED[key + (lang,)]


HAND = hand_specs()


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _points(spec: Spec, n_points: int = N_POINTS) -> tuple[np.ndarray, np.ndarray]:
    from scipy.stats import qmc

    d = spec.n + len(spec.params)
    pts = qmc.Sobol(d=d, scramble=True, seed=SEED).random(n_points)
    u = pts[:, :spec.n]
    lo = np.array([p.lo_f for p in spec.params])
    hi = np.array([p.hi_f for p in spec.params])
    params = lo + (hi - lo) * pts[:, spec.n:] if spec.params else np.zeros((n_points, 0))
    return u, params


def _load_module(text: str, path: str):
    with open(path, "w") as fh:
        fh.write(text)
    name = "gen_" + hashlib.sha256(path.encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _agree(a: np.ndarray, b: np.ndarray, rtol: float, what: str) -> float:
    """Assert the module-doc criterion; return the worst scaled error."""
    a = np.asarray(a, dtype=float).reshape(len(b), -1)
    b = np.asarray(b, dtype=float).reshape(len(b), -1)
    fin = np.isfinite(b)
    assert np.array_equal(fin, np.isfinite(a)), f"{what}: finite at different points"
    assert fin.mean() > 0.5, f"{what}: reference mostly non-finite"
    worst = 0.0
    for k in range(b.shape[1]):
        f = fin[:, k]
        if not f.any():
            continue
        scale = np.max(np.abs(b[f, k]))
        err = np.abs(a[f, k] - b[f, k]) / (np.abs(b[f, k]) + scale + 1e-300)
        worst = max(worst, float(err.max()))
    assert worst <= rtol, f"{what}: worst scaled error {worst:.3e} > {rtol:.1e}"
    return worst


def _reference(spec: Spec, u: np.ndarray, params: np.ndarray):
    """sympy lambdify (float64) of transform, pdf at the transform, and abs_det."""
    args = list(spec.inputs) + list(spec.param_symbols)
    cols = [u[:, i] for i in range(spec.n)] + [params[:, j] for j in range(len(spec.params))]
    with np.errstate(all="ignore"):
        xs = [np.broadcast_to(safe_lambdify(args, e, ["scipy", "numpy"])(*cols), (len(u),)).astype(float)
              for e in spec.transform]
        x = np.stack(xs, axis=1)
        pargs = list(spec.outputs) + list(spec.param_symbols)
        pcols = [x[:, i] for i in range(spec.m)] + cols[spec.n:]
        pdf = np.broadcast_to(safe_lambdify(pargs, codegen.support_pdf(spec), ["scipy", "numpy"])(*pcols),
                              (len(u),))
        jac_expr = codegen.real_form(codegen.almost_everywhere(derive(spec).abs_det))
        # with its common subexpressions: as one tree, spherical_triangle's det prints for seconds
        jac = np.broadcast_to(safe_lambdify(args, jac_expr, ["scipy", "numpy"], cse=True)(*cols), (len(u),))
    return x, np.asarray(pdf, float), np.asarray(jac, float)


def _reference_inverse(spec: Spec, x: np.ndarray, params: np.ndarray) -> np.ndarray:
    """sympy lambdify (float64) of the declared inverse at outputs ``x``."""
    args = list(spec.outputs) + list(spec.param_symbols)
    cols = [x[:, i] for i in range(spec.m)] + [params[:, j] for j in range(len(spec.params))]
    with np.errstate(all="ignore"):
        us = [np.broadcast_to(safe_lambdify(args, e, ["scipy", "numpy"])(*cols), (len(x),)).astype(float)
              for e in spec.inverse]
    return np.stack(us, axis=1)


def _wrapper_source(specs: list[Spec], headers: list[str]) -> str:
    """A C TU including every header, with exported batch wrappers (double and float)."""
    lines = [f'#include "{h}"' for h in headers]
    for s in specs:
        n, m, P = s.n, s.m, len(s.params)
        for T, sfx in (("double", ""), ("float", "_f")):
            lines.append(textwrap.dedent(f"""
            void w_{s.name}_sample{sfx}(int N, const {T} *u, const {T} *p, {T} *x)
            {{ int i; for (i = 0; i < N; ++i) {s.name}_sample{sfx}(u + i * {n}, p + i * {P}, x + i * {m}); }}
            void w_{s.name}_pdf{sfx}(int N, const {T} *x, const {T} *p, {T} *out)
            {{ int i; for (i = 0; i < N; ++i) out[i] = {s.name}_pdf{sfx}(x + i * {m}, p + i * {P}); }}
            void w_{s.name}_jacobian{sfx}(int N, const {T} *u, const {T} *p, {T} *out)
            {{ int i; for (i = 0; i < N; ++i) out[i] = {s.name}_jacobian{sfx}(u + i * {n}, p + i * {P}); }}
            """))
            if s.inverse is not None:
                lines.append(textwrap.dedent(f"""
                void w_{s.name}_inverse{sfx}(int N, const {T} *x, const {T} *p, {T} *u)
                {{ int i; for (i = 0; i < N; ++i) {s.name}_inverse{sfx}(x + i * {m}, p + i * {P}, u + i * {n}); }}
                """))
        lines.append(f"int w_{s.name}_has_inverse(void) {{ return {s.name.upper()}_HAS_INVERSE; }}")
    return "\n".join(lines)


def _compile(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stderr[:4000]}"


def _write_headers(specs: list[Spec], d: str) -> list[str]:
    names = []
    for s in specs:
        name = f"{s.name}.h"
        with open(os.path.join(d, name), "w") as fh:
            fh.write(gen(s, "c"))
        names.append(name)
    return names


def _call(lib, fn: str, dtype, N: int, a: np.ndarray, p: np.ndarray, width: int) -> np.ndarray:
    ct = ctypes.c_double if dtype == np.float64 else ctypes.c_float
    a = np.ascontiguousarray(a, dtype=dtype)
    p = np.ascontiguousarray(p if p.size else np.zeros((N, 1)), dtype=dtype)
    out = np.zeros((N, width), dtype=dtype)
    f = getattr(lib, fn)
    ptr = ctypes.POINTER(ct)
    f.argtypes = [ctypes.c_int, ptr, ptr, ptr]
    f(N, a.ctypes.data_as(ptr), p.ctypes.data_as(ptr), out.ctypes.data_as(ptr))
    return out


# ---------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------
def _check_numpy_vs_sympy(spec: Spec, tmp_path) -> None:
    mod = _load_module(gen(spec, "numpy"),
                       str(tmp_path / f"{spec.name}.py"))
    u, params = _points(spec)
    x_ref, pdf_ref, jac_ref = _reference(spec, u, params)
    _agree(mod.sample(u, params), x_ref, RTOL, f"{spec.name} sample")
    _agree(mod.pdf(x_ref, params), pdf_ref, RTOL, f"{spec.name} pdf")
    _agree(mod.jacobian(u, params), jac_ref, RTOL, f"{spec.name} jacobian")
    assert mod.HAS_INVERSE is (spec.inverse is not None)
    if spec.inverse is not None:
        u_inv = mod.inverse(x_ref, params)
        assert u_inv.shape == (len(u), spec.n) and u_inv.dtype == np.float64
        _agree(u_inv, _reference_inverse(spec, x_ref, params), RTOL, f"{spec.name} inverse")
    else:
        assert not hasattr(mod, "inverse")
    # module constants and shape conventions
    assert mod.NAME == spec.name and mod.N_IN == spec.n and mod.N_OUT == spec.m
    assert [p[0] for p in mod.PARAMS] == [p.name for p in spec.params]
    assert mod.MEASURE == spec.measure.kind and mod.SPEC_SHA256 == spec.source_sha256
    if spec.params:
        one = mod.sample(u[:3], params[0])
        assert one.shape == (3, spec.m)
        np.testing.assert_array_equal(one[0], mod.sample(u[:1], params[:1])[0])


@pytest.mark.parametrize("spec", HAND, ids=[s.name for s in HAND])
def test_numpy_matches_sympy_hand(spec, tmp_path):
    _check_numpy_vs_sympy(spec, tmp_path)


BUNDLED_PATHS = [p for p, _ in codegen.spec_files([SPEC_DIR])]


def _specs_of(path: str) -> list[Spec]:
    """The generated units of one bundled spec file: the spec, or a mixture's whole sampler
    and its branches (as ``bundled``)."""
    from isval_sym.mixture import Mixture, branch_spec, flat_spec
    from isval_sym.spec import load_spec
    spec = load_spec(path)
    if isinstance(spec, Mixture):
        return [flat_spec(spec)] + [branch_spec(spec, i) for i in range(len(spec.branches))]
    return [spec]


def test_bundled_specs_found():
    assert len(BUNDLED_PATHS) >= 10, "bundled specs missing"


@pytest.mark.parametrize("path", BUNDLED_PATHS, ids=[os.path.relpath(p, SPEC_DIR) for p in BUNDLED_PATHS])
def test_numpy_matches_sympy_bundled(path, tmp_path):
    for spec in _specs_of(path):
        _check_numpy_vs_sympy(spec, tmp_path)


def test_numpy_imports_only_numpy():
    for spec in HAND:
        tree = ast.parse(gen(spec, "numpy"))
        mods = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                mods.add(node.module)
        assert mods == {"numpy"}, mods


def test_numpy_erf_helpers_accurate(tmp_path):
    """The module's own erf/erfinv (numpy only) against scipy.special, incl. tails."""
    from scipy import special
    mod = _load_module(gen(HAND[3], "numpy"),
                       str(tmp_path / "g.py"))
    x = np.concatenate([np.linspace(-6, 6, 2001), [0.0, 1e-300, 1e-8, 27.0, -27.0]])
    ref = special.erf(x)
    assert np.max(np.abs(mod._erf(x) - ref) / np.maximum(np.abs(ref), 1e-300)) < 1e-14
    y = np.concatenate([np.linspace(-0.999999, 0.999999, 4001), [0.0, 1e-12, 1 - 1e-15, -1 + 1e-12]])
    ref = special.erfinv(y)
    rel = np.abs(mod._erfinv(y) - ref) / np.maximum(np.abs(ref), 1e-300)
    assert rel.max() < 1e-13, rel.max()
    edge = mod._erfinv(np.array([1.0, -1.0, 1.5]))
    assert edge[0] == np.inf and edge[1] == -np.inf and np.isnan(edge[2])


@pytest.fixture(scope="module")
def c_lib(tmp_path_factory):
    """All hand-built and bundled headers in one strict C99 TU, built as a shared library."""
    assert GCC, "gcc is required"
    d = tmp_path_factory.mktemp("clib")
    specs = HAND + bundled_specs()
    headers = _write_headers(specs, str(d))
    src = d / "wrap.c"
    src.write_text(_wrapper_source(specs, headers))
    so = d / "libwrap.so"
    _compile([GCC, *C_FLAGS, "-shared", "-fPIC", "-o", str(so), str(src), "-lm"])
    return ctypes.CDLL(str(so)), specs, d


def test_c_double_matches_numpy_and_float_within_bound(c_lib, tmp_path):
    lib, specs, _ = c_lib
    worst_float: dict[str, float] = {}
    for spec in specs:
        mod = _load_module(gen(spec, "numpy"),
                           str(tmp_path / f"{spec.name}.py"))
        u, params = _points(spec)
        N = len(u)
        x_np = mod.sample(u, params)
        c_x = _call(lib, f"w_{spec.name}_sample", np.float64, N, u, params, spec.m)
        _agree(c_x, x_np, RTOL, f"{spec.name} C sample")
        _agree(_call(lib, f"w_{spec.name}_pdf", np.float64, N, x_np, params, 1),
               mod.pdf(x_np, params), RTOL, f"{spec.name} C pdf")
        _agree(_call(lib, f"w_{spec.name}_jacobian", np.float64, N, u, params, 1),
               mod.jacobian(u, params), RTOL, f"{spec.name} C jacobian")
        assert getattr(lib, f"w_{spec.name}_has_inverse")() == (spec.inverse is not None)
        if spec.inverse is not None:
            _agree(_call(lib, f"w_{spec.name}_inverse", np.float64, N, x_np, params, spec.n),
                   mod.inverse(x_np, params), RTOL, f"{spec.name} C inverse")
        # float twins vs double at the same float-rounded inputs, against numpy-float32
        uf, pf = u.astype(np.float32), params.astype(np.float32)
        ud, pd = uf.astype(np.float64), pf.astype(np.float64)
        xd = _call(lib, f"w_{spec.name}_sample", np.float64, N, ud, pd, spec.m)
        x32 = xd.astype(np.float32)
        x64 = x32.astype(np.float64)
        cases = {
            "sample": (_call(lib, f"w_{spec.name}_sample_f", np.float32, N, uf, pf, spec.m), xd,
                       mod.sample(uf, pf, dtype=np.float32), mod.sample(ud, pd)),
            "pdf": (_call(lib, f"w_{spec.name}_pdf_f", np.float32, N, x32, pf, 1),
                    _call(lib, f"w_{spec.name}_pdf", np.float64, N, x64, pd, 1),
                    mod.pdf(x32, pf, dtype=np.float32), mod.pdf(x64, pd)),
            "jacobian": (_call(lib, f"w_{spec.name}_jacobian_f", np.float32, N, uf, pf, 1),
                         _call(lib, f"w_{spec.name}_jacobian", np.float64, N, ud, pd, 1),
                         mod.jacobian(uf, pf, dtype=np.float32), mod.jacobian(ud, pd)),
        }
        if spec.inverse is not None:
            cases["inverse"] = (_call(lib, f"w_{spec.name}_inverse_f", np.float32, N, x32, pf, spec.n),
                                _call(lib, f"w_{spec.name}_inverse", np.float64, N, x64, pd, spec.n),
                                mod.inverse(x32, pf, dtype=np.float32), mod.inverse(x64, pd))
        for fn, (cf, cd, nf, nd) in cases.items():
            assert nf.dtype == np.float32, f"{spec.name} {fn}: numpy float32 run promoted"
            e_np = _agree(nf, nd, 1.0, f"{spec.name} numpy float32 {fn}") / FLOAT_ULP
            bound = (4 * e_np + 16) * FLOAT_ULP
            e_c = _agree(cf, cd, bound, f"{spec.name} C float {fn} (numpy float32: {e_np:.1f} ulp)")
            worst_float[fn] = max(worst_float.get(fn, 0.0), e_c / FLOAT_ULP)
    print("worst C float error (float ulp of scale): "
          + ", ".join(f"{fn} {e:.1f}" for fn, e in worst_float.items()))


def test_c_erfinv_helper_accurate(c_lib, tmp_path):
    """C isval_erfinv (double) against scipy, through the gaussian spec's sample."""
    from scipy import special
    lib, _, _ = c_lib
    u = np.linspace(1e-9, 1 - 1e-9, 1000)[:, None]  # even count: avoids erfinv(0) = 0
    p = np.tile([0.0, 1.0], (len(u), 1))
    x = _call(lib, "w_gaussian_erfinv_t_sample", np.float64, len(u), u, p, 1)[:, 0]
    ref = np.sqrt(2) * special.erfinv(2 * u[:, 0] - 1)
    assert np.max(np.abs(x - ref) / np.abs(ref)) < 1e-13


def test_headers_compile_as_cxx(c_lib):
    """The strict C TU also compiles as C++11; every header survives double inclusion."""
    assert GXX, "g++ is required"
    _, _, d = c_lib
    _compile([GXX, *CXX_FLAGS, "-O0", "-x", "c++", "-c", "-o", str(d / "wrap_cxx.o"),
              str(d / "wrap.c")])
    headers = sorted(f for f in os.listdir(d) if f.endswith(".h"))
    (d / "twice.c").write_text("".join(f'#include "{h}"\n#include "{h}"\n' for h in headers)
                               + "int main(void) { return 0; }\n")
    for compiler, flags in ((GCC, C_FLAGS), (GXX, CXX_FLAGS)):
        _compile([compiler, *flags, "-x", "c" if compiler == GCC else "c++", "-fsyntax-only",
                  str(d / "twice.c")])


def test_sanitizers_run_clean(tmp_path):
    """ASan+UBSan build: every function on exact-size heap arrays (P = 0 -> malloc(0))."""
    specs = HAND
    headers = _write_headers(specs, str(tmp_path))
    body = [f'#include "{h}"' for h in headers] + ["#include <stdio.h>", "#include <stdlib.h>",
                                                   "int main(void) {", "  double acc = 0.0;",
                                                   "  float accf = 0.0f;", "  int k, i;"]
    for s in specs:
        n, m, P = s.n, s.m, len(s.params)
        lo = [p.lo_f for p in s.params]
        hi = [p.hi_f for p in s.params]
        body.append(textwrap.dedent(f"""
        for (k = 0; k < 64; ++k) {{
          double *u = (double *)malloc(sizeof(double) * {n}), *p = (double *)malloc(sizeof(double) * {P});
          double *x = (double *)malloc(sizeof(double) * {m});
          float *uf = (float *)malloc(sizeof(float) * {n}), *pf = (float *)malloc(sizeof(float) * {P});
          float *xf = (float *)malloc(sizeof(float) * {m});
          double *v = (double *)malloc(sizeof(double) * {n}); float *vf = (float *)malloc(sizeof(float) * {n});
          for (i = 0; i < {n}; ++i) {{ u[i] = (k + 0.5 + 0.37 * i) / 64.0; u[i] -= (int)u[i]; uf[i] = (float)u[i]; }}
          {''.join(f'p[{j}] = {lo[j]!r} + ({hi[j]!r} - {lo[j]!r}) * ((k * 7 % 64) + 0.5) / 64.0; pf[{j}] = (float)p[{j}]; ' for j in range(P))}
          {s.name}_sample(u, p, x); acc += {s.name}_pdf(x, p) + {s.name}_jacobian(u, p);
          {s.name}_sample_f(uf, pf, xf); accf += {s.name}_pdf_f(xf, pf) + {s.name}_jacobian_f(uf, pf);
          {f"{s.name}_inverse(x, p, v); {s.name}_inverse_f(xf, pf, vf); for (i = 0; i < {n}; ++i) {{ acc += v[i]; accf += vf[i]; }}" if s.inverse is not None else ""}
          free(u); free(p); free(x); free(uf); free(pf); free(xf); free(v); free(vf);
        }}"""))
    body += ['  printf("%g %g\\n", acc, (double)accf);', "  return 0;", "}"]
    src = tmp_path / "san.c"
    src.write_text("\n".join(body))
    exe = tmp_path / "san"
    _compile([GCC, *C_FLAGS, "-O1", "-g", "-fsanitize=address,undefined",
              "-fno-sanitize-recover=all", "-o", str(exe), str(src), "-lm"])
    res = subprocess.run([str(exe)], capture_output=True, text=True,
                         env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert res.returncode == 0, res.stderr[:4000]
    assert "runtime error" not in res.stderr and "ERROR" not in res.stderr
    assert res.stdout.strip()


def test_float_code_has_no_double_operations():
    for spec in HAND:
        text = gen(spec, "c")
        float_part = text[text.index("/* ---- float"):]
        assert "double" not in float_part
        assert "M_PI" not in text
        assert "pow(" not in float_part and "pow(u1, 2" not in text
    feats = gen(HAND[2], "c")
    assert "pow(u2, 11.0)" in feats and "powf(u2, 11.0f)" in feats
    assert "u2*u2" in feats and "isval_mod(" in feats and "fmin(" in feats and "fmax(" in feats


def test_deterministic():
    """Same bytes on regeneration and under another hash seed in a fresh interpreter."""
    specs = HAND[:3]   # features_t has the most Piecewise/Min/Max/Mod structure
    texts = "".join(t for s in specs for lang in ("c", "numpy") for t in generate(s, lang).values())
    assert texts == "".join(gen(s, lang) for s in specs for lang in ("c", "numpy"))
    want = hashlib.sha256(texts.encode()).hexdigest()
    code = ("import sys, hashlib; sys.path.insert(0, %r); sys.path.insert(0, %r)\n"
            "from test_codegen import HAND\nfrom isval_sym.codegen import generate\n"
            "print(hashlib.sha256(''.join(t for s in HAND[:3] for l in ('c', 'numpy') "
            "for t in generate(s, l).values()).encode()).hexdigest())") % (
                ROOT, os.path.dirname(os.path.abspath(__file__)))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == want


def test_write_and_check_generated(tmp_path):
    specs = tmp_path / "specs"
    (specs / "broken").mkdir(parents=True)
    for name in ("cosine_hemisphere.yaml", "box_muller.yaml"):
        shutil.copy(os.path.join(SPEC_DIR, name), specs / name)
    broken = sorted(f for f in os.listdir(os.path.join(SPEC_DIR, "broken")) if f.endswith(".yaml"))[0]
    shutil.copy(os.path.join(SPEC_DIR, "broken", broken), specs / "broken" / broken)
    out = tmp_path / "generated"
    written = write_generated([str(specs)], str(out))
    rel = sorted(os.path.relpath(p, out) for p in written)
    stem = broken.rsplit(".", 1)[0]
    assert f"c/broken/{stem}.h" in rel and f"numpy/broken/{stem}.py" in rel
    assert "c/box_muller.h" in rel and "numpy/cosine_hemisphere.py" in rel and len(rel) == 6
    assert check_generated([str(specs)], str(out)) == []
    target = out / "c" / "box_muller.h"
    target.write_text(target.read_text().replace("x[0] =", "x[0] = 1.0 +"))
    assert check_generated([str(specs)], str(out)) == [str(target)]
    (out / "numpy" / "cosine_hemisphere.py").unlink()
    (out / "numpy" / "stray.py").write_text("# not generated\n")
    assert check_generated([str(specs)], str(out)) == sorted(
        [str(target), str(out / "numpy" / "cosine_hemisphere.py"), str(out / "numpy" / "stray.py")])
    write_generated([str(specs)], str(out), langs=("c", "numpy"))
    assert check_generated([str(specs)], str(out)) == [str(out / "numpy" / "stray.py")]
    # file arguments (as the CLI passes them): a fully listed directory still reports
    # extras, a single spec does not flag its siblings
    files = sorted(str(p) for p in specs.rglob("*.yaml"))
    assert check_generated(files, str(out)) == [str(out / "numpy" / "stray.py")]
    assert check_generated([str(specs / "box_muller.yaml")], str(out), langs=("c",)) == []


def test_repo_generated_in_sync():
    """generated/ in the repository holds exactly what the bundled specs generate
    (the same comparison as ``check_generated``, from this session's memoised texts)."""
    out = os.path.join(ROOT, "generated")
    want = {}
    for spec, sub in bundled():
        for lang, ext in (("c", ".h"), ("numpy", ".py")):
            text = gen(spec, lang)
            if spec.name in _MIXTURE_OF:   # the whole sampler's header states the per-branch identity
                from isval_sym.mixture_codegen import annotate
                text = annotate(text, _MIXTURE_OF[spec.name], lang)
            want["/".join(x for x in (lang, sub, spec.name + ext) if x)] = text
    have = {}
    for lang, ext in (("c", ".h"), ("numpy", ".py")):
        for dirpath, _, files in os.walk(os.path.join(out, lang)):
            for f in files:
                if f.endswith(ext):
                    full = os.path.join(dirpath, f)
                    with open(full, encoding="utf-8") as fh:
                        have[os.path.relpath(full, out).replace(os.sep, "/")] = fh.read()
    assert sorted(have) == sorted(want), "missing or extra files under generated/"
    stale = [k for k in want if have[k] != want[k]]
    assert not stale, f"stale: {stale} (run `isval gen`)"


def test_unprintable_is_spec_error():
    base = HAND[1]
    u1 = base.inputs[0]
    bad_out = _spec("bad_out", [u1], [], [], list(base.outputs), [sp.gamma(u1 + 1)],
                    Measure("lebesgue"), sp.S.One, base.support)
    with pytest.raises(SpecError) as err:
        generate(bad_out, "c")
    assert err.value.field == "output" and "gamma" in err.value.message
    bad_pdf = _spec("bad_pdf", [u1], [], [], list(base.outputs), [u1],
                    Measure("lebesgue"), sp.besselj(0, base.outputs[0]), base.support)
    with pytest.raises(SpecError) as err:
        generate(bad_pdf, "numpy")
    assert err.value.field == "pdf" and err.value.file == "/nonexistent/bad_pdf.yaml"
    zoo = _spec("zoo_out", [u1], [], [], list(base.outputs), [u1 + sp.zoo],
                Measure("lebesgue"), sp.S.One, base.support)
    with pytest.raises(SpecError):
        generate(zoo, "c")
    with pytest.raises(ValueError):
        generate(base, "fortran")


def test_step_function_derivatives_almost_everywhere():
    u, b = sp.symbols("u b", positive=True)
    jac = codegen.almost_everywhere(sp.diff(sp.Mod(3 * u, b) + sp.floor(u) * u, u))
    assert not jac.has(sp.Derivative)
    # d/du Mod(3u, b) = 3 and d/du (floor(u) u) = floor(u) almost everywhere
    assert sp.simplify(jac - (3 + sp.floor(u))) == 0


# ---------------------------------------------------------------------------
# inverse (T^-1 as declared by the spec)
# ---------------------------------------------------------------------------
ROUND_TRIP_ATOL = 1e-9


def test_numpy_inverse_round_trip_bundled(tmp_path):
    """inverse(sample(u)) = u (float64, |error| <= 1e-9) for every correct bundled spec."""
    correct = [s for s, sub in bundled() if sub == ""]
    with_inverse = [s for s in correct if s.inverse is not None]
    assert len(with_inverse) >= 10, "bundled specs with an inverse missing"
    worst = 0.0
    for spec in with_inverse:
        mod = _load_module(gen(spec, "numpy"), str(tmp_path / f"{spec.name}.py"))
        u, params = _points(spec)
        back = mod.inverse(mod.sample(u, params), params)
        assert np.all(np.isfinite(back)), f"{spec.name}: non-finite inverse"
        err = float(np.max(np.abs(back - u)))
        assert err <= ROUND_TRIP_ATOL, f"{spec.name}: round trip error {err:.3e}"
        worst = max(worst, err)
    print(f"worst numpy round-trip error over {len(with_inverse)} specs: {worst:.2e}")


def test_round_trip_detects_wrong_inverse(tmp_path):
    """The round-trip criterion can fail: atan instead of atan2 in cosine_hemisphere_t."""
    good = HAND[0]
    x, y, _ = good.outputs
    bad = Spec(**{**good.__dict__, "name": "bad_inverse_t",
                  "inverse": (good.inverse[0], sp.Mod(sp.atan(y / x) / (2 * sp.pi), 1))})
    mod = _load_module(gen(bad, "numpy"), str(tmp_path / "bad_inverse_t.py"))
    u, params = _points(bad)
    err = np.max(np.abs(mod.inverse(mod.sample(u, params), params) - u))
    assert err > 0.1


def test_inverse_declared_in_header_and_module():
    """<NAME>_HAS_INVERSE / HAS_INVERSE, the comment block, Mod/atan2/Piecewise printing."""
    cos_h, feats = gen(HAND[0], "c"), gen(HAND[2], "c")
    assert "#define COSINE_HEMISPHERE_T_HAS_INVERSE 1" in cos_h
    assert "static inline void cosine_hemisphere_t_inverse(const double *x, const double *params, double *u)" in cos_h
    assert "static inline void cosine_hemisphere_t_inverse_f(const float *x, const float *params, float *u)" in cos_h
    assert " *   u1 = x**2 + y**2" in cos_h and " *   u2 = Mod(atan2(y, x)/(2*pi), 1)" in cos_h
    float_part = cos_h[cos_h.index("/* ---- float"):]
    assert "isval_modf(" in float_part and "atan2f(" in float_part and "ISVAL_PI_F" in float_part
    ball = gen(HAND[4], "c")
    assert "? " in ball[ball.index("ball_t_inverse("):]   # Piecewise -> ternary
    assert "#define FEATURES_T_HAS_INVERSE 0" in feats and "_inverse" not in feats.split("*/", 1)[1]
    assert "HAS_INVERSE = True" in gen(HAND[0], "numpy")
    np_feats = gen(HAND[2], "numpy")
    assert "HAS_INVERSE = False" in np_feats and "def inverse" not in np_feats


def test_check_impl_verifies_generated_inverse(tmp_path):
    """check-impl on a tiny C file exporting the generated cosine_hemisphere functions
    (renamed on include, re-exported under the default ABI names): inverse VERIFIED."""
    import isval_sym
    inc = os.path.join(ROOT, "generated", "c")
    assert os.path.isfile(os.path.join(inc, "cosine_hemisphere.h"))
    src = tmp_path / "cosine_hemisphere_ref.c"
    src.write_text(textwrap.dedent("""\
        /* The generated reference header's functions are static inline; rename them on
         * include and export the check-impl ABI under the default names. */
        #define cosine_hemisphere_sample gen_cosine_hemisphere_sample
        #define cosine_hemisphere_pdf gen_cosine_hemisphere_pdf
        #define cosine_hemisphere_inverse gen_cosine_hemisphere_inverse
        #include "cosine_hemisphere.h"
        #undef cosine_hemisphere_sample
        #undef cosine_hemisphere_pdf
        #undef cosine_hemisphere_inverse

        void cosine_hemisphere_sample(const double *u, const double *params, double *x);
        double cosine_hemisphere_pdf(const double *x, const double *params);
        void cosine_hemisphere_inverse(const double *x, const double *params, double *u);

        void cosine_hemisphere_sample(const double *u, const double *params, double *x)
        { gen_cosine_hemisphere_sample(u, params, x); }
        /* the generated pdf is the declared formula z/pi everywhere: restrict it to the
         * support (z > 0), as a renderer's pdf must */
        double cosine_hemisphere_pdf(const double *x, const double *params)
        { return x[2] > 0.0 ? gen_cosine_hemisphere_pdf(x, params) : 0.0; }
        void cosine_hemisphere_inverse(const double *x, const double *params, double *u)
        { gen_cosine_hemisphere_inverse(x, params, u); }
        """))
    rep = isval_sym.check_impl(os.path.join(SPEC_DIR, "cosine_hemisphere.yaml"), c=str(src),
                               inverse="cosine_hemisphere_inverse", cflags=["-I", inc, *C_FLAGS],
                               points=2 ** 12)
    st = {c.check: c.status for c in rep.checks}
    assert rep.verdict == "VERIFIED", (rep.verdict, rep.error, st)
    assert st["inverse"] == "VERIFIED", st
    ev = next(c for c in rep.checks if c.check == "inverse").evidence
    assert ev["points"] == 2 ** 12


def test_generated_pdf_is_zero_off_the_support(tmp_path):
    """A renderer evaluates pdf(x) anywhere (MIS): off the support the reference says 0."""
    spec = load_spec(os.path.join(ROOT, "specs", "cosine_hemisphere.yaml"))
    mod = _load_module(generate(spec, "numpy")["numpy/cosine_hemisphere.py"], str(tmp_path / "ch.py"))
    x = np.array([[0.0, 0.6, 0.8], [0.0, 0.6, -0.8], [1.0, 0.0, 0.0]])
    assert np.allclose(mod.pdf(x, None), [0.8 / np.pi, 0.0, 0.0])
    disk = load_spec(os.path.join(ROOT, "specs", "uniform_disk_polar.yaml"))
    dmod = _load_module(generate(disk, "numpy")["numpy/uniform_disk_polar.py"], str(tmp_path / "d.py"))
    assert np.allclose(dmod.pdf(np.array([[0.1, 0.2], [0.9, 0.9]]), None), [1 / np.pi, 0.0])
