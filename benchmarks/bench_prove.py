"""Benchmark ``isval prove specs/`` over the bundled library.

Targets (issue 2): whole library <= 120 s wall on a 2-core machine with default
budgets; >= 75% of the correct specs PROVED symbolically; every broken spec
FAILED with a region.  Writes benchmarks/results/prove.json and prove.md.

Run: python benchmarks/bench_prove.py
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def main() -> int:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove", "specs", "--json", "--quiet"],
                         cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    doc = json.loads(res.stdout)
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
          f"({summary['broken_failed_with_region']} with a region or ratio).\n\n" + "\n".join(lines) + "\n")
    (OUT / "prove.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
