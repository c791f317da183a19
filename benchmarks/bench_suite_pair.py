"""The test suite's CPU at two commits, measured side by side.

The host's speed drifts by tens of percent within minutes, so two suite runs one after the
other do not compare.  This clones both commits, then runs both suites *at the same time*,
each on one xdist worker (``pytest -q -n 1``) with its clone first on ``PYTHONPATH``, so both
see the same machine.  Each side's wall clock and CPU (user + system, the suite and every
process it waited for) go to ``results/suite_pair.json`` and ``.md``.

    python benchmarks/bench_suite_pair.py OLD_COMMIT [NEW_COMMIT]   # NEW defaults to HEAD
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def _clone(commit: str, where: Path) -> str:
    subprocess.run(["git", "clone", "-q", str(ROOT), str(where)], check=True)
    subprocess.run(["git", "checkout", "-q", commit], cwd=where, check=True)
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=where, check=True,
                          capture_output=True, text=True).stdout.strip()


_SIDE = """
import os, resource, subprocess, sys, time, json
t = time.monotonic()
p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "1", "-p", "no:cacheprovider"],
                   cwd=sys.argv[1], capture_output=True, text=True)
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"wall_s": round(time.monotonic() - t, 1), "user_s": round(r.ru_utime, 1),
                  "sys_s": round(r.ru_stime, 1), "returncode": p.returncode,
                  "summary": (p.stdout.strip().splitlines() or [""])[-1]}))
"""


def main(argv: list[str]) -> int:
    if not 1 <= len(argv) <= 2:
        sys.stderr.write(__doc__)
        return 2
    old, new = argv[0], argv[1] if len(argv) > 1 else "HEAD"
    with tempfile.TemporaryDirectory(prefix="isval_suite_pair_") as tmp:
        sides = {"old": (old, Path(tmp) / "old"), "new": (new, Path(tmp) / "new")}
        shas = {k: _clone(c, d) for k, (c, d) in sides.items()}
        procs = {}
        for k, (_, d) in sides.items():
            env = dict(os.environ, PYTHONPATH=str(d))
            procs[k] = subprocess.Popen([sys.executable, "-c", _SIDE, str(d)], env=env,
                                        stdout=subprocess.PIPE, text=True)
            print(f"{k}: {shas[k]} started", flush=True)
        res = {k: dict(json.loads(p.communicate()[0]), commit=shas[k]) for k, p in procs.items()}
    for r in res.values():
        r["cpu_s"] = round(r["user_s"] + r["sys_s"], 1)
    change = 100.0 * (res["new"]["cpu_s"] - res["old"]["cpu_s"]) / res["old"]["cpu_s"]
    doc = {"date": time.strftime("%Y-%m-%d %H:%M"), "load_before": os.getloadavg()[0],
           "cpu_change_percent": round(change, 1), **res}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "suite_pair.json").write_text(json.dumps(doc, indent=2) + "\n")
    lines = ["# Test suite side by side (`bench_suite_pair.py`)", "",
             f"{doc['date']}: both suites at once, `pytest -q -n 1` each.", "",
             "| side | commit | wall s | user s | sys s | CPU s | result |", "|---|---|---|---|---|---|---|"]
    for k in ("old", "new"):
        r = res[k]
        lines.append(f"| {k} | {r['commit']} | {r['wall_s']} | {r['user_s']} | {r['sys_s']} | {r['cpu_s']} "
                     f"| {r['summary']} |")
    lines += ["", f"CPU change: {change:+.1f} %", ""]
    (OUT / "suite_pair.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if all(r["returncode"] == 0 for r in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
