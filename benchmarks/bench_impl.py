"""Benchmark ``check_impl``: a C implementation at 2^14 points (compile included) and a numpy one.

Goal: < 2 s wall per C check (compile + worker start + all checks).  Writes
benchmarks/results/impl.json and impl.md.  Run: ``python benchmarks/bench_impl.py``.
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from isval_sym.impl import check_impl  # noqa: E402
from isval_sym.isolate import compile_c  # noqa: E402

POINTS = 2 ** 14
REPEATS = 3
GOAL_S = 2.0
CASES = [
    ("ggx_isotropic", "c", "ggx_isotropic.c", False),
    ("ggx_isotropic", "c", "ggx_isotropic_f.c", True),
    ("cosine_hemisphere", "c", "cosine_hemisphere.c", False),
    ("ggx_isotropic", "py", "ggx_isotropic.py", False),
    ("cosine_hemisphere", "py", "cosine_hemisphere.py", False),
]


def one(spec: str, kind: str, fname: str, flt: bool) -> dict:
    impl = str(ROOT / "tests" / "impls" / fname)
    kw = {kind: impl, "use_float": flt, "points": POINTS, "seed": 0}
    runs = []
    rep = None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        rep = check_impl(str(ROOT / "specs" / f"{spec}.yaml"), **kw)
        runs.append(time.perf_counter() - t0)
    assert rep is not None
    row = {"spec": spec, "impl": f"tests/impls/{fname}", "kind": kind, "float": flt,
           "points": POINTS, "verdict": rep.verdict, "seconds_median": round(statistics.median(runs), 3),
           "seconds_all": [round(r, 3) for r in runs],
           "checks": {c.check: {"status": c.status, "seconds": round(c.seconds, 3)} for c in rep.checks}}
    if kind == "c":
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            compile_c(impl, {"sample": f"{spec}_sample", "pdf": f"{spec}_pdf"}, flt, d)
            row["compile_seconds"] = round(time.perf_counter() - t0, 3)
    row["meets_goal"] = row["seconds_median"] < GOAL_S
    return row


def main() -> int:
    rows = [one(*c) for c in CASES]
    out = {"benchmark": "check_impl end to end (compile, isolated worker, all checks)",
           "points": POINTS, "repeats": REPEATS, "goal_seconds": GOAL_S,
           "machine": {"python": platform.python_version(), "platform": platform.platform(),
                       "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2)},
           "results": rows}
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    (res / "impl.json").write_text(json.dumps(out, indent=2) + "\n")
    lines = ["# check_impl benchmark", "",
             f"{POINTS} points, median of {REPEATS} runs, compile included for C; goal < {GOAL_S} s. "
             f"Machine: {os.cpu_count()} CPUs, 1-min load average {os.getloadavg()[0]:.1f} "
             "(shared with other jobs: wall times scale with the load).", "",
             "| spec | implementation | verdict | wall s (median) | compile s | slowest check | goal |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        slow = max(r["checks"].items(), key=lambda kv: kv[1]["seconds"])
        lines.append(f"| {r['spec']} | {r['impl']}{' (float)' if r['float'] else ''} | {r['verdict']} | "
                     f"{r['seconds_median']} | {r.get('compile_seconds', '-')} | "
                     f"{slow[0]} {slow[1]['seconds']} s | {'yes' if r['meets_goal'] else 'NO'} |")
    (res / "impl.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
