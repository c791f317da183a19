"""Benchmark: the same verdicts on a busy machine (issue 12).

Runs ``isval prove specs/ specs/broken/ --json`` once without extra load ("idle":
approximate on a shared machine) and three times with two busy processes (pure CPU
burners, each bounded in time and killed afterwards) started beside it, and compares
every spec's verdict with the idle run.  Also times the library, ``isval prove specs/*.yaml``,
with the committed proof certificates present (target: <= 15 s wall), and every bundled spec.

Targets: identical verdicts in all three loaded runs; >= 15 of the library's correct specs
PROVED (the issue's 15/19; the library has 21 now).
Writes benchmarks/results/load.json and load.md.

Run: python benchmarks/bench_load.py [--runs 3] [--no-proofs]
  --no-proofs  ignore the certificates (measures the bare search under load instead)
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

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
BURN_MAX_S = 1800          # a burner stops on its own after this, whatever happens to this script
BURNER = f"import time\nt = time.monotonic() + {BURN_MAX_S}\nwhile time.monotonic() < t:\n    pass\n"


CPU = {"last": 0.0}   # CPU seconds (user + system, all processes of the run) of the last prove()


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def prove(paths: list[str], extra: list[str]) -> tuple[float, dict[str, str], int]:
    """(wall seconds, {path: verdict}, exit code) of one ``isval prove`` run (its CPU time in CPU)."""
    c0 = _children_cpu()
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove", *paths, "--json", "--quiet", *extra],
                         cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    CPU["last"] = _children_cpu() - c0   # the burners are reaped after this, so not counted
    doc = json.loads(res.stdout)
    return wall, {r["path"]: r["verdict"] for r in doc["results"]}, res.returncode


def start_burners(n: int = 2) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", BURNER]) for _ in range(n)]


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        p.kill()
    for p in procs:
        p.wait()


def proved_correct(verdicts: dict[str, str]) -> int:
    return sum(v == "PROVED" for p, v in verdicts.items() if "/broken/" not in p.replace(os.sep, "/"))


def library(verdicts: dict[str, str]) -> dict[str, str]:
    """The library proper: the specs directly in specs/ (the issue's "19 correct specs", now 21)."""
    return {p: v for p, v in verdicts.items() if Path(p).parent == Path("specs")}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--no-proofs", action="store_true")
    ns = ap.parse_args()
    extra = ["--no-proofs"] if ns.no_proofs else []
    paths = ["specs/", "specs/broken/"]
    load0 = os.getloadavg()[0]
    idle_wall, idle, _ = prove(paths, extra)
    idle_cpu = CPU["last"]
    tops = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "specs").glob("*.yaml"))
    lib_wall, lib, _ = prove(tops, extra)
    lib_cpu = CPU["last"]
    all_wall, _, _ = prove(["specs/"], extra)
    all_cpu = CPU["last"]
    runs = []
    for _ in range(ns.runs):
        burners = start_burners()
        try:
            wall, verdicts, code = prove(paths, extra)
        finally:
            stop(burners)
        diff = {p: {"idle": idle.get(p), "loaded": v} for p, v in verdicts.items() if idle.get(p) != v}
        runs.append({"wall_seconds": round(wall, 1), "cpu_seconds": round(CPU["last"], 1),
                     "load_average_after": round(os.getloadavg()[0], 1), "exit_code": code, "proved_correct": proved_correct(verdicts),
                     "library_proved": proved_correct(library(verdicts)), "differences": diff})
    summary = {
        "certificates": not ns.no_proofs, "cores": os.cpu_count(),
        "idle_wall_seconds": round(idle_wall, 1), "idle_cpu_seconds": round(idle_cpu, 1),
        "load_average_at_start": round(load0, 1), "idle_proved_correct": proved_correct(idle),
        "correct_specs": sum("/broken/" not in p for p in idle), "specs": len(idle),
        "library_specs": len(lib), "library_proved": proved_correct(library(idle)),
        "library_wall_seconds": round(lib_wall, 1), "library_cpu_seconds": round(lib_cpu, 1),
        "library_target_seconds": 15,
        "all_specs_wall_seconds": round(all_wall, 1), "all_specs_cpu_seconds": round(all_cpu, 1),
        "loaded_runs": runs,
        "all_loaded_runs_match_idle": all(not r["differences"] for r in runs),
        "min_library_proved": min([proved_correct(library(idle))] + [r["library_proved"] for r in runs]),
        "target_library_proved": 15,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    name = "load" if not ns.no_proofs else "load_no_proofs"
    (OUT / f"{name}.json").write_text(json.dumps({"summary": summary, "idle_verdicts": idle}, indent=2,
                                                 sort_keys=True) + "\n")
    lines = [f"# isval prove under load ({'with' if not ns.no_proofs else 'without'} proof certificates)", "",
             f"{summary['specs']} specs, {os.cpu_count()} cores, two CPU burners beside each loaded run. "
             "'Idle' is the same machine without the burners (other work may be running: load average "
             f"{summary['load_average_at_start']} at the start). CPU = user + system seconds of the "
             "`isval` run and its children.", "",
             "| run | wall (s) | CPU (s) | PROVED (correct specs) | PROVED (library, specs/*.yaml) | verdicts differing from idle |",
             "|---|---|---|---|---|---|",
             f"| idle | {summary['idle_wall_seconds']} | {summary['idle_cpu_seconds']} | "
             f"{summary['idle_proved_correct']}/{summary['correct_specs']} | "
             f"{summary['library_proved']}/{summary['library_specs']} | - |"]
    for i, r in enumerate(runs, 1):
        d = ", ".join(f"{Path(p).stem}: {x['idle']} -> {x['loaded']}"
                      for p, x in r["differences"].items()) or "none"
        lines.append(f"| loaded {i} | {r['wall_seconds']} | {r['cpu_seconds']} | "
                     f"{r['proved_correct']}/{summary['correct_specs']} | "
                     f"{r['library_proved']}/{summary['library_specs']} | {d} |")
    lines += ["", f"`isval prove specs/*.yaml` (the library, {summary['library_specs']} specs, no burners): "
              f"{summary['library_wall_seconds']} s wall, {summary['library_cpu_seconds']} s CPU ("
              + ("target <= 15 s wall with certificates on an idle 2-core machine" if not ns.no_proofs else
                 "the bare search, certificates ignored: the 15 s target is for the run with them")
              + "). `isval prove specs/` (every bundled spec, "
              f"literature, mixtures and broken ones included): {summary['all_specs_wall_seconds']} s wall, "
              f"{summary['all_specs_cpu_seconds']} s CPU.", ""]
    (OUT / f"{name}.md").write_text("\n".join(lines))
    print("\n".join(lines))
    ok = summary["all_loaded_runs_match_idle"] and summary["min_library_proved"] >= 15
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
