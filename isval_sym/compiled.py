"""The numeric face of a spec, compiled once: T, pdf, p_in, density weight, inverse, support test.

Every sympy -> evaluator translation of the package goes through ``lambdify_exprs``
(the one place that decides how symbols are named for numpy/scipy or mpmath), and
every numeric check reads a spec's functions from ``compiled(spec)``:

- ``T(u (N, n), P) -> x (N, m)``: the transform, float64;
- ``pdf(x (N, m), P) -> (N,)``: the claimed pdf (not masked by the support);
- ``input_pdf(u (N, n), P) -> (N,)`` or None when p_in = 1 (it may depend on params);
- ``density(x, P) -> (N,)`` the measure density w, or None (lebesgue, surface);
- ``inverse(x, P) -> u (N, n)`` or None without a declared inverse;
- ``where(x, P) -> (N,) bool``: finite and every ``where`` relation of the support holds.

``P`` is a (p,) param vector or (N, p) rows.  The support's own geometry (box bounds,
sphere, triangle) lives in ``domains``; ``domains.margin`` combines it with ``where``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable, Literal, Optional, Sequence

import numpy as np
import sympy as sp

from .model import Spec
from .dag import dag_atoms, dag_xreplace
from .names import safe_lambdify

Backend = Literal["numpy", "mpmath"]
_MODULES = {"numpy": ["scipy", "numpy"], "mpmath": "mpmath"}

ArrayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def lambdify_exprs(args: Sequence[sp.Symbol], exprs: Any, *, backend: Backend = "numpy",
                   cse: Optional[bool] = None) -> Callable[..., Any]:
    """``f(*values)`` evaluating ``exprs`` (one expression or a sequence) at ``args``:
    numpy + scipy.special (vectorised) or mpmath (scalar).  The only call of
    ``sympy.lambdify`` in the package, through ``names.safe_lambdify``: the evaluator
    sees the user's symbols only as positional names, never under their own.

    For numpy, rationals whose numerator or denominator lies beyond int64 become
    30-digit Floats first (numpy ufuncs refuse Python ints that large, e.g.
    ``sqrt(12841030332937052279121932632245663770770)``); the float64 value is the same,
    and mpmath keeps the exact rationals.  ``cse``: share common subexpressions (None:
    wherever that is safe, :func:`_cse_safe`)."""
    if backend == "numpy":
        exprs = _big_rationals_as_floats(exprs)
    if cse is None:
        cse = _cse_safe(exprs, backend)
    return safe_lambdify(tuple(args), exprs, modules=_MODULES[backend], cse=_shared_subtrees if cse else False)


def _shared_subtrees(exprs: Any) -> tuple[list, Any]:
    """``lambdify``'s ``cse``: every repeated subtree evaluated once (sympy's ``tree_cse``),
    without ``sympy.cse``'s extra search for common factors of different products and sums
    (``opt_cse``), which took most of the printing time and would regroup the arithmetic.
    The code then evaluates exactly the given tree, each shared node once."""
    from sympy.simplify.cse_main import numbered_symbols, tree_cse
    items = list(exprs) if isinstance(exprs, (list, tuple)) else [exprs]
    if not all(isinstance(e, sp.Basic) and not isinstance(e, sp.MatrixBase) for e in items):
        return sp.cse(exprs)
    replacements, reduced = tree_cse(items, numbered_symbols(cls=sp.Symbol), {}, "none", ())
    return replacements, (reduced if isinstance(exprs, (list, tuple)) else reduced[0])


def _cse_safe(exprs: Any, backend: Backend) -> bool:
    """Share common subexpressions (``lambdify(cse=True)``) unless that changes what is
    evaluated: numpy evaluates every Piecewise branch anyway, but mpmath's Piecewise is a
    lazy conditional, and hoisting a subexpression out of an unselected branch could raise
    there (a 1/0 guarded by the condition).  A let chain inlined into a Jacobian repeats its
    subexpressions thousands of times: CSE makes printing ~4x and evaluation ~100x faster."""
    if backend == "numpy":
        return True
    items = exprs if isinstance(exprs, (list, tuple)) else [exprs]
    return not any(isinstance(e, sp.Basic) and e.has(sp.Piecewise) for e in items)


_INT64 = 2 ** 63 - 1


def _big_rationals_as_floats(exprs: Any) -> Any:
    """``exprs`` (one expression or a sequence) with every Rational beyond int64 as a Float."""
    if isinstance(exprs, (list, tuple)):
        return type(exprs)(_big_rationals_as_floats(e) for e in exprs)
    if not isinstance(exprs, sp.Basic):
        return exprs
    big = {r: sp.Float(r, 30) for r in dag_atoms(exprs, sp.Rational)
           if abs(r.p) > _INT64 or abs(r.q) > _INT64}
    return dag_xreplace(exprs, big) if big else exprs


def vectorise(expr: sp.Basic, symbols: Sequence[sp.Symbol],
              dtype: type = float) -> Callable[[np.ndarray], np.ndarray]:
    """``expr`` as ``f(cols (N, k)) -> (N,)``, column j the value of ``symbols[j]``.

    Constants are broadcast; floating-point warnings (e.g. from unselected Piecewise
    branches, which numpy evaluates everywhere) are suppressed; a complex value with a
    nonzero imaginary part is nan.
    """
    fn = lambdify_exprs(symbols, expr)

    def call(cols: np.ndarray) -> np.ndarray:
        cols = np.asarray(cols, dtype=float)
        N = cols.shape[0]
        cols = cols.reshape(N, -1)
        with np.errstate(all="ignore"):
            out = fn(*[cols[:, j] for j in range(cols.shape[1])])
            out = np.asarray(out)
            if dtype is float and np.iscomplexobj(out):
                out = np.where(np.abs(out.imag) > 0, np.nan, out.real)
            out = np.broadcast_to(out.astype(dtype), (N,)).copy()
        return out

    return call


def lambdify_mp(expr: sp.Expr, symbols: Sequence[sp.Symbol]) -> Callable[..., Any]:
    """Scalar mpmath evaluator of ``expr``; sympy Floats are replaced by the exact
    decimal they print as (so ``0.1`` means 1/10 at any precision).  Common subexpressions
    are evaluated once (5-9x faster on the GGX/Beckmann ratios).

    Under a Piecewise, hoisting a subexpression out of an unselected branch may raise there
    (a 1/0 the condition guards), though it cannot change the value: a hoisted value that is
    not selected is not used.  So the shared form is tried first, and a point where it
    raises is evaluated again by the lazy, unshared form, which raises only if the selected
    branch does."""
    floats = {f: sp.Rational(str(f)) for f in dag_atoms(expr, sp.Float)}
    exact = dag_xreplace(expr, floats) if floats else expr
    if not dag_atoms(exact, sp.Piecewise):
        return lambdify_exprs(symbols, exact, backend="mpmath")
    shared = lambdify_exprs(symbols, exact, backend="mpmath", cse=True)
    lazy: list[Callable[..., Any]] = []   # printed at the first point that needs it (often none)

    def call(*values: Any) -> Any:
        try:
            return shared(*values)
        except (ArithmeticError, ValueError, TypeError):
            if not lazy:
                lazy.append(lambdify_exprs(symbols, exact, backend="mpmath", cse=False))
            return lazy[0](*values)
    return call


def param_cols(spec: Spec, params: np.ndarray, N: int) -> np.ndarray:
    """Params as (N, p) columns from a (p,) vector or an (N, p) array."""
    P = np.asarray(params, dtype=float)
    p = len(spec.params)
    if P.ndim <= 1:
        return np.broadcast_to(P.reshape(1, p), (N, p))
    return P.reshape(N, p)


@dataclass(frozen=True)
class CompiledSpec:
    """The compiled functions of one spec (module doc)."""

    spec: Spec
    T: ArrayFn
    pdf: ArrayFn
    input_pdf: Optional[ArrayFn]
    density: Optional[ArrayFn]
    inverse: Optional[ArrayFn]
    where: ArrayFn

    def on_outputs(self, expr: sp.Basic, dtype: type = float) -> ArrayFn:
        """Any expression in outputs and params as ``f(x (N, m), P) -> (N,)``."""
        return _on(self.spec, tuple(self.spec.outputs), self.spec.m, vectorise(expr, _xs(self.spec), dtype))


def _xs(spec: Spec) -> tuple[sp.Symbol, ...]:
    return tuple(spec.outputs) + spec.param_symbols


def _on(spec: Spec, first: tuple, width: int, f: Callable[[np.ndarray], np.ndarray]) -> ArrayFn:
    def call(a: np.ndarray, P: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float).reshape(-1, width)
        return f(np.hstack([a, param_cols(spec, P, len(a))]))
    return call


def _columns(spec: Spec, exprs: Sequence[sp.Basic], first: Sequence[sp.Symbol], width: int) -> ArrayFn:
    fns = [vectorise(e, tuple(first) + spec.param_symbols) for e in exprs]

    def call(a: np.ndarray, P: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float).reshape(-1, width)
        cols = np.hstack([a, param_cols(spec, P, len(a))])
        return np.column_stack([f(cols) for f in fns]) if fns else np.zeros((len(a), 0))
    return call


@functools.lru_cache(maxsize=64)
def compiled(spec: Spec) -> CompiledSpec:
    """``spec`` compiled (cached per spec; params are arguments of every function)."""
    xs = _xs(spec)
    rels = [vectorise(rel, xs, dtype=bool) for rel in spec.support.where]

    def where(x: np.ndarray, P: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, spec.m)
        cols = np.hstack([x, param_cols(spec, P, len(x))])
        ok = np.all(np.isfinite(x), axis=1)
        for fn in rels:
            ok &= fn(cols)
        return ok

    p_in = None
    if spec.input_pdf != 1:
        p_in = _on(spec, tuple(spec.inputs), spec.n,
                   vectorise(spec.input_pdf, tuple(spec.inputs) + spec.param_symbols))
    density = None
    if spec.measure.kind == "density" and spec.measure.density is not None:
        density = _on(spec, tuple(spec.outputs), spec.m, vectorise(spec.measure.density, xs))
    return CompiledSpec(
        spec=spec,
        T=_columns(spec, spec.transform, spec.inputs, spec.n),
        pdf=_on(spec, tuple(spec.outputs), spec.m, vectorise(spec.pdf, xs)),
        input_pdf=p_in,
        density=density,
        inverse=None if spec.inverse is None else _columns(spec, spec.inverse, spec.outputs, spec.m),
        where=where,
    )
