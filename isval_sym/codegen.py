"""Reference code generation (``isval gen``): a C99 header and a NumPy module per spec.

For a spec with inputs ``u`` (n), outputs ``x`` (m) and params ``p`` (P) the code
evaluates three things (four with an inverse), each straight from the symbolic spec:

- ``sample(u, p) = T(u)`` (lets become named locals),
- ``pdf(x, p)`` as declared,
- ``inverse(x, p) = T^-1(x)`` as declared, only when the spec has an ``inverse``
  (C: ``<NAME>_HAS_INVERSE`` is 1 or 0; NumPy: ``HAS_INVERSE``),
- ``jacobian(u, p) = derive(spec).abs_det``: ``|det J|`` (m == n) or
  ``sqrt(det(JᵀJ))`` (m > n), unsimplified.  Derivatives of step functions
  (``floor``, ``ceiling``, ``sign``, ``Heaviside``: 0; ``Mod(a, b)``:
  ``da - floor(a/b) db``; ``DiracDelta``: 0) are replaced by their values almost
  everywhere, i.e. the generated jacobian is valid off the jumps only; ``re(e)``
  and ``im(e)`` (which sympy's ``Abs`` inserts when it cannot tell ``e`` is real)
  become ``e`` and 0, as the code evaluates in real arithmetic.

Expressions are shared by both languages: common subexpressions (``sympy.cse``,
canonical order, temporaries ``t0, t1, ...`` skipping taken names) are computed
once; non-atomic bases of small integer/half-integer powers and arguments of
``sign``/``Heaviside`` are hoisted into temporaries so the C expansion ``b*b``
never repeats work.  Output is deterministic: no timestamps, absolute paths or
hash-order dependence; literals have 17 (double) / 9 (float) significant digits.

Each language is a row of ``TARGETS`` (printer per precision, template, reserved names,
literals); a local whose spec name is reserved in any target is renamed by
``names.mangle`` (``NULL`` -> ``NULL_``), the same in every language.

Layout under the output directory (``generated/``): ``c/<name>.h`` and
``numpy/<name>.py`` for a spec in a spec directory, ``c/broken/<name>.h`` and
``numpy/broken/<name>.py`` for a spec whose directory is named ``broken``
(``specs/broken/``): the generated tree mirrors the spec tree.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import os
import textwrap
import unicodedata
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import jinja2
import sympy as sp

from . import domains
from .cprint import LIBM, CPrinter, Unprintable, float_literal
from .dag import dag_has, dag_replace
from .derive import derive
from .errors import SpecError
from .model import Spec
from .names import C_RESERVED, PY_RESERVED, mangle
from .npprint import NumpyPrinter, py_float
from .safewrite import write_tree

POW_LIMIT = 8

# names the generated functions use themselves (arrays, locals, module globals, helpers)
_OWN_WORDS = frozenset("""u x params p out n_pts dtype numpy main NAME N_IN N_OUT N_PARAMS PARAMS
MEASURE SPEC_SHA256 HAS_INVERSE sample pdf jacobian inverse""".split())
#: file-scope macros of every generated header are ISVAL_* or <NAME>_<suffix>
_PREFIXES = ("isval_",)
_SUFFIXES = ("_N_IN", "_N_OUT", "_N_PARAMS", "_HAS_INVERSE")


def _c_literal(value: sp.Expr) -> str:
    v = float(value)
    if v == float("inf"):
        return "HUGE_VAL"
    if v == float("-inf"):
        return "(-HUGE_VAL)"
    return float_literal(v, "double")


def _py_literal(value: sp.Expr) -> str:
    v = float(value)
    if v in (float("inf"), float("-inf")):
        return "numpy.inf" if v > 0 else "-numpy.inf"
    return py_float(v)


@dataclass(frozen=True)
class Target:
    """One output language.  Adding a language is a printer, a template and a row here.

    ``printer(precision, names)`` prints expressions for one of ``precisions`` (the C
    printer's precisions are ``cprint.CTYPES``); ``template`` (``templates/``) renders the
    file from the functions printed per precision; ``index_fmt`` loads array element i;
    ``comment`` is the comment style (``"c"`` block comments, ``"py"`` ``#``); ``literal``
    prints a parameter bound; ``reserved`` are names a local must not take.
    """

    lang: str
    ext: str
    template: str
    precisions: tuple[str, ...]
    printer: Callable[[str, Mapping[sp.Symbol, str]], object]
    index_fmt: str
    comment: str
    literal: Callable[[sp.Expr], str]
    reserved: frozenset[str]


TARGETS: dict[str, Target] = {
    "c": Target("c", ".h", "c_header.h.j2", ("double", "float"),
                lambda prec, nm: CPrinter(prec, nm, POW_LIMIT), "{array}[{i}]", "c",
                _c_literal, C_RESERVED | _OWN_WORDS),
    "numpy": Target("numpy", ".py", "numpy_module.py.j2", ("float64",),
                    lambda prec, nm: NumpyPrinter(nm), "{array}[:, {i}]", "py",
                    _py_literal, PY_RESERVED | _OWN_WORDS),
}
LANGS = tuple(TARGETS)
#: every name a local of generated code must avoid: one name map serves every target
RESERVED = frozenset().union(*(t.reserved for t in TARGETS.values()))

_ALLOWED_FUNCS = frozenset(LIBM) | {"Min", "Max", "sign", "Heaviside", "Mod", "erfinv",
                                    "Piecewise"}
_ALLOWED_ATOMS = (sp.Symbol, sp.Integer, sp.Rational, sp.Float, sp.core.numbers.Pi,
                  sp.core.numbers.Exp1, sp.core.numbers.Infinity,
                  sp.core.numbers.NegativeInfinity, sp.logic.boolalg.BooleanAtom)
_ALLOWED_OPS = (sp.Add, sp.Mul, sp.Pow, sp.core.relational.Relational, sp.And, sp.Or,
                sp.Not, sp.Min, sp.Max, sp.functions.elementary.piecewise.ExprCondPair)


# ---------------------------------------------------------------------------
# expression preparation
# ---------------------------------------------------------------------------
def _ae_derivative(d: sp.Derivative) -> sp.Expr:
    """The a.e. value of a derivative of a step-like function, or ``d`` unchanged."""
    f = d.expr
    if len(d.variable_count) != 1 or d.variable_count[0][1] != 1:
        return d
    v = d.variable_count[0][0]
    if isinstance(f, (sp.floor, sp.ceiling, sp.sign, sp.Heaviside)):
        return sp.S.Zero
    if isinstance(f, sp.Mod):
        a, b = f.args
        return sp.diff(a, v) - sp.floor(a / b) * sp.diff(b, v)
    return d


def almost_everywhere(expr: sp.Expr) -> sp.Expr:
    """Replace ``DiracDelta`` and derivatives of step functions by their a.e. values."""
    expr = dag_replace(expr, lambda e: isinstance(e, sp.DiracDelta), lambda e: sp.S.Zero)
    expr = dag_replace(expr, lambda e: isinstance(e, sp.Derivative), _ae_derivative)
    # the chain rule leaves Subs(d/dxi f(xi), xi, g): substitute once the derivative is gone
    return dag_replace(expr, lambda e: isinstance(e, sp.Subs) and not dag_has(e.expr, sp.Derivative),
                       lambda e: e.doit())


def real_form(expr: sp.Expr) -> sp.Expr:
    """``re(e) -> e``, ``im(e) -> 0``, ``conjugate(e) -> e``: the generated code evaluates
    in real arithmetic (sympy inserts these when it cannot tell e.g. erfinv is real)."""
    expr = dag_replace(expr, lambda e: isinstance(e, (sp.re, sp.conjugate)), lambda e: e.args[0])
    return dag_replace(expr, lambda e: isinstance(e, sp.im), lambda e: sp.S.Zero)


def unsupported(expr: sp.Basic) -> str | None:
    """Describe the first node code generation cannot express, or None."""
    for node in sp.preorder_traversal(expr):
        if isinstance(node, _ALLOWED_ATOMS) or isinstance(node, _ALLOWED_OPS):
            continue
        if isinstance(node, sp.Function) and type(node).__name__ in _ALLOWED_FUNCS:
            continue
        if isinstance(node, sp.Piecewise):
            continue
        if isinstance(node, sp.Derivative):
            return f"unevaluated derivative {node} (not differentiable in closed form)"
        if node.has(sp.zoo) or node == sp.nan:
            return f"{node} (undefined value, e.g. a division by zero)"
        return f"{type(node).__name__} in {node}"
    return None


def _check(spec: Spec, field: str, exprs: Iterable[sp.Basic]) -> None:
    for e in exprs:
        why = unsupported(e)
        if why is not None:
            raise SpecError(spec.path, field, f"cannot generate C/NumPy code: {why} is not supported")


@dataclass(frozen=True)
class Block:
    """Straight-line code: ``stmts`` (symbol, expr) in order, then the ``results``."""

    stmts: tuple[tuple[sp.Symbol, sp.Expr], ...]
    lets: frozenset[sp.Symbol]
    results: tuple[sp.Expr, ...]


def _temp_names(taken: set[str]) -> Iterable[sp.Symbol]:
    for i in itertools.count():
        if f"t{i}" not in taken:
            yield sp.Symbol(f"t{i}", real=True)


def _hoist(stmts: list[tuple[sp.Symbol, sp.Expr]], results: list[sp.Expr],
           temps: Iterable[sp.Symbol]) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """Give non-atomic bases of small powers and sign/Heaviside arguments their own temporary."""
    seen: dict[sp.Expr, sp.Symbol] = {}
    out: list[tuple[sp.Symbol, sp.Expr]] = []

    def wants(e: sp.Basic) -> bool:
        if isinstance(e, sp.Pow) and not e.base.is_Atom and e.exp.is_Rational:
            k = abs(e.exp * 2)
            return k.is_Integer and 4 <= k <= 2 * POW_LIMIT
        return isinstance(e, (sp.sign, sp.Heaviside)) and not e.args[0].is_Atom

    def target(e: sp.Basic) -> sp.Expr:
        return e.base if isinstance(e, sp.Pow) else e.args[0]

    def rewrite(expr: sp.Expr) -> sp.Expr:
        while True:
            hits = [e for e in sp.preorder_traversal(expr) if wants(e)]
            if not hits:
                return expr
            sub = rewrite(target(hits[0]))  # innermost first, recursively
            name = seen.get(sub)
            if name is None:
                name = next(temps)
                seen[sub] = name
                out.append((name, sub))
            expr = expr.xreplace({target(hits[0]): name})

    for sym, e in stmts:
        e2 = rewrite(e)
        out.append((sym, e2))
    new_results = [rewrite(r) for r in results]
    return out, new_results


def block(exprs: Sequence[sp.Expr], taken: set[str],
          lets: Sequence[tuple[sp.Symbol, sp.Expr]] = ()) -> Block:
    """CSE ``exprs`` (and ``lets``, kept as named locals), ordered by dependency."""
    let_syms = [s for s, _ in lets]
    temps = iter(_temp_names(taken))
    repl, reduced = sp.cse(list(e for _, e in lets) + list(exprs), symbols=temps,
                           optimizations=None, order="canonical")
    let_exprs = reduced[:len(lets)]
    results = reduced[len(lets):]
    defs: dict[sp.Symbol, sp.Expr] = dict(repl)
    defs.update(zip(let_syms, let_exprs))
    order = {s: i for i, s in enumerate([s for s, _ in repl] + let_syms)}
    emitted: list[tuple[sp.Symbol, sp.Expr]] = []
    done: set[sp.Symbol] = set()

    def emit(sym: sp.Symbol) -> None:
        if sym in done:
            return
        done.add(sym)
        for dep in sorted((d for d in defs[sym].free_symbols if d in defs), key=order.__getitem__):
            emit(dep)
        emitted.append((sym, defs[sym]))

    needed: set[sp.Symbol] = set()
    stack = [s for r in results for s in r.free_symbols if s in defs]
    while stack:
        s = stack.pop()
        if s not in needed:
            needed.add(s)
            stack.extend(d for d in defs[s].free_symbols if d in defs)
    for s in let_syms:  # lets in declaration order, each after what it needs
        if s in needed:
            emit(s)
    for r in results:
        for s in sorted((d for d in r.free_symbols if d in defs), key=order.__getitem__):
            emit(s)
    stmts, results = _hoist(emitted, list(results), temps)
    # renumber temporaries in emission order (t0, t1, ... top to bottom)
    fresh = iter(_temp_names(taken))
    rename = {s: next(fresh) for s, _ in stmts if s not in set(let_syms)}
    stmts = [(rename.get(s, s), e.xreplace(rename)) for s, e in stmts]
    results = [r.xreplace(rename) for r in results]
    return Block(tuple(stmts), frozenset(let_syms), tuple(results))


def local_names(spec: Spec) -> dict[sp.Symbol, str]:
    """A valid, collision-free C and Python identifier for every spec symbol: its own name,
    or ``names.mangle`` of it when that is reserved, starts with ``_`` or ``isval_``, ends
    like a generated macro, or is another symbol's name."""
    syms = list(spec.inputs) + list(spec.param_symbols) + [s for s, _ in spec.lets] \
        + list(spec.outputs)
    out: dict[sp.Symbol, str] = {}
    used = {s.name for s in syms}
    for s in syms:
        n = mangle(s.name, RESERVED, used - {s.name} | set(out.values()), _PREFIXES, _SUFFIXES)
        out[s] = n
        used.add(n)
    return out


# ---------------------------------------------------------------------------
# rendering
# ---------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("isval_sym", "templates"),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)


def printable(text: str, newlines: bool = True) -> str:
    """``text`` with every character that could upset a compiler, an interpreter or a
    terminal escaped as ``\\xNN``/``\\uNNNN``/``\\UNNNNNNNN``: controls (NUL included), lone
    surrogates, format characters (bidi overrides), line/paragraph separators, private-use
    and unassigned code points; newlines are kept only if ``newlines``."""
    out = []
    for ch in text:
        if ch == "\n" and newlines or unicodedata.category(ch)[0] != "C" \
                and unicodedata.category(ch) not in ("Zl", "Zp"):
            out.append(ch)
            continue
        o = ord(ch)
        out.append(f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}")
    return "".join(out)


def _comment_safe(text: str, lang: str, width: int = 86, indent: str = "") -> list[str]:
    """Split free text into comment lines (wrapped at ``width``, continuation lines
    indented by ``indent``) that are printable (:func:`printable`) and cannot end the
    comment or form trigraphs."""
    lines = []
    text = str(text).replace("\r\n", "\n").replace("\r", "\n").replace("\t", " ")
    for para in printable(text).split("\n"):
        wrapped = textwrap.wrap(para.rstrip(), width, subsequent_indent=indent,
                                break_long_words=False, break_on_hyphens=False)
        lines += wrapped or [""]
    out = []
    for line in lines:
        if lang == "c":
            line = line.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
            line = line.rstrip("\\")
        out.append(line)
    return out


_COMMENT_LEAD = {"c": " * ", "py": "# "}


def _wrapped(lang: str, head: str, text: str, tail: str = "") -> str:
    """Comment lines (no final newline) holding all of ``head + text + tail``: wrapped,
    never cut; continuation lines are indented under ``head`` by four more spaces."""
    lines = _comment_safe(text + tail, lang, indent="    ")
    pad = " " * len(head)
    lead = _COMMENT_LEAD[lang]
    return "\n".join((lead + (head if i == 0 else pad) + line).rstrip() for i, line in enumerate(lines))


def _measure_text(spec: Spec) -> str:
    if spec.measure.kind == "density":
        return f"density {sp.sstr(spec.measure.density)} (times volume in the outputs)"
    return {"lebesgue": "lebesgue (volume)",
            "surface": "surface (n-dimensional area of the image, Gram determinant)"}[
        spec.measure.kind]


def _support_text(spec: Spec) -> list[str]:
    return [domains.of(spec).describe(spec)] + [f"where {sp.sstr(w)}" for w in spec.support.where]


def _describe(spec: Spec) -> dict[str, object]:
    """Human-readable facts for the comment block (shared by both languages)."""
    params = [f"{p.name} in [{sp.sstr(p.lo)}, {sp.sstr(p.hi)}]" for p in spec.params]
    formulas = [f"{s} = {sp.sstr(e)}" for s, e in spec.lets]
    formulas += [f"{x} = {sp.sstr(e)}" for x, e in zip(spec.outputs, spec.transform_raw)]
    kind = "|det J|" if spec.m == spec.n else "sqrt(det(J^T J))"
    return {
        "name": spec.name, "file": printable(os.path.basename(spec.path), newlines=False), "sha256": spec.source_sha256,
        "n": spec.n, "m": spec.m, "P": len(spec.params),
        "inputs": ", ".join(s.name for s in spec.inputs),
        "outputs": ", ".join(s.name for s in spec.outputs),
        "input_pdf": sp.sstr(spec.input_pdf),
        "params": params, "measure": _measure_text(spec), "support": _support_text(spec),
        "sample": formulas, "pdf": sp.sstr(spec.pdf), "jacobian_kind": kind,
        "inverse": [f"{u} = {sp.sstr(e)}" for u, e in zip(spec.inputs, spec.inverse or ())],
        "description": spec.description,
    }


@dataclass(frozen=True)
class _Prepared:
    sample: Block
    pdf: Block
    jacobian: Block
    names: dict[sp.Symbol, str]
    inverse: Block | None = None


def support_pdf(spec: Spec) -> sp.Expr:
    """The pdf as a renderer must evaluate it at any x: the spec's pdf where the support test
    ``domains.support_condition`` holds (a manifold domain's x is taken to lie on it), 0 elsewhere."""
    cond = domains.support_condition(spec)
    if cond is sp.true:
        return spec.pdf
    return sp.Piecewise((spec.pdf, cond), (0, True))


def prepare(spec: Spec) -> _Prepared:
    """Check and CSE the functions of ``spec`` (sample, pdf, jacobian and, if declared,
    inverse); raises SpecError on what cannot print."""
    _check(spec, "let", (e for _, e in spec.lets))
    _check(spec, "output", spec.transform_raw)
    _check(spec, "pdf", [spec.pdf])
    if spec.inverse is not None:
        _check(spec, "inverse", spec.inverse)
    jac = real_form(almost_everywhere(derive(spec).abs_det))
    why = unsupported(jac)
    if why is not None:
        raise SpecError(spec.path, "output",
                        f"cannot generate the jacobian |det J|: {why} is not supported")
    names = local_names(spec)
    taken = set(names.values()) | set(RESERVED)
    return _Prepared(
        sample=block(spec.transform_raw, taken, spec.lets),
        pdf=block([support_pdf(spec)], taken),
        jacobian=block([jac], taken),
        names=names,
        inverse=block(list(spec.inverse), taken) if spec.inverse is not None else None,
    )


def _is_condition(e: sp.Basic) -> bool:
    """A truth value (relation, And/Or/Not, true/false), not a number: a Symbol is a
    sympy Boolean too, so ``isinstance(e, Boolean)`` alone would type a plain alias as int."""
    return isinstance(e, sp.logic.boolalg.Boolean) and not isinstance(e, sp.Expr)


def _function(blk: Block, names: dict[sp.Symbol, str], printer_for, arrays: dict[str, Sequence[sp.Symbol]],
              field: str, spec: Spec, index_fmt: str) -> dict[str, object]:
    """Template data for one function: array loads, statements, results, unused arrays."""
    all_names = dict(names)
    for s, _ in blk.stmts:
        all_names.setdefault(s, s.name)
    printer = printer_for(all_names)
    used: set[sp.Symbol] = set()
    for _, e in blk.stmts:
        used |= e.free_symbols
    for r in blk.results:
        used |= r.free_symbols
    loads, unused = [], []
    for array, syms in arrays.items():
        these = [(names[s], index_fmt.format(array=array, i=i)) for i, s in enumerate(syms) if s in used]
        loads += these
        if not these:
            unused.append(array)
    try:
        stmts = [(all_names[s], printer.doprint(e), s in blk.lets,
                  _is_condition(e)) for s, e in blk.stmts]
        results = [printer.doprint(r) for r in blk.results]
    except Unprintable as exc:
        raise SpecError(spec.path, field, f"cannot generate code: {exc}") from None
    return {"loads": loads, "stmts": stmts, "results": results, "unused": unused,
            "helpers": sorted(printer.helpers_used)}


def _functions(spec: Spec, prep: _Prepared, printer_for, index_fmt: str) -> dict[str, dict]:
    out = {}
    inputs = {"u": spec.inputs, "params": spec.param_symbols}
    out["sample"] = _function(prep.sample, prep.names, printer_for, inputs, "output", spec, index_fmt)
    out["pdf"] = _function(prep.pdf, prep.names, printer_for,
                           {"x": spec.outputs, "params": spec.param_symbols}, "pdf", spec, index_fmt)
    out["jacobian"] = _function(prep.jacobian, prep.names, printer_for, inputs, "output", spec,
                                index_fmt)
    if prep.inverse is not None:
        out["inverse"] = _function(prep.inverse, prep.names, printer_for,
                                   {"x": spec.outputs, "params": spec.param_symbols}, "inverse",
                                   spec, index_fmt)
    return out


def render(spec: Spec, prep: _Prepared, lang: str) -> str:
    """The text of ``spec`` in ``lang`` (a row of ``TARGETS``): the functions printed once
    per precision of the target, then its template."""
    target = TARGETS[lang]
    fns = {prec: _functions(spec, prep, functools.partial(target.printer, prec), target.index_fmt)
           for prec in target.precisions}
    helpers = sorted({h for f in fns.values() for g in f.values() for h in g["helpers"]})
    ctx = _describe(spec)
    ctx.update(
        comment=lambda text: _comment_safe(text, target.comment),
        wrapped=functools.partial(_wrapped, target.comment),
        NAME=spec.name.upper(), fns=fns, helpers=helpers, has_inverse=prep.inverse is not None,
        measure_kind=spec.measure.kind,
        param_rows=[(p.name, target.literal(p.lo), target.literal(p.hi)) for p in spec.params],
    )
    return _env().get_template(target.template).render(**ctx)


def render_c(spec: Spec, prep: _Prepared) -> str:
    """The C99 header text for ``spec``."""
    return render(spec, prep, "c")


def render_numpy(spec: Spec, prep: _Prepared) -> str:
    """The NumPy module text for ``spec``."""
    return render(spec, prep, "numpy")


def generate(spec: Spec, lang: str) -> dict[str, str]:
    """``{relative_path: text}`` for one spec: ``c/<name>.h`` or ``numpy/<name>.py``."""
    if lang not in TARGETS:
        raise ValueError(f"unknown language {lang!r} (expected one of {', '.join(LANGS)})")
    return {f"{lang}/{spec.name}{TARGETS[lang].ext}": render(spec, prepare(spec), lang)}


# ---------------------------------------------------------------------------
# the generated tree
# ---------------------------------------------------------------------------
def spec_files(spec_paths: Sequence[str]) -> list[tuple[str, str]]:
    """``(spec_file, subdir)`` for every spec named by ``spec_paths`` (``spec.find_specs``).

    ``subdir`` mirrors the spec's directory below a directory argument
    (``specs/broken/x.yaml`` from ``specs`` -> ``broken``); for a file argument it
    is ``broken`` when the file's directory is named ``broken``, else empty.
    """
    from .spec import find_specs

    out: list[tuple[str, str]] = []
    for p in spec_paths:
        for f in find_specs(p):
            if os.path.isdir(p):
                sub = os.path.relpath(os.path.dirname(f), p).replace(os.sep, "/")
                sub = "" if sub == "." else sub
            else:
                sub = "broken" if os.path.basename(os.path.dirname(os.path.abspath(f))) == "broken" else ""
            out.append((f, sub))
    return out


GEN_TIMEOUT_S = 60.0
"""Budget of loading plus printing one spec in ``isval gen`` (``--timeout``), seconds."""


def _render_all(langs: Sequence[str]) -> Callable[[Spec], tuple[str, dict[str, str]]]:
    def job(spec: Spec) -> Any:
        from .mixture import Mixture
        if isinstance(spec, Mixture):   # the whole sampler and one file per branch
            from .mixture_codegen import render_mixture
            return render_mixture(spec, langs, prepare, render)
        prep = prepare(spec)
        return spec.name, {lang: render(spec, prep, lang) for lang in langs}
    return job


def expected_tree(spec_paths: Sequence[str], langs: Sequence[str] = LANGS,
                  timeout: float = GEN_TIMEOUT_S) -> dict[str, str]:
    """``{relative_path: text}`` of everything the specs generate (layout: module doc).

    Each spec is loaded and printed in a child limited to ``timeout`` seconds
    (``loading.run_on_spec``), so a spec whose code is too costly to print is a one-line
    error naming the limit, never a hang."""
    from .loading import run_on_spec

    for lang in langs:
        if lang not in TARGETS:
            raise ValueError(f"unknown language {lang!r}")
    tree: dict[str, str] = {}
    owner: dict[str, str] = {}
    for path, sub in spec_files(spec_paths):
        got = run_on_spec(path, _render_all(tuple(langs)), timeout, "loading and code generation (--timeout)")
        for name, texts in (got if isinstance(got, list) else [got]):   # a multi-lobe spec gives several
            for lang in langs:
                rel = "/".join(x for x in (lang, sub, name + TARGETS[lang].ext) if x)
                if rel in owner:
                    raise SpecError(path, "name", f"{name!r} is also the name of {owner[rel]}; "
                                                  "generated file names would collide")
                owner[rel] = path
                tree[rel] = texts[lang]
    return tree


def write_generated(spec_paths: list[str], outdir: str,
                    langs: Sequence[str] = LANGS, timeout: float = GEN_TIMEOUT_S) -> list[str]:
    """Write the generated files under ``outdir`` (every file rendered first, then each
    written by ``safewrite``: temp file and rename, links refused); returns the paths, sorted."""
    tree = expected_tree(spec_paths, langs, timeout)
    return write_tree(outdir, {rel: text.encode("utf-8") for rel, text in tree.items()}, "-o")


def _sha(text: bytes) -> str:
    return hashlib.sha256(text).hexdigest()


def check_generated(spec_paths: list[str], outdir: str,
                    langs: Sequence[str] = LANGS, timeout: float = GEN_TIMEOUT_S) -> list[str]:
    """Paths under ``outdir`` that are stale, missing or extra (empty: in sync).

    Extra files (a ``.h``/``.py`` that no spec generates) are reported in the output
    directory of every spec directory whose specs are all among ``spec_paths`` (so
    checking one spec of a directory does not flag its siblings).
    """
    if os.path.lexists(outdir) and not os.path.isdir(outdir):
        raise SpecError(outdir, "-o", "exists and is not a directory")
    tree = expected_tree(spec_paths, langs, timeout)
    bad = []
    for rel, text in sorted(tree.items()):
        path = os.path.join(outdir, *rel.split("/"))
        if not os.path.isfile(path):
            bad.append(path)
            continue
        with open(path, "rb") as fh:
            if _sha(fh.read()) != _sha(text.encode("utf-8")):
                bad.append(path)
    given = spec_files(spec_paths)
    chosen = {os.path.abspath(f) for f, _ in given}
    covered = set()
    for f, sub in given:
        d = os.path.dirname(os.path.abspath(f))
        siblings = {os.path.join(d, x) for x in os.listdir(d) if x.endswith((".yaml", ".yml"))}
        if siblings <= chosen:
            covered.add(sub)
    for lang in langs:
        for sub in sorted(covered):
            d = os.path.join(outdir, lang, *([sub] if sub else []))
            if not os.path.isdir(d):
                continue
            for f in sorted(os.listdir(d)):
                rel = "/".join(x for x in (lang, sub, f) if x)
                if f.endswith(TARGETS[lang].ext) and os.path.isfile(os.path.join(d, f)) and rel not in tree:
                    bad.append(os.path.join(d, f))
    return sorted(bad)
