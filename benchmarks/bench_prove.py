"""Benchmark ``isval prove specs/`` over the bundled library.

Targets (issue 2): whole library <= 120 s wall on a 2-core machine with default
budgets; >= 75% of the correct specs PROVED symbolically; every broken spec
FAILED with a region.  Issue 12: with the committed certificates, ``isval prove specs/``
<= 15 s wall (idle 2 cores).  Wall time depends on what else runs, so the run also records
its CPU seconds (this process's waited-for descendants: the CLI, its workers and every
child they fork) and the load average before it; idle wall is about CPU / cores.
Writes benchmarks/results/prove.json and prove.md.

Run: python benchmarks/bench_prove.py
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def _children_cpu() -> tuple[float, float]:
    """(user, system) CPU seconds of this process's waited-for descendants."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime, ru.ru_stime


def main() -> int:
    load_before = os.getloadavg()[0]
    c0, t0 = _children_cpu(), time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove", "specs", "--json", "--quiet"],
                         cwd=ROOT, capture_output=True, text=True)
    c1 = _children_cpu()
    wall, user, system = time.perf_counter() - t0, c1[0] - c0[0], c1[1] - c0[1]
    cpu = user + system
    load_after = os.getloadavg()[0]
    doc = json.loads(res.stdout)
    states = [c.get("evidence", {}).get("certificate") for r in doc["results"] for c in r["checks"]]
    rows = []
    for r in doc["results"]:
        by = {c["check"]: c for c in r["checks"]}
        broken = "/broken/" in r["path"].replace(os.sep, "/")
        failed = [c for c in r["checks"] if c["status"] == "FAILED"]
        has_region = any(c.get("where") and (c["where"].get("bbox") or c["where"].get("constant_ratio")
                                             or c["where"].get("over_covered") or c["where"].get("under_covered"))
                         for c in failed)
        rows.append({"spec": r["name"], "path": r["path"], "broken": broken, "verdict": r["verdict"],
                     "identity": by.get("identity", {}).get("status"),
                     "failed_checks": [c["check"] for c in failed], "region_reported": has_region,
                     "expectation_met": r["expectation_met"], "seconds": r["seconds"]})
    correct = [r for r in rows if not r["broken"]]
    broken = [r for r in rows if r["broken"]]
    summary = {
        "wall_seconds": round(wall, 1), "target_wall_seconds": 120, "cores": os.cpu_count(),
        "exit_code": res.returncode,
        "correct_specs": len(correct),
        "identity_proved_symbolically": sum(r["identity"] == "PROVED" for r in correct),
        "overall_proved": sum(r["verdict"] == "PROVED" for r in correct),
        "correct_holding": sum(r["verdict"] in ("PROVED", "VERIFIED") for r in correct),
        "broken_specs": len(broken),
        "broken_failed": sum(r["verdict"] == "FAILED" for r in broken),
        "broken_failed_with_region": sum(r["verdict"] == "FAILED" and r["region_reported"] for r in broken),
        "expectations_met": sum(bool(r["expectation_met"]) for r in rows),
        "with_certificates": {
            "specs": len(rows), "wall_seconds": round(wall, 1), "cpu_seconds": round(cpu, 1),
            "idle_wall_estimate_seconds": round(cpu / max(1, os.cpu_count() or 1), 1),
            "cpu_user_seconds": round(user, 1), "cpu_system_seconds": round(system, 1),
            "target_wall_seconds": 15, "load_average_before": round(load_before, 2),
            "load_average_after": round(load_after, 2),
            "checks_replayed": states.count("replayed"),
            "certificate_failed_to_replay": states.count("failed to replay"),
        },
    }
    summary["identity_proved_fraction"] = round(summary["identity_proved_symbolically"] / max(1, len(correct)), 3)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "prove.json").write_text(json.dumps({"summary": summary, "specs": rows}, indent=2) + "\n")
    lines = ["| spec | verdict | identity | failed checks | time (s) |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {'broken/' if r['broken'] else ''}{r['spec']} | {r['verdict']} | {r['identity']} | "
                     f"{', '.join(r['failed_checks']) or '-'} | {r['seconds']:.1f} |")
    md = (f"`isval prove specs/`: {summary['wall_seconds']} s wall on {summary['cores']} cores "
          f"(target <= 120 s); identity PROVED symbolically for {summary['identity_proved_symbolically']}/"
          f"{len(correct)} correct specs ({summary['identity_proved_fraction']:.0%}, target >= 75%), "
          f"overall PROVED (identity + sign + normalisation + inverse) for {summary['overall_proved']}/"
          f"{len(correct)}; broken specs FAILED: {summary['broken_failed']}/{len(broken)} "
          f"({summary['broken_failed_with_region']} with a region or ratio).\n\n"
          f"With certificates ({summary['with_certificates']['checks_replayed']} checks replayed, "
          f"{summary['with_certificates']['certificate_failed_to_replay']} failed to replay): "
          f"{summary['with_certificates']['cpu_seconds']} s CPU, {summary['wall_seconds']} s wall at load average "
          f"{summary['with_certificates']['load_average_before']}-{summary['with_certificates']['load_average_after']} "
          f"(before-after; idle estimate CPU/cores "
          f"{summary['with_certificates']['idle_wall_estimate_seconds']} s; target <= 15 s wall).\n\n"
          + "\n".join(lines) + "\n")
    (OUT / "prove.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
