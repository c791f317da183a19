"""Turn :class:`SpecReport` records into a table for people or JSON for machines.

Printing only: no check is run here.  Every verdict line shows its evidence
(method, points, tolerance, precision) and, for failures, *where*: the
constant ratio if one holds, the failing u-cells and param cells, the
bounding box of the failing set and the worst points.
"""
from __future__ import annotations

import json
import math
from typing import Any, Iterable, Optional, TextIO

from .errors import printable
from .model import CheckResult, SpecReport
from .results import NOT_RECORDED, CheckName, Status

CHECK_ORDER = tuple(CheckName)
_WORSE = (Status.INFO, Status.SKIPPED, Status.PROVED, Status.VERIFIED, Status.UNKNOWN, Status.ERROR, Status.FAILED)


def expectation_met(report: SpecReport) -> Optional[bool]:
    """Whether a report matches its spec's ``expect`` block (None when it has none).

    The one definition, shared by the exit status, the pytest plugin and the tests:
    ``FAILED`` is met only if the verdict is FAILED and the named check is among the
    failing ones; ``PROVED`` only by PROVED (certificates make that independent of machine
    load); ``VERIFIED`` by any verdict that holds (PROVED or VERIFIED).
    """
    exp = report.expect
    if exp is None:
        return None
    if exp.verdict == Status.FAILED:
        failed = {c.check for c in report.checks if c.status == Status.FAILED}
        return report.verdict == Status.FAILED and (exp.check is None or exp.check in failed)
    if exp.verdict == Status.PROVED:
        return report.verdict == Status.PROVED
    return report.verdict in (Status.PROVED, Status.VERIFIED)


def exit_code(reports: Iterable[SpecReport]) -> int:
    """0 when everything holds (or fails exactly as its spec's ``expect`` says), 1 otherwise, 2 on bad input."""
    code = 0
    for r in reports:
        if r.verdict == Status.ERROR:
            return 2
        met = expectation_met(r)
        if met is False or (met is None and r.verdict not in (Status.PROVED, Status.VERIFIED)):
            code = 1
    return code


def user_code_faults(report: SpecReport, target: str) -> list[str]:
    """One line per fault of the user's code itself (crash, time-out, exception, bad output, NaN).

    ``check-impl`` reports these as FAILED checks with where they happened, and also,
    like any unusable input, exits with status 2 and these lines on stderr.
    """
    lines = []
    for c in report.checks:
        kind = (c.evidence or {}).get("user_error")
        if kind:
            lines.append(f"{target}: {c.evidence.get('symbol') or c.check}: {kind}: {c.message}")
        elif c.check == CheckName.SANITY and c.status == Status.FAILED and c.where:
            for key, field in (("nonfinite_sample", "sample"), ("nonfinite_pdf", "pdf")):
                if key in c.where:
                    w = c.where[key]
                    at = (w.get("worst") or [{}])[0].get("u")
                    lines.append(f"{target}: {field}: returned NaN/Inf at {w.get('failing')} point(s)"
                                 + (f", e.g. u={at}" if at else ""))
    return lines




def _why(c: CheckResult) -> str:
    """The short reason one check is not PROVED, from its evidence."""
    ev = c.evidence or {}
    cond = ev.get("symbolic_conditional")
    if isinstance(cond, dict):
        return f"proved symbolically only given {', '.join(cond.get('unmet_premises', []))} PROVED"
    if ev.get("certificate") == NOT_RECORDED:
        return "not proved symbolically when its certificate was written (isval prove --write-proofs searches again)"
    sym = ev.get("symbolic")
    if isinstance(sym, dict):
        ends = [t.get("ended_by") for t in sym.get("tried", []) if isinstance(t, dict) and t.get("ended_by")]
        if ends:
            return f"symbolic search out of budget (last: {ends[-1]}); decided by {c.method}"
        if sym.get("message"):
            return f"{sym['message']}; decided by {c.method}"
    return f"decided by {c.method}"


def not_proved_because(report: SpecReport) -> list[str]:
    """Why a sampler that holds is VERIFIED and not PROVED (``prove``): each check short of
    PROVED with its reason, and a missing declared inverse (injectivity then rests on the
    coverage check, which is numeric).  Empty for any other verdict or for check-impl."""
    checks = report.checks
    if report.verdict != Status.VERIFIED or not any(c.check == CheckName.IDENTITY for c in checks) \
            or report.precision is not None:
        return []
    out = []
    for c in checks:
        if c.status not in (Status.PROVED, Status.INFO, Status.SKIPPED):
            branch = (c.evidence or {}).get("branch")
            out.append(f"{branch + ' ' if branch else ''}{c.check} {c.status}: {_why(c)}")
    if not any(c.check == CheckName.INVERSE for c in checks):
        out.append("no inverse declared: injectivity rests on the numeric coverage check "
                   "(declare `inverse:` to prove it)")
    return out


def _fmt_evidence(c: CheckResult) -> str:
    ev = c.evidence or {}
    parts = []
    if "strategy" in ev and ev["strategy"]:
        parts.append(f"strategy {ev['strategy']}")
    if "points" in ev:
        gen = ev.get("generator", "points")
        seed = f", seed {ev['seed']}" if "seed" in ev else ""
        parts.append(f"{ev['points']} {gen}{seed}")
    for key in ("float_tolerance", "tolerance", "z", "precision"):
        if key in ev and ev[key] not in (None, ""):
            parts.append(f"{key.replace('_', ' ')} {ev[key]}")
    return "; ".join(str(p) for p in parts)


def format_table(reports: list[SpecReport], *, explain: bool = False) -> str:
    """The people-facing report: one row per spec, then details and evidence."""
    checks = [c for c in CHECK_ORDER if any(ch.check == c for r in reports for ch in r.checks)]
    head = ["spec", "verdict"] + checks + ["time"]
    rows = []
    for r in reports:
        by: dict = {}
        for c in r.checks:   # the worst status per check (a multi-lobe spec has one identity per branch)
            if c.check not in by or _WORSE.index(c.status) > _WORSE.index(by[c.check]):
                by[c.check] = c.status
        met = expectation_met(r)
        verdict = r.verdict + (" (expected)" if met and r.verdict == Status.FAILED else "") + \
            (" (UNEXPECTED)" if met is False else "")
        rows.append([printable(r.name or r.path), verdict] + [by.get(c, "-") for c in checks] + [f"{r.seconds:.1f}s"])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)] if rows else [len(h) for h in head]
    out = ["  ".join(h.ljust(w) for h, w in zip(head, widths)),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)) for row in rows]
    out.append("")
    for r in reports:
        out.append(f"{printable(r.name or r.path)}: {r.verdict}   [{printable(r.path)}]")
        if r.error:
            out.append(f"  error: {printable(r.error)}")
            continue
        if r.assumptions:
            out.append(f"  assumptions: {', '.join(r.assumptions)}")
        if r.precision:
            out.append(f"  precision model: {r.precision.get('summary')} ({r.precision.get('source')})")
        for c in sorted(r.checks, key=lambda c: CHECK_ORDER.index(c.check) if c.check in CHECK_ORDER else 99):
            ev = _fmt_evidence(c)
            out.append(f"  {c.check}: {c.status} by {c.method}" + (f" ({ev})" if ev else ""))
            if c.message:
                out.append(f"    {c.message}")
            if c.status == Status.FAILED and c.where:
                out += c.where.lines("    ")
        for why in not_proved_because(r):
            out.append(f"  not PROVED: {printable(why)}")
        if explain and r.explain:
            for key, val in r.explain.items():
                out.append(f"  {key}: {val}")
        out.append("")
    n_ok = sum(r.verdict in (Status.PROVED, Status.VERIFIED) for r in reports)
    n_exp = sum(expectation_met(r) is True and r.verdict == Status.FAILED for r in reports)
    n_bad = sum(r.verdict in (Status.FAILED, Status.UNKNOWN) for r in reports) - n_exp
    n_err = sum(r.verdict == Status.ERROR for r in reports)
    n_proved = sum(r.verdict == Status.PROVED for r in reports)
    out.append(f"{len(reports)} spec{'s' if len(reports) != 1 else ''}: {n_ok} hold ({n_proved} PROVED), "
               f"{n_exp} failed as expected, "
               f"{n_bad} failed, {n_err} errors")
    return "\n".join(out)


def strict_json(value: Any) -> Any:
    """``value`` with every non-finite float replaced by the string "inf", "-inf" or "nan"
    (strict JSON has no Infinity/NaN; a ratio of a region the pdf says is empty is inf)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def to_json(reports: list[SpecReport], version: str) -> str:
    """Machine-readable report (stable key order, strict JSON: see ``strict_json``)."""
    doc = {"tool": "isval", "version": version,
           "results": [dict(r.to_json(), expectation_met=expectation_met(r), not_proved_because=not_proved_because(r))
                       for r in reports],
           "exit_code": exit_code(reports)}
    return json.dumps(strict_json(doc), indent=2, sort_keys=True, default=str, allow_nan=False)


def write(reports: list[SpecReport], stream: TextIO, *, as_json: bool, version: str,
          explain: bool = False) -> None:
    stream.write((to_json(reports, version) if as_json else format_table(reports, explain=explain)) + "\n")
