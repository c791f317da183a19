"""Load and validate a YAML sampler spec into a :class:`~isval_sym.model.Spec`.

The format is documented in ``docs/spec-format.md``.  YAML is read with a strict
``SafeLoader`` (anchors/aliases and merge keys refused, so no alias bombs; a key
repeated in any map is an error; numbers are kept as the text written, so the
expression parser bounds them and reads decimals exactly).  Only regular files
are read (a FIFO or device named ``x.yaml`` is refused without blocking).  Unknown keys,
undefined names, dimension mismatches and malformed expressions raise
:class:`SpecError` naming the file and the field.  Expressions go through
:mod:`isval_sym.exprparse`; nothing is evaluated.
"""
from __future__ import annotations

import hashlib
import os
import stat
from collections import OrderedDict
from typing import TYPE_CHECKING, Any, Mapping, Optional

import sympy as sp

from . import strict_yaml
from .errors import SpecError
from .exprparse import check_name, parse_expression
from . import domains
from .model import Expect, Measure, Param, Spec, Stage, Support
from .results import Status

if TYPE_CHECKING:
    from .mixture import Mixture

MAX_FILE_BYTES = 256 * 1024
MAX_DIM = 8

TOP_KEYS = ("name", "description", "inputs", "input_pdf", "params", "let", "output",
            "measure", "pdf", "support", "inverse", "stages", "expect")
REQUIRED = ("name", "description", "inputs", "output", "measure", "pdf", "support")
SUPPORT_KEYS = ("domain", "box", "where", "vertices")
EXPECT_KEYS = ("verdict", "check", "diagnosis", "ratio")
STAGE_KEYS = ("coords", "domain", "box", "pdf")
STAGE_DOMAINS = ("box", "sphere")
VERDICTS = (Status.PROVED, Status.VERIFIED, Status.FAILED)
CHECKS = ("identity", "sign", "normalisation", "coverage", "inverse", "weights", "mixture-pdf")


def find_specs(path: str) -> list[str]:
    """The spec files named by ``path``: the file itself, or every *.yaml/*.yml below a directory.

    Directory order is deterministic: each folder's files sorted by name, then its subfolders.
    """
    if os.path.isdir(path):
        found = []
        for root, dirs, files in os.walk(path):  # top-down: a folder's own specs before its subfolders'
            dirs.sort()
            found += [os.path.join(root, f) for f in sorted(files) if f.endswith((".yaml", ".yml"))]
        return found
    if not os.path.exists(path):
        raise SpecError(path, "path", "no such file or directory")
    return [path]


def _read_regular(path: str) -> bytes:
    """The first MAX_FILE_BYTES + 1 bytes of ``path``, which must be a regular file.

    Opened with O_NONBLOCK, so a FIFO (or a device) is refused at once instead of blocking.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise SpecError(path, "file", err.strerror or str(err)) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a directory" if stat.S_ISDIR(mode)
                    else "a socket" if stat.S_ISSOCK(mode) else "a device")
            raise SpecError(path, "file", f"not a regular file ({kind})")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise SpecError(path, "file", err.strerror or str(err)) from None
    finally:
        os.close(fd)


def load_spec(path: str) -> "Spec | Mixture":
    """Read, parse and validate the spec at ``path``."""
    data = _read_regular(path)
    if len(data) > MAX_FILE_BYTES:
        raise SpecError(path, "file", f"larger than {MAX_FILE_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(path, "file", "not UTF-8 text") from None
    try:
        return load_spec_text(text, path, hashlib.sha256(data).hexdigest())
    except SpecError:
        raise
    except Exception as err:  # noqa: BLE001 - a loader fault on odd input is still one line, exit 2
        raise SpecError(path, "spec", f"could not be loaded ({type(err).__name__}: {err})") from None


_StrictLoader = strict_yaml.NumberTextLoader   # repeated and merge keys refused, numbers kept as text


def _read_yaml(text: str, path: str) -> Any:
    return strict_yaml.load(text, path, _StrictLoader)


def _range_hint(value: Any) -> str:
    """Explain a malformed ``[lo, hi]`` (YAML splits unquoted ``Min(a, b)`` at the comma)."""
    if isinstance(value, list):
        return (f"expected a range [lo, hi], found {len(value)} items; quote bounds that contain "
                "commas, e.g. ['Min(0, a)', 'Max(1, a)']")
    return "expected a range [lo, hi]"


class _Loader:
    """Validates one parsed YAML document, field by field, into a Spec."""

    def __init__(self, doc: Mapping[str, Any], path: str, sha: str) -> None:
        self.doc = doc
        self.path = path
        self.sha = sha
        self.taken: dict[str, str] = {}   # symbol name -> the field that declared it

    def fail(self, field: str, msg: str) -> SpecError:
        return SpecError(self.path, field, msg)

    def declare(self, name: Any, field: str, sym: sp.Symbol | None = None, **assume: bool) -> sp.Symbol:
        name = check_name(name, self.path, field)
        if name in self.taken:
            raise self.fail(field, f"name {name!r} is already declared in {self.taken[name]}")
        self.taken[name] = field
        return sym if sym is not None else sp.Symbol(name, **assume)

    def expr(self, text: Any, names: Mapping[str, sp.Basic], field: str, condition: bool = False) -> sp.Basic:
        return parse_expression(text, names, file=self.path, field=field, condition=condition)

    def constant(self, text: Any, field: str, allow_inf: bool = False, names: Mapping[str, sp.Basic] = {}) -> sp.Expr:
        value = parse_expression(text, names, file=self.path, field=field, allow_inf=allow_inf)
        if not value.free_symbols:
            if value.is_real is not True and not (allow_inf and value in (sp.oo, -sp.oo)):
                raise self.fail(field, f"{sp.sstr(value)} is not a finite real number")
        return value

    def mapping_list(self, field: str) -> list[tuple[str, Any]]:
        """``- name: expr`` entries of an ordered list field."""
        items = self.doc.get(field)
        if not isinstance(items, list) or not items:
            raise self.fail(field, "expected a non-empty list of '- name: expression' entries")
        out = []
        for k, item in enumerate(items):
            if not isinstance(item, dict) or len(item) != 1:
                raise self.fail(f"{field}[{k}]", "expected one 'name: expression' entry")
            ((name, value),) = item.items()
            out.append((name, value))
        return out

    def load(self) -> Spec:
        doc = self.doc
        unknown = sorted(set(map(str, doc)) - set(TOP_KEYS))
        if unknown:
            raise self.fail(unknown[0], f"unknown key (allowed: {', '.join(TOP_KEYS)})")
        for key in REQUIRED:
            if key not in doc:
                raise self.fail(key, "required key is missing")
        name = check_name(doc["name"], self.path, "name")
        description = doc["description"]
        if not isinstance(description, str):
            raise self.fail("description", "expected text")

        inputs_raw = doc["inputs"]
        if not isinstance(inputs_raw, list) or not inputs_raw:
            raise self.fail("inputs", "expected a non-empty list of names")
        if len(inputs_raw) > MAX_DIM:
            raise self.fail("inputs", f"at most {MAX_DIM} inputs")
        inputs = tuple(self.declare(u, f"inputs[{k}]", positive=True) for k, u in enumerate(inputs_raw))
        names: dict[str, sp.Basic] = {str(u): u for u in inputs}

        params = self.params()
        names.update({p.name: p.symbol for p in params})
        base = dict(names)
        input_pdf = sp.Integer(1)
        if "input_pdf" in doc:
            input_pdf = self.expr(doc["input_pdf"], base, "input_pdf")

        lets: list[tuple[sp.Symbol, sp.Expr]] = []
        let_values: dict[sp.Symbol, sp.Expr] = {}
        if "let" in doc:
            for k, (lname, text) in enumerate(self.mapping_list("let")):
                field = f"let.{lname}" if isinstance(lname, str) else f"let[{k}]"
                value = self.expr(text, names, field)
                sym = self.declare(lname, field, real=True)
                lets.append((sym, value))
                let_values[sym] = value.xreplace(let_values)
                names[str(sym)] = sym

        outs = self.mapping_list("output")
        if len(outs) > MAX_DIM:
            raise self.fail("output", f"at most {MAX_DIM} output coordinates")
        raw, outputs = [], []
        for k, (oname, text) in enumerate(outs):
            field = f"output.{oname}" if isinstance(oname, str) else f"output[{k}]"
            raw.append(self.expr(text, names, field))
            outputs.append(self.declare(oname, field, real=True))
        transform = tuple(e.xreplace(let_values) for e in raw)
        n, m = len(inputs), len(outputs)

        out_names = {str(o): o for o in outputs} | {p.name: p.symbol for p in params}
        measure = self.measure(out_names, n, m)
        pdf = self.output_expr(doc["pdf"], out_names, "pdf")
        support = self.support(out_names, outputs, m, measure, n)
        inverse = self.inverse(inputs, out_names) if "inverse" in doc else None
        stages, stage_output = self.stages(inputs, params, lets, raw) if "stages" in doc else ((), ())
        expect = self.expect() if "expect" in doc else None
        return Spec(path=self.path, source_sha256=self.sha, name=name, description=description.strip(),
                    inputs=inputs, input_pdf=input_pdf, params=params, lets=tuple(lets),
                    outputs=tuple(outputs), transform_raw=tuple(raw), transform=transform,
                    measure=measure, pdf=pdf, support=support, inverse=inverse, expect=expect,
                    stages=stages, stage_output=stage_output)

    def params(self) -> tuple[Param, ...]:
        raw = self.doc.get("params") or {}
        if not isinstance(raw, dict):
            raise self.fail("params", "expected a map of name: [lo, hi]")
        if len(raw) > MAX_DIM:
            raise self.fail("params", f"at most {MAX_DIM} params")
        out = []
        for pname, rng in raw.items():
            field = f"params.{pname}"
            if not isinstance(rng, list) or len(rng) != 2:
                raise self.fail(field, _range_hint(rng))
            lo, hi = (self.constant(v, field) for v in rng)
            if lo.free_symbols or hi.free_symbols:
                raise self.fail(field, "range bounds must be constants")
            if not bool(lo < hi):
                raise self.fail(field, f"empty range: lo={lo} is not below hi={hi}")
            assume = {"positive": True} if lo > 0 else ({"nonnegative": True} if lo >= 0 else
                                                       ({"negative": True} if hi < 0 else {}))
            sym = self.declare(pname, field, real=True, **assume)
            out.append(Param(name=str(sym), symbol=sym, lo=lo, hi=hi))
        return tuple(out)

    def output_expr(self, text: Any, out_names: Mapping[str, sp.Basic], field: str,
                    condition: bool = False) -> sp.Basic:
        """An expression allowed to use outputs and params only (not inputs or lets)."""
        try:
            return self.expr(text, out_names, field, condition)
        except SpecError as err:
            bad = err.message.startswith("unknown name ")
            name = err.message[len("unknown name "):].strip("'") if bad else ""
            if bad and name in self.taken and name not in out_names:
                raise self.fail(field, f"uses {name!r} ({self.taken[name].split('[')[0].split('.')[0]}); "
                                "it must be written in the output coordinates and params only") from None
            raise

    def measure(self, out_names: Mapping[str, sp.Basic], n: int, m: int) -> Measure:
        raw = self.doc["measure"]
        if raw in ("lebesgue", "surface"):
            kind = raw
            density = None
        elif isinstance(raw, dict) and set(raw) == {"density"}:
            kind = "density"
            density = self.output_expr(raw["density"], out_names, "measure.density")
        else:
            raise self.fail("measure", "expected 'lebesgue', 'surface' or {density: expression}")
        if kind in ("lebesgue", "density") and m != n:
            raise self.fail("output", f"{m} output coordinates for {n} inputs: measure {kind} needs m == n")
        if kind == "surface" and m <= n:
            raise self.fail("output", f"{m} output coordinates for {n} inputs: measure surface needs m > n")
        return Measure(kind=kind, density=density)

    def support(self, out_names: Mapping[str, sp.Basic], outputs: list[sp.Symbol], m: int,
                measure: Measure, n: int) -> Support:
        raw = self.doc["support"]
        if not isinstance(raw, dict):
            raise self.fail("support", "expected a map with 'domain' and optional 'box', 'vertices', 'where'")
        unknown = sorted(set(map(str, raw)) - set(SUPPORT_KEYS))
        if unknown:
            raise self.fail(f"support.{unknown[0]}", f"unknown key (allowed: {', '.join(SUPPORT_KEYS)})")
        domain = raw.get("domain")
        dom = domains.get(domain)
        if dom is None:
            raise self.fail("support.domain", "expected " + ", ".join(f"'{d}'" for d in domains.names()[:-1])
                            + f" or '{domains.names()[-1]}'")
        box: list[tuple[sp.Symbol, sp.Expr, sp.Expr]] = []
        vertices: tuple[tuple[sp.Expr, sp.Expr, sp.Expr], ...] = ()
        pnames = {k: v for k, v in out_names.items() if v not in outputs}
        problem = dom.check_layout(m, n, measure, set(map(str, raw)))
        if problem:
            raise self.fail(*problem)
        for key in sorted(set(SUPPORT_KEYS) - {"domain", "where"} - dom.keys):
            if key in raw:
                raise self.fail(f"support.{key}", f"a {domain} domain takes no {key}")
        if "vertices" in dom.keys:
            vertices = self.vertices(raw.get("vertices"), pnames)
        if "box" in dom.keys:
            braw = raw.get("box")
            if not isinstance(braw, dict):
                raise self.fail("support.box", "expected a map coord: [lo, hi] for every output")
            for key in braw:
                if key not in {str(o) for o in outputs}:
                    raise self.fail(f"support.box.{key}", "not an output coordinate")
            for o in outputs:
                field = f"support.box.{o}"
                rng = braw.get(str(o))
                if not isinstance(rng, list) or len(rng) != 2:
                    raise self.fail(field, _range_hint(rng))
                lo, hi = (self.constant(v, field, allow_inf=True, names=pnames) for v in rng)
                if not lo.free_symbols and not hi.free_symbols and not bool(lo < hi):
                    raise self.fail(field, f"empty range: lo={lo} is not below hi={hi}")
                box.append((o, lo, hi))
        where_raw = raw.get("where", [])
        if isinstance(where_raw, str):
            where_raw = [where_raw]
        if not isinstance(where_raw, list):
            raise self.fail("support.where", "expected a list of conditions")
        where = tuple(self.output_expr(w, out_names, f"support.where[{k}]", condition=True)
                      for k, w in enumerate(where_raw))
        return Support(domain=domain, box=tuple(box), where=where, vertices=vertices)

    def vertices(self, raw: Any, pnames: Mapping[str, sp.Basic]) -> tuple[tuple[sp.Expr, sp.Expr, sp.Expr], ...]:
        """Three (x, y, z) corners, expressions in params only; a constant triangle must have area > 0."""
        if not isinstance(raw, list) or len(raw) != 3:
            raise self.fail("support.vertices", "expected three vertices [[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]]")
        out = []
        for i, vert in enumerate(raw):
            if not isinstance(vert, list) or len(vert) != 3:
                raise self.fail(f"support.vertices[{i}]", "expected three coordinates [x, y, z]")
            coords = []
            for j, text in enumerate(vert):
                field = f"support.vertices[{i}][{j}]"
                try:
                    value = self.constant(text, field, names=pnames)
                except SpecError as err:
                    bad = err.message.startswith("unknown name ")
                    name = err.message[len("unknown name "):].strip("'") if bad else ""
                    if bad and name in self.taken:
                        raise self.fail(field, f"uses {name!r}; vertices may use params only") from None
                    raise
                coords.append(value)
            out.append(tuple(coords))
        v0, v1, v2 = (sp.Matrix(v) for v in out)
        cross = (v1 - v0).cross(v2 - v0)
        area2 = sp.expand(cross.dot(cross))
        if not area2.free_symbols and (abs(sp.N(area2, 30)) < 1e-24 or sp.simplify(area2) == 0):
            raise self.fail("support.vertices", "degenerate triangle: the three vertices are collinear (zero area)")
        return tuple(out)

    def inverse(self, inputs: tuple[sp.Symbol, ...], out_names: Mapping[str, sp.Basic]) -> tuple[sp.Expr, ...]:
        raw = self.doc["inverse"]
        if not isinstance(raw, dict):
            raise self.fail("inverse", "expected a map input: expression in outputs and params")
        names = [str(u) for u in inputs]
        for key in raw:
            if key not in names:
                raise self.fail(f"inverse.{key}", "not an input name")
        missing = [u for u in names if u not in raw]
        if missing:
            raise self.fail("inverse", f"no expression for input {missing[0]!r}")
        return tuple(self.output_expr(raw[u], out_names, f"inverse.{u}") for u in names)

    def stages(self, inputs: tuple[sp.Symbol, ...], params: tuple[Param, ...],
               lets: list[tuple[sp.Symbol, sp.Expr]], raw_out: list[sp.Expr]) -> tuple[tuple[Stage, ...], tuple[sp.Expr, ...]]:
        """``stages:``, a list of ``{coords, box, pdf}`` or ``{coords, domain: sphere, pdf}``:
        each stage's coordinates (inputs or lets: one per input in a box, or, for two inputs,
        three on the unit sphere), their box and density (Lebesgue, or solid angle on the
        sphere).  Each stage map is the let chain cut at the previous stage's coordinates; it
        must depend on those and the params only."""
        items = self.doc["stages"]
        if not isinstance(items, list) or not items:
            raise self.fail("stages", "expected a non-empty list of {coords, box, pdf} maps")
        if len(items) > MAX_DIM:
            raise self.fail("stages", f"at most {MAX_DIM} stages")
        known = {str(u): u for u in inputs} | {str(s): s for s, _ in lets}
        pnames = {p.name: p.symbol for p in params}
        values = dict(lets)
        prev: tuple[sp.Symbol, ...] = inputs
        out: list[Stage] = []
        for k, item in enumerate(items):
            field = f"stages[{k}]"
            if not isinstance(item, dict):
                raise self.fail(field, "expected a map with coords, box and pdf")
            unknown = sorted(set(map(str, item)) - set(STAGE_KEYS))
            if unknown:
                raise self.fail(f"{field}.{unknown[0]}", f"unknown key (allowed: {', '.join(STAGE_KEYS)})")
            domain = item.get("domain", "box")
            if domain not in STAGE_DOMAINS:
                raise self.fail(f"{field}.domain", f"expected one of {', '.join(STAGE_DOMAINS)}")
            sphere = domain == "sphere"
            if sphere and "box" in item:
                raise self.fail(f"{field}.box", "a stage on the sphere has no box")
            for key in ("coords", "pdf") + (() if sphere else ("box",)):
                if key not in item:
                    raise self.fail(f"{field}.{key}", "required key is missing" +
                                    (" (or domain: sphere, for a stage on the unit sphere)" if key == "box" else ""))
            if sphere and len(inputs) != 2:
                raise self.fail(f"{field}.domain", f"a stage on the unit sphere needs 2 inputs, not {len(inputs)}")
            size = 3 if sphere else len(inputs)
            raw_c = item["coords"]
            if not isinstance(raw_c, list) or len(raw_c) != size:
                raise self.fail(f"{field}.coords", f"expected a list of {size} names " +
                                ("(x, y, z of the unit sphere)" if sphere else "(one per input)"))
            coords = []
            for j, c in enumerate(raw_c):
                if not isinstance(c, str) or c not in known:
                    raise self.fail(f"{field}.coords[{j}]", f"{c!r} is not an input or let name")
                if known[c] in coords:
                    raise self.fail(f"{field}.coords[{j}]", f"{c!r} is named twice")
                coords.append(known[c])
            smap = tuple(_cut_let_chain(c, values, set(prev)) for c in coords)
            for c, e in zip(coords, smap):
                stray = sorted(str(s) for s in e.free_symbols - set(prev) - set(pnames.values()))
                if stray:
                    raise self.fail(f"{field}.coords", f"{c} depends on {', '.join(stray)} other than through the "
                                    f"previous stage's coordinates ({', '.join(map(str, prev))}) and the params")
            box = () if sphere else self.stage_box(item["box"], coords, f"{field}.box")
            pdf = self.expr(item["pdf"], {str(c): c for c in coords} | pnames, f"{field}.pdf")
            out.append(Stage(coords=tuple(coords), box=box, pdf=pdf, map=smap, domain=domain))
            prev = tuple(coords)
        final = tuple(_cut_let_chain(e, values, set(prev)) for e in raw_out)
        for k, e in enumerate(final):
            stray = sorted(str(s) for s in e.free_symbols - set(prev) - set(pnames.values()))
            if stray:
                raise self.fail("output", f"output {k} depends on {', '.join(stray)} other than through the last "
                                f"stage's coordinates ({', '.join(map(str, prev))}) and the params")
        return tuple(out), final

    def stage_box(self, raw: Any, coords: list[sp.Symbol], field: str) -> tuple[tuple[sp.Expr, sp.Expr], ...]:
        """A constant closed range for every stage coordinate."""
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a map coord: [lo, hi] for every coordinate of the stage")
        for key in raw:
            if key not in {str(c) for c in coords}:
                raise self.fail(f"{field}.{key}", "not a coordinate of this stage")
        out = []
        for c in coords:
            rng = raw.get(str(c))
            if not isinstance(rng, list) or len(rng) != 2:
                raise self.fail(f"{field}.{c}", _range_hint(rng))
            lo, hi = (self.constant(v, f"{field}.{c}") for v in rng)
            if lo.free_symbols or hi.free_symbols:
                raise self.fail(f"{field}.{c}", "range bounds must be constants")
            if not bool(lo < hi):
                raise self.fail(f"{field}.{c}", f"empty range: lo={lo} is not below hi={hi}")
            out.append((lo, hi))
        return tuple(out)

    def expect(self) -> Expect:
        raw = self.doc["expect"]
        if not isinstance(raw, dict):
            raise self.fail("expect", "expected a map {verdict, check, diagnosis, ratio}")
        unknown = sorted(set(map(str, raw)) - set(EXPECT_KEYS))
        if unknown:
            raise self.fail(f"expect.{unknown[0]}", f"unknown key (allowed: {', '.join(EXPECT_KEYS)})")
        verdict = raw.get("verdict")
        if verdict not in VERDICTS:
            raise self.fail("expect.verdict", f"expected one of {', '.join(VERDICTS)}")
        check = raw.get("check")
        if check is not None and check not in CHECKS:
            raise self.fail("expect.check", f"expected one of {', '.join(CHECKS)}")
        if verdict == Status.FAILED and check is None:
            raise self.fail("expect.check", "a FAILED expectation must name the failing check")
        diagnosis = raw.get("diagnosis")
        if diagnosis is not None and not isinstance(diagnosis, str):
            raise self.fail("expect.diagnosis", "expected text")
        ratio: Optional[float] = None
        if raw.get("ratio") is not None:
            value = self.constant(raw["ratio"], "expect.ratio")
            if value.free_symbols:
                raise self.fail("expect.ratio", "expected a constant")
            ratio = float(value)
        return Expect(verdict=verdict, check=check, diagnosis=diagnosis, ratio=ratio)


def _cut_let_chain(e: sp.Expr, values: Mapping[sp.Symbol, sp.Expr], stop: set) -> sp.Expr:
    """``e`` with every let substituted by its definition, except the symbols in ``stop``
    (a stage map written in the previous stage's coordinates)."""
    for _ in range(len(values) + 1):
        nxt = e.xreplace({s: v for s, v in values.items() if s not in stop})
        if nxt == e:
            return e
        e = nxt
    return e


def peek_document(path: str) -> Any:
    """The parsed YAML document at ``path``, or None if it cannot be read (the loader then says why)."""
    try:
        data = _read_regular(path)
        if len(data) > MAX_FILE_BYTES:
            return None
        return _read_yaml(data.decode("utf-8"), path)
    except (SpecError, UnicodeDecodeError):
        return None


_LOADED: "OrderedDict[tuple[str, str], Spec]" = OrderedDict()
_LOADED_MAX = 128


def load_spec_text(text: str, path: str = "<string>", sha256: Optional[str] = None) -> "Spec | Mixture":
    """Parse spec ``text`` (reported as ``path`` in errors).

    A single-map spec is a function of (text, path) alone and immutable (frozen dataclasses,
    sympy objects), so the last ``_LOADED_MAX`` loaded are kept (first in, first out) and the same text at the
    same path is not parsed again (a process checking many implementations of one spec, the
    pytest plugin, the tests).  A multi-lobe spec reads its branch files, so it is always
    loaded afresh; a spec that does not load is never kept."""
    key = (path, text)
    got = _LOADED.get(key)
    if got is not None:
        return got
    doc = _read_yaml(text, path)
    if not isinstance(doc, dict):
        raise SpecError(path, "yaml", "the document must be a map of spec fields")
    sha = sha256 or hashlib.sha256(text.encode("utf-8")).hexdigest()
    from . import mixture_load
    if mixture_load.is_mixture_doc(doc):     # select: / preimages: (a multi-lobe sampler)
        return mixture_load.load_mixture(_Loader(doc, path, sha), doc, path)
    spec = _Loader(doc, path, sha).load()
    _LOADED[key] = spec
    while len(_LOADED) > _LOADED_MAX:    # the oldest first (no lock: a fork never inherits one held)
        try:
            _LOADED.popitem(last=False)
        except KeyError:                 # another thread emptied it
            break
    return spec
