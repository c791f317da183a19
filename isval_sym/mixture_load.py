"""Load and validate a multi-lobe spec (``select:`` or ``preimages:``) into a :class:`Mixture`.

Format (docs/spec-format.md, "Multi-lobe samplers"):

- ``select: {input, remap?, branches}``: top-level ``output`` lists the output names; each
  branch has ``weight`` (params, the other inputs, lets), and either ``output`` (name:
  expression in inputs, the remap, params, lets and its own ``let``), ``pdf`` (its
  contribution q_i, in outputs and params) and an optional ``inverse``, or ``spec: FILE``
  (a single-map spec, relative to this file) with ``bind`` (its params as expressions in
  this spec's params), optional ``inputs`` (which branch inputs feed its inputs) and an
  optional ``pdf`` (default ``weight · pdf_FILE`` inside FILE's support, allowed only for a
  weight free of inputs).
- ``preimages: {input, remap?, branches}``: top-level ``output`` is the map T; each branch
  is an interval ``[c_{i-1}, below)`` of ``input`` (the last one ends at 1) with its
  contribution ``pdf`` and optional ``inverse``.

Every field error is a one-line :class:`SpecError` naming file and field.
"""
from __future__ import annotations

import os
import re
from typing import Any, Mapping, Optional

import sympy as sp

from .errors import SpecError
from .exprparse import check_name
from .mixture import Branch, Mixture
from .model import Spec

TOP_KEYS = ("name", "description", "inputs", "params", "let", "output", "measure", "pdf",
            "support", "expect", "select", "preimages")
REQUIRED = ("name", "description", "inputs", "output", "measure", "pdf", "support")
SELECT_KEYS = ("input", "remap", "branches")
BRANCH_KEYS = ("label", "weight", "let", "output", "pdf", "inverse", "spec", "bind", "inputs")
PREIMAGE_BRANCH_KEYS = ("label", "below", "pdf", "inverse")
MAX_BRANCHES = 8
_LABEL = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")


def is_mixture_doc(doc: Mapping[str, Any]) -> bool:
    return "select" in doc or "preimages" in doc


def _branch_inputs(c: Mapping[str, Any]) -> list[sp.Symbol]:
    """The inputs of every branch: the remap in the selector's place (if declared), then the others."""
    return [c["remap"] if u == c["selector"] else u for u in c["inputs"]
            if u != c["selector"] or c["remap"] is not None]


class _MixtureLoader:
    """Validates a multi-lobe document; single-map field rules come from ``spec``'s loader."""

    def __init__(self, base: Any, doc: Mapping[str, Any], path: str) -> None:
        self.L = base          # a spec._Loader on the same document (names, expressions, fields)
        self.doc = doc
        self.path = path

    def fail(self, field: str, msg: str) -> SpecError:
        return SpecError(self.path, field, msg)

    def _map(self, raw: Any, field: str, keys: tuple[str, ...]) -> Mapping[str, Any]:
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a map")
        unknown = sorted(set(map(str, raw)) - set(keys))
        if unknown:
            raise self.fail(f"{field}.{unknown[0]}", f"unknown key (allowed: {', '.join(keys)})")
        return raw

    def load(self) -> Mixture:
        L, doc = self.L, self.doc
        unknown = sorted(set(map(str, doc)) - set(TOP_KEYS))
        if unknown:
            raise self.fail(unknown[0], f"unknown key (allowed in a multi-lobe spec: {', '.join(TOP_KEYS)})")
        if "select" in doc and "preimages" in doc:
            raise self.fail("select", "give either select or preimages, not both")
        for key in REQUIRED:
            if key not in doc:
                raise self.fail(key, "required key is missing")
        kind = "select" if "select" in doc else "preimages"
        name = check_name(doc["name"], self.path, "name")
        if not isinstance(doc["description"], str):
            raise self.fail("description", "expected text")
        raw_in = doc["inputs"]
        if not isinstance(raw_in, list) or not raw_in or len(raw_in) > 8:
            raise self.fail("inputs", "expected a non-empty list of at most 8 names")
        inputs = tuple(L.declare(u, f"inputs[{k}]", positive=True) for k, u in enumerate(raw_in))
        names: dict[str, sp.Basic] = {str(u): u for u in inputs}
        params = L.params()
        names.update({p.name: p.symbol for p in params})
        sel = self._map(doc[kind], kind, SELECT_KEYS)
        if str(sel.get("input")) not in {str(u) for u in inputs}:
            raise self.fail(f"{kind}.input", "expected the name of one of the inputs")
        selector = names[str(sel["input"])]
        remap = None
        if "remap" in sel:
            remap = L.declare(sel["remap"], f"{kind}.remap", positive=True)
        elif kind == "preimages":
            remap = L.declare(f"t_{selector}", f"{kind}.remap", positive=True)
        scope = dict(names)
        if remap is not None:
            scope[str(remap)] = remap
        lets = self.lets(doc.get("let"), "let", scope, {}) if "let" in doc else {}
        rest = {u for u in inputs if u != selector}
        raw_branches = sel.get("branches")
        if not isinstance(raw_branches, list) or not raw_branches:
            raise self.fail(f"{kind}.branches", "expected a non-empty list of branches")
        if len(raw_branches) > MAX_BRANCHES:
            raise self.fail(f"{kind}.branches", f"at most {MAX_BRANCHES} branches")

        if kind == "select":
            outputs = self.output_names(doc["output"])
        else:
            outs = L.mapping_list("output")
            raw_T, outputs = [], []
            for k, (oname, text) in enumerate(outs):
                field = f"output.{oname}" if isinstance(oname, str) else f"output[{k}]"
                raw_T.append(L.expr(text, scope, field).xreplace(lets))
                outputs.append(L.declare(oname, field, real=True))
            outputs = tuple(outputs)
        out_names = {str(o): o for o in outputs} | {p.name: p.symbol for p in params}
        try:
            measure = L.measure(out_names, len(inputs) - (0 if remap is not None else 1), len(outputs))
        except SpecError as err:
            if remap is None:
                raise self.fail(err.field, f"{err.message} (each branch gets the inputs other than "
                                f"{selector}; declare select.remap to reuse it)") from None
            raise
        pdf = L.output_expr(doc["pdf"], out_names, "pdf")
        support = L.support(out_names, list(outputs), len(outputs), measure,
                            len(inputs) - (0 if remap is not None else 1))
        expect = L.expect() if "expect" in doc else None
        mix_ctx = dict(scope=scope, lets=lets, rest=rest, selector=selector, remap=remap,
                       outputs=outputs, out_names=out_names, params=params, measure=measure, support=support,
                       inputs=inputs)
        branches = []
        lower = sp.Integer(0)
        for i, rb in enumerate(raw_branches):
            field = f"{kind}.branches[{i}]"
            if kind == "select":
                branches.append(self.select_branch(rb, field, mix_ctx, i))
            else:
                b, lower = self.preimage_branch(rb, field, mix_ctx, raw_T, lower, i, last=i == len(raw_branches) - 1)
                branches.append(b)
        labels = [b.label for b in branches]
        if len(set(labels)) != len(labels):
            raise self.fail(f"{kind}.branches", "branch labels must be distinct")
        return Mixture(path=self.path, source_sha256=L.sha, name=name, description=doc["description"].strip(),
                       kind=kind, inputs=inputs, selector=selector, remap=remap, params=params,
                       outputs=tuple(outputs), measure=measure, pdf=pdf, support=support,
                       branches=tuple(branches), expect=expect)

    # -- pieces -----------------------------------------------------------------------------
    def output_names(self, raw: Any) -> tuple[sp.Symbol, ...]:
        if not isinstance(raw, list) or not raw or len(raw) > 8:
            raise self.fail("output", "expected the list of output names (each branch gives their expressions)")
        return tuple(self.L.declare(o, f"output[{k}]", real=True) for k, o in enumerate(raw))

    def lets(self, raw: Any, field: str, scope: dict[str, sp.Basic], values: dict) -> dict:
        """Parse ``- name: expr`` lets into ``scope``; returns symbol -> value (earlier lets substituted)."""
        if not isinstance(raw, list) or not raw:
            raise self.fail(field, "expected a non-empty list of '- name: expression' entries")
        out = dict(values)
        for k, item in enumerate(raw):
            if not isinstance(item, dict) or len(item) != 1:
                raise self.fail(f"{field}[{k}]", "expected one 'name: expression' entry")
            ((lname, text),) = item.items()
            f = f"{field}.{lname}" if isinstance(lname, str) else f"{field}[{k}]"
            value = self.L.expr(text, scope, f).xreplace(out)
            sym = self.L.declare(lname, f, real=True)
            out[sym] = value
            scope[str(sym)] = sym
        return out

    def label(self, rb: Mapping[str, Any], field: str, i: int) -> str:
        """A branch label: it names generated files and certificates, so an identifier."""
        label = rb.get("label", f"b{i + 1}")
        if not isinstance(label, str) or not _LABEL.fullmatch(label):
            raise self.fail(f"{field}.label", "expected a short identifier ([A-Za-z][A-Za-z0-9_]*, at most 32 characters)")
        return label

    def weight(self, text: Any, field: str, c: dict) -> sp.Expr:
        w = self.L.expr(text, c["scope"], field).xreplace(c["lets"])
        bad = w.free_symbols & ({c["selector"]} | ({c["remap"]} if c["remap"] is not None else set()))
        if bad:
            raise self.fail(field, f"a weight may not depend on the selecting input ({sorted(map(str, bad))[0]}); "
                            "it may use params and the other inputs")
        if not w.free_symbols:
            if w.is_real is not True:
                raise self.fail(field, f"{sp.sstr(w)} is not a real number")
            if bool(w <= 0):
                raise self.fail(field, f"weight {sp.sstr(w)} is not positive")
        return w

    def _check_branch_transform(self, T: tuple[sp.Expr, ...], field: str, c: dict) -> None:
        if c["remap"] is None:
            for e in T:
                if c["selector"] in e.free_symbols:
                    raise self.fail(field, f"uses the selecting input {c['selector']} but select declares no remap; "
                                    f"add 'remap: t' to reuse it (t = (s - c)/w, uniform per branch)")

    def _inverse(self, raw: Any, field: str, c: dict, names: Optional[list[str]] = None) -> tuple[sp.Expr, ...]:
        want = [str(u) for u in _branch_inputs(c)]
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a map branch input: expression in outputs and params")
        for key in raw:
            if key not in want:
                raise self.fail(f"{field}.{key}", f"not a branch input (branch inputs: {', '.join(want)})")
        missing = [u for u in want if u not in raw]
        if missing:
            raise self.fail(field, f"no expression for branch input {missing[0]!r}")
        return tuple(self.L.output_expr(raw[u], c["out_names"], f"{field}.{u}") for u in want)

    def select_branch(self, raw: Any, field: str, c: dict, i: int) -> Branch:
        rb = self._map(raw, field, BRANCH_KEYS)
        label = self.label(rb, field, i)
        if "weight" not in rb:
            raise self.fail(f"{field}.weight", "required key is missing")
        w = self.weight(rb["weight"], f"{field}.weight", c)
        if "spec" in rb:
            return self.referenced_branch(rb, field, c, label, w)
        for key in ("output", "pdf"):
            if key not in rb:
                raise self.fail(f"{field}.{key}", "required key is missing (or give spec: FILE)")
        for key in ("bind", "inputs"):
            if key in rb:
                raise self.fail(f"{field}.{key}", "only a branch with spec: FILE takes this key")
        scope = dict(c["scope"])
        taken = dict(self.L.taken)   # a branch's let names are its own: the next branch may reuse them
        lets = self.lets(rb["let"], f"{field}.let", scope, c["lets"]) if "let" in rb else dict(c["lets"])
        self.L.taken = taken
        outs = rb["output"]
        if not isinstance(outs, list) or len(outs) != len(c["outputs"]):
            raise self.fail(f"{field}.output", f"expected {len(c['outputs'])} '- name: expression' entries "
                            f"({', '.join(map(str, c['outputs']))})")
        T = []
        for k, item in enumerate(outs):
            want = str(c["outputs"][k])
            if not isinstance(item, dict) or len(item) != 1 or str(next(iter(item))) != want:
                raise self.fail(f"{field}.output[{k}]", f"expected '{want}: expression' (the outputs in order)")
            T.append(self.L.expr(item[want], scope, f"{field}.output.{want}").xreplace(lets))
        T = tuple(T)
        self._check_branch_transform(T, f"{field}.output", c)
        q = self.L.output_expr(rb["pdf"], c["out_names"], f"{field}.pdf")
        inv = self._inverse(rb["inverse"], f"{field}.inverse", c) if "inverse" in rb else None
        return Branch(label=label, weight=w, transform=T, contribution=q, inverse=inv)

    def referenced_branch(self, rb: Mapping[str, Any], field: str, c: dict, label: str, w: sp.Expr) -> Branch:
        for key in ("output", "let"):
            if key in rb:
                raise self.fail(f"{field}.{key}", "a branch with spec: FILE takes its outputs from FILE")
        ref = self.referenced(rb["spec"], f"{field}.spec")
        binputs = _branch_inputs(c)
        bnames = {str(u): u for u in binputs}
        if "inputs" in rb:
            raw = rb["inputs"]
            if not isinstance(raw, list) or len(raw) != ref.n or any(str(x) not in bnames for x in raw):
                raise self.fail(f"{field}.inputs", f"expected {ref.n} branch input names (of {', '.join(bnames)}) "
                                f"for {ref.name}'s inputs {', '.join(map(str, ref.inputs))}")
            feed = [bnames[str(x)] for x in raw]
            if len(set(feed)) != len(feed):
                raise self.fail(f"{field}.inputs", "each branch input may feed one input of the spec")
        else:
            feed = list(binputs)
        if len(feed) != ref.n or set(feed) != set(binputs):
            raise self.fail(f"{field}.spec", f"{ref.name} has {ref.n} inputs; this branch has "
                            f"{len(binputs)} ({', '.join(map(str, binputs))}): every branch input must feed it")
        if ref.m != len(c["outputs"]):
            raise self.fail(f"{field}.spec", f"{ref.name} has {ref.m} outputs, this spec {len(c['outputs'])}")
        if ref.measure.kind != c["measure"].kind or ref.support.domain != c["support"].domain:
            raise self.fail(f"{field}.spec", f"{ref.name} is on {ref.support.domain} with measure {ref.measure.kind}; "
                            f"every branch must be on this spec's {c['support'].domain} with measure {c['measure'].kind}")
        if ref.input_pdf != 1:
            raise self.fail(f"{field}.spec", f"{ref.name} has a non-uniform input_pdf (not supported in a branch)")
        bind_raw = rb.get("bind") or {}
        if not isinstance(bind_raw, dict):
            raise self.fail(f"{field}.bind", "expected a map param: expression in this spec's params")
        pscope = {p.name: p.symbol for p in c["params"]}
        bind: dict[sp.Symbol, sp.Expr] = {}
        for p in ref.params:
            if p.name not in bind_raw:
                raise self.fail(f"{field}.bind", f"no value for {ref.name}'s param {p.name!r}")
            v = self.L.expr(bind_raw[p.name], pscope, f"{field}.bind.{p.name}")
            self._check_binding(v, p, f"{field}.bind.{p.name}", c)
            bind[p.symbol] = v
        extra = sorted(set(map(str, bind_raw)) - {p.name for p in ref.params})
        if extra:
            raise self.fail(f"{field}.bind.{extra[0]}", f"{ref.name} has no param {extra[0]!r}")
        sub_in = dict(zip(ref.inputs, feed))
        sub_out = dict(zip(ref.outputs, c["outputs"]))
        T = tuple(e.xreplace(bind).xreplace(sub_in) for e in ref.transform)
        if ref.measure.density is not None and c["measure"].density is not None:
            if sp.simplify(ref.measure.density.xreplace(sub_out).xreplace(bind) - c["measure"].density) != 0:
                raise self.fail(f"{field}.spec", f"{ref.name}'s measure density differs from this spec's")
        lobe = ref.pdf.xreplace(bind).xreplace(sub_out)
        inside = sp.And(*[r.xreplace(bind).xreplace(sub_out) for r in ref.support.where])
        box = [sp.And(o >= lo, o <= hi) for o, lo, hi in
               ((sub_out[o], lo.xreplace(bind), hi.xreplace(bind)) for o, lo, hi in ref.support.box)
               if lo != -sp.oo or hi != sp.oo]
        inside = sp.And(inside, *box)
        if "pdf" in rb:
            q = self.L.output_expr(rb["pdf"], c["out_names"], f"{field}.pdf")
        else:
            if w.free_symbols & set(c["inputs"]):
                raise self.fail(f"{field}.pdf", "the weight depends on the inputs, so the branch's contribution "
                                "is not weight × the spec's pdf: give it as pdf")
            q = w * lobe if inside is sp.true else sp.Piecewise((w * lobe, inside), (0, True))
        inv = None
        if "inverse" in rb:
            inv = self._inverse(rb["inverse"], f"{field}.inverse", c)
        elif ref.inverse is not None:
            by_feed = {f: e.xreplace(bind).xreplace(sub_out) for f, e in zip(feed, ref.inverse)}
            inv = tuple(by_feed[u] for u in binputs)
        return Branch(label=label, weight=w, transform=T, contribution=q, inverse=inv, source=ref.path)

    def _check_binding(self, v: sp.Expr, p: Any, field: str, c: dict) -> None:
        """A bound value must stay inside the referenced param's range over this spec's param box."""
        if not v.free_symbols:
            ok = bool(v >= p.lo) and bool(v <= p.hi)
        elif v in {q.symbol for q in c["params"]}:
            (mine,) = [q for q in c["params"] if q.symbol == v]
            ok = bool(mine.lo >= p.lo) and bool(mine.hi <= p.hi)
        else:
            raise self.fail(field, "expected a constant or one of this spec's params")
        if not ok:
            raise self.fail(field, f"the bound value leaves the referenced range [{p.lo}, {p.hi}]")

    def referenced(self, raw: Any, field: str) -> Spec:
        from .spec import load_spec
        if not isinstance(raw, str) or not raw.endswith((".yaml", ".yml")):
            raise self.fail(field, "expected the relative path of a .yaml spec file")
        target = os.path.normpath(os.path.join(os.path.dirname(self.path), raw))
        from .spec import peek_document
        doc = peek_document(target)
        if isinstance(doc, dict) and is_mixture_doc(doc):   # refused before loading: no reference cycles
            raise self.fail(field, "a branch may refer to a single-map spec only, not to another mixture")
        try:
            ref = load_spec(target)
        except SpecError as err:
            raise self.fail(field, f"the referenced spec does not load: {err}") from None
        if not isinstance(ref, Spec):
            raise self.fail(field, "a branch may refer to a single-map spec only, not to another mixture")
        return ref

    def preimage_branch(self, raw: Any, field: str, c: dict, raw_T: list[sp.Expr], lower: sp.Expr,
                        i: int, last: bool) -> tuple[Branch, sp.Expr]:
        rb = self._map(raw, field, PREIMAGE_BRANCH_KEYS)
        label = self.label(rb, field, i)
        if last:
            if "below" in rb:
                raise self.fail(f"{field}.below", "the last branch ends at 1 (omit below)")
            upper = sp.Integer(1)
        else:
            if "below" not in rb:
                raise self.fail(f"{field}.below", "required for every branch but the last")
            upper = self.L.constant(rb["below"], f"{field}.below")
            if upper.free_symbols:
                raise self.fail(f"{field}.below", "expected a constant")
        if not bool(upper > lower) or not bool(upper <= 1):
            raise self.fail(f"{field}.below", f"the branch interval [{lower}, {upper}) must be nonempty, inside [0, 1]")
        w = upper - lower
        t = c["remap"]
        T = tuple(raw_T)   # restricted to [lower, upper) by the selection: s = lower + w t (mixture._at_branch)
        if t in set().union(*[e.free_symbols for e in T]):
            raise self.fail("output", f"uses {t}, the local input of the preimage branches")
        if "pdf" not in rb:
            raise self.fail(f"{field}.pdf", "required key is missing (the branch's contribution to the density)")
        q = self.L.output_expr(rb["pdf"], c["out_names"], f"{field}.pdf")
        inv = self._inverse(rb["inverse"], f"{field}.inverse", c) if "inverse" in rb else None
        return Branch(label=label, weight=w, transform=T, contribution=q, inverse=inv), upper


def load_mixture(base_loader: Any, doc: Mapping[str, Any], path: str) -> Mixture:
    """The :class:`Mixture` of ``doc`` (``base_loader`` is spec's field loader on the same document)."""
    return _MixtureLoader(base_loader, doc, path).load()
