"""``--html DIR``: one self-contained HTML page per run, PNG pictures beside it.

The page is rendered from ``templates/report.html.j2`` with the reports' JSON form
(``SpecReport.to_json()``, strict JSON) and the shapes of ``outlines.outlines``; the
same data is embedded in the page as ``<script type="application/json" id="isval-data">``
so tools (and the browser test) can read what is outlined where.
"""
from __future__ import annotations

import json
import os
from typing import Any, Optional

from .model import SpecReport

PAGE = "index.html"


def _spec(path: str) -> Optional[Any]:
    from .errors import SpecError
    from .spec import load_spec
    from .mixture import Mixture
    try:
        spec = load_spec(path)
    except (SpecError, OSError):
        return None
    return None if isinstance(spec, Mixture) else spec   # no single-map residual picture for a multi-lobe spec


def _params_of(doc: dict[str, Any]) -> dict[str, float]:
    """The param vector a failing check localised at (the first one naming it), else {}."""
    for c in doc.get("checks") or []:
        p = (c.get("where") or {}).get("params")
        if isinstance(p, dict) and p:
            return p
    return {}


def _image(spec: Any, params: dict[str, float]) -> Optional[Any]:
    """Points T(u) of the spec's own transform on a 64² u grid (the grey background of the map)."""
    import numpy as np
    from .compiled import compiled
    if spec.n != 2:
        return None
    t = (np.arange(64) + 0.5) / 64
    u = np.column_stack([a.ravel() for a in np.meshgrid(t, t)])
    P = np.array([float(params.get(p.name, 0.5 * (p.lo_f + p.hi_f))) for p in spec.params])
    x = compiled(spec).T(u, P)
    return x[np.all(np.isfinite(x), axis=1)]


def _pictures(doc: dict[str, Any], shapes: list[dict[str, Any]], out_dir: str, prefix: str,
              is_impl: bool) -> list[dict[str, str]]:
    from . import pictures
    figs: list[dict[str, str]] = []
    spec = _spec(doc["path"]) if doc.get("path") else None
    params = _params_of(doc)
    if spec is not None and spec.n == 2:
        names = [s.name for s in spec.inputs]
        residual = None if is_impl else pictures.residual_grid(spec, params)
        fname = f"{prefix}_u_space.png"
        what = ("failing u-cells (one colour per check, % of points failing), bounding box (blue dashed), worst points (cyan ×), "
                "fold pairs u — u' (yellow)")
        title = ("localisation in u-space (implementation)" if is_impl
                 else "residual |det J|·pdf/p_in − 1 of the spec over u")
        pictures.u_space(os.path.join(out_dir, fname), shapes, names, residual, title)
        figs.append({"file": fname, "caption": title + ("" if is_impl else ", log colour") + "; " + what})
    if spec is not None and spec.params and not is_impl:
        grid = pictures.residual_param_grid(spec)
        if grid is not None:
            fname = f"{prefix}_param_slice.png"
            u0, p0 = spec.inputs[0].name, spec.params[0]
            others = ", ".join([f"{u.name} = 1/2" for u in spec.inputs[1:]] +
                               [f"{p.name} at its centre" for p in spec.params[1:]])
            title = f"residual over ({u0}, {p0.name})" + (f", {others}" if others else "")
            pictures.param_slice(os.path.join(out_dir, fname), grid, u0, p0.name, (p0.lo_f, p0.hi_f), title)
            figs.append({"file": fname, "caption": title + " (log colour, a slice of the spec's residual)"})
    by_check: dict[str, list[dict[str, Any]]] = {}
    for s in shapes:
        if s["space"] == "support":
            by_check.setdefault(s["check"], []).append(s)
    for check, cells in by_check.items():
        ev = next((c.get("evidence") or {} for c in doc["checks"] if c["check"] == check), {})
        k = ev.get("cells_per_axis") or (ev.get("coverage") or {}).get("cells_per_axis") or 4
        fname = f"{prefix}_support_{check}.png"
        image = _image(spec, params) if spec is not None else None
        fold = [s for s in shapes if s["kind"] == "fold_pair" and s["check"] == check]
        if pictures.support(os.path.join(out_dir, fname), cells + fold, cells_per_axis=int(k),
                            title=f"{check}: sample-side vs pdf-side mass per cell", image=image):
            figs.append({"file": fname, "caption": (
                f"{check}: failing coverage cells coloured by log2(sample/pdf mass); holes (sample "
                "side 0) hatched ×, multiply covered cells hatched /, labels ratio and sample/pdf "
                "mass; fold points T(u) = T(u') as yellow stars; grey: T(u) of the spec")})
    for c in doc["checks"]:
        if c["check"] == "normalisation":
            fname = f"{prefix}_normalisation.png"
            if pictures.normalisation(os.path.join(out_dir, fname), c,
                                      f"normalisation: ∫ pdf dμ ({c['status']})"):
                figs.append({"file": fname, "caption": "∫ pdf dμ per param vector with its band "
                             "(t-quantile × se + 1e-9); dashed: 1"})
    return figs


def _rows(evidence: dict[str, Any]) -> list[tuple[str, str]]:
    """The evidence dict as (key, value) rows, nested values as compact JSON."""
    rows = []
    for k in sorted(evidence):
        v = evidence[k]
        rows.append((k, v if isinstance(v, str) else json.dumps(v, ensure_ascii=False, sort_keys=True)))
    return rows


def is_impl_report(doc: dict[str, Any]) -> bool:
    """Whether a report (JSON form) is of an implementation (check-impl) rather than a spec."""
    return any(c.get("check") in ("self-consistency", "pdf-vs-reference") for c in doc.get("checks") or [])


def write_html(reports: list[SpecReport], out_dir: str, *, version: str, command: str) -> str:
    """Write ``out_dir/index.html`` and its PNGs for ``reports``; returns the page's path."""
    from .report import expectation_met, format_table, not_proved_because
    docs = [dict(r.to_json(), expectation_met=expectation_met(r), not_proved_because=not_proved_because(r))
            for r in reports]
    return write_html_docs(docs, out_dir, version=version, command=command,
                           texts=[format_table([r]) for r in reports], summary=format_table(reports).splitlines()[-1])


def write_html_docs(docs: list[dict[str, Any]], out_dir: str, *, version: str, command: str,
                    texts: Optional[list[str]] = None, summary: Optional[str] = None) -> str:
    """``write_html`` from the reports' JSON form (``isval ... --json`` results)."""
    import jinja2
    from .outlines import outlines
    from .report import strict_json
    os.makedirs(out_dir, exist_ok=True)
    items = []
    for k, raw in enumerate(docs):
        doc = strict_json(raw)
        shapes = outlines(doc)
        figures = _pictures(doc, shapes, out_dir, f"r{k}", is_impl=is_impl_report(doc)) \
            if doc.get("verdict") != "ERROR" else []
        checks = [dict(c, evidence_rows=_rows(c.get("evidence") or {})) for c in doc.get("checks") or []]
        items.append({"doc": doc, "checks": checks, "figures": figures, "shapes": shapes,
                      "text": texts[k] if texts else ""})
    if summary is None:
        verdicts = [d.get("verdict") for d in docs]
        summary = f"{len(docs)} report(s): " + ", ".join(f"{verdicts.count(v)} {v}" for v in sorted(set(map(str, verdicts))))
    data = {"tool": "isval", "version": version, "command": command,
            "reports": [{"name": it["doc"].get("name"), "path": it["doc"].get("path"),
                         "verdict": it["doc"].get("verdict"), "expectation_met": it["doc"].get("expectation_met"),
                         "outlines": it["shapes"], "figures": [f["file"] for f in it["figures"]]} for it in items]}
    blob = json.dumps(strict_json(data), sort_keys=True, ensure_ascii=False).replace("</", "<\\/")
    env = jinja2.Environment(loader=jinja2.PackageLoader("isval_sym", "templates"),
                             autoescape=True, keep_trailing_newline=True)
    page = env.get_template("report.html.j2").render(items=items, data_json=blob, version=version,
                                                      command=command, summary=summary)
    path = os.path.join(out_dir, PAGE)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(page)
    return path


def read_results(path: str) -> list[dict[str, Any]]:
    """The ``results`` of an ``isval ... --json`` file; bad input raises SpecError."""
    from .errors import SpecError
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except OSError as err:
        raise SpecError(path, "path", err.strerror or str(err)) from None
    except json.JSONDecodeError as err:
        raise SpecError(path, "json", str(err)) from None
    results = doc.get("results") if isinstance(doc, dict) else None
    if not isinstance(results, list) or not all(isinstance(r, dict) and "checks" in r for r in results):
        raise SpecError(path, "results", "expected the output of isval prove/check-impl --json")
    return results
