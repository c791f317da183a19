"""Benchmark the literature library (issue 13): how many of specs/literature/ are PROVED.

Runs ``isval prove specs/literature --json`` twice in fresh processes:
- **search**: ``--no-proofs`` (every symbolic check searched from scratch) at ``--timeout``
  (default 8 s, the CLI default), the figure issue 13 asks for;
- **replay**: the committed certificates (``specs/literature/.proofs``), as a user's run does.

Per spec and check it lists the status, the method and strategy that decided it and its
time; per run the verdict counts, wall and CPU time (children included, from
``resource.getrusage``), and beside them the previous figures
(``benchmarks/results/literature_baseline.json``: the same specs proved by the code before
the interval-arithmetic strategies, commit 8d8b916) and the last session's certificate verdicts
(``benchmarks/results/literature_previous.json``).  The symbolic budgets are CPU time, so the
machine's load does not change what the search finds; the load average is recorded with
each run all the same.
Writes benchmarks/results/literature.json and literature.md.
Run: ``python benchmarks/bench_literature.py [--timeout 8] [--skip-search]``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
SPECS = ROOT / "specs" / "literature"
CHECKS = ("identity", "sign", "normalisation", "inverse")


def _how(c: dict) -> str:
    """The method and strategy that decided one check (short)."""
    ev = c.get("evidence") or {}
    strat = ev.get("strategy")
    if c["check"] == "sign" and isinstance(ev.get("parts"), dict):
        strat = "; ".join(sorted({str(m) for p in ev["parts"].values() for m in p.get("by", []) or []})) or strat
    out = c.get("method") or ""
    if strat:
        out += f" [{str(strat)[:90]}]"
    return out


def run(args: list[str]) -> dict:
    """One ``isval prove`` process: parsed JSON, wall and CPU seconds, load average."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()[0]
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "isval_sym", "prove", str(SPECS), "--json", "--quiet", *args],
                          cwd=ROOT, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    data = json.loads(proc.stdout)
    return {"args": args, "exit_code": proc.returncode, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "load_avg_1min_at_start": round(load, 2), "specs": summarise(data)}


def summarise(data: dict) -> list[dict]:
    out = []
    for r in data["results"]:
        checks = {c["check"]: {"status": c["status"], "how": _how(c), "seconds": c.get("seconds")}
                  for c in r.get("checks", [])}
        out.append({"name": r["name"], "verdict": r["verdict"], "error": r.get("error"),
                    "seconds": r.get("seconds"), "checks": checks})
    return sorted(out, key=lambda s: s["name"])


def counts(specs: list[dict]) -> dict:
    c: dict = {}
    for s in specs:
        c[s["verdict"]] = c.get(s["verdict"], 0) + 1
    return c


def markdown(res: dict) -> str:
    lines = ["# Literature library (issue 13)", ""]
    base = res.get("baseline")
    for key in ("search", "replay"):
        r = res.get(key)
        if not r:
            continue
        n = len(r["specs"])
        c = counts(r["specs"])
        lines.append(f"- **{key}** (`isval prove specs/literature {' '.join(r['args'])}`): "
                     f"{c.get('PROVED', 0)}/{n} PROVED ({100 * c.get('PROVED', 0) / n:.0f} %), "
                     f"{c.get('VERIFIED', 0)} VERIFIED, {c.get('FAILED', 0)} FAILED, {c.get('ERROR', 0)} ERROR; "
                     f"wall {r['wall_s']} s, CPU {r['cpu_s']} s, load average {r['load_avg_1min_at_start']} at start")
    if base:
        n = len(base["specs"])
        c = counts(base["specs"])
        lines.append(f"- **previous** ({base['note']}): {c.get('PROVED', 0)}/{n} PROVED, "
                     f"{c.get('VERIFIED', 0)} VERIFIED, {c.get('FAILED', 0)} FAILED, {c.get('ERROR', 0)} ERROR")
    last = res.get("last_session") or {}
    if last.get("replay"):
        c = counts(last["replay"]["specs"])
        lines.append(f"- **last session** (`{last.get('note', 'the results file before this run')}`): "
                     f"{c.get('PROVED', 0)}/{len(last['replay']['specs'])} PROVED from certificates")
    if (last.get("search") or {}).get("specs"):
        c = counts(last["search"]["specs"])
        lines.append(f"- **last session, search** (load average "
                     f"{last['search'].get('load_avg_1min_at_start')}): "
                     f"{c.get('PROVED', 0)}/{len(last['search']['specs'])} PROVED")
    prev = {s["name"]: s["verdict"] for s in (base or {}).get("specs", [])}
    before = {k: {s["name"]: s["verdict"] for s in (last.get(k) or {}).get("specs", [])} for k in ("replay", "search")}
    for key, title in (("replay", "replay run (the committed certificates, as a user's run)"),
                       ("search", "search run (no certificates)")):
        r = res.get(key)
        if not r:
            continue
        prev_cert = before[key]
        what = "certificates" if key == "replay" else "search"
        lines += ["", f"Per spec, {title}: status, then how each check was decided and its time:", "",
                  f"| spec | verdict | last session ({what}) | previous (8d8b916) | " + " | ".join(CHECKS) + " |",
                  "|---|---|---|---|" + "---|" * len(CHECKS)]
        for s in r["specs"]:
            cells = []
            for ch in CHECKS:
                c = s["checks"].get(ch)
                cells.append("-" if c is None else f"{c['status']} {c['how']} {c['seconds'] or 0:.2f}s".replace("|", "/"))
            lines.append(f"| {s['name']} | {s['verdict']} | {prev_cert.get(s['name'], '?')} | {prev.get(s['name'], '?')} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout", type=float, default=8.0)
    ap.add_argument("--skip-search", action="store_true")
    ns = ap.parse_args()
    res: dict = {}
    basefile = RESULTS / "literature_baseline.json"
    if basefile.exists():
        res["baseline"] = json.loads(basefile.read_text())
    lastfile = RESULTS / "literature_previous.json"     # the results of the session before (issue 13)
    if lastfile.exists():
        last = json.loads(lastfile.read_text())
        res["last_session"] = {"note": "benchmarks/results/literature_previous.json",
                               "replay": {"specs": last.get("replay", {}).get("specs", [])},
                               "search": {"specs": last.get("search", {}).get("specs", []),
                                          "load_avg_1min_at_start": last.get("search", {}).get("load_avg_1min_at_start")}}
    if not ns.skip_search:
        res["search"] = run(["--no-proofs", "--timeout", f"{ns.timeout:g}"])
    res["replay"] = run(["--check-proofs"])
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "literature.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    (RESULTS / "literature.md").write_text(markdown(res))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
