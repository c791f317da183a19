"""False alarms and lost detections across seeds (issue 10): the library and the tests' implementations.

1. ``isval prove specs/ --seed K --json`` for every seed K: a correct spec that does not hold is
   a false alarm; a broken spec whose expectation is not met (it stopped failing, or fails the
   wrong check) is a lost detection.
2. ``check-impl`` (batch mode, one process per seed) of the correct double implementations and
   the mutants that ``tests/test_impl.py`` lists, at every seed: a correct implementation that
   is not VERIFIED is a false alarm; a mutant not FAILED by each of its named checks is a lost
   detection.

Writes benchmarks/results/seeds.json and benchmarks/results/seeds.md.

    python benchmarks/bench_seeds.py [--seeds 8] [--points 4096]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from isval_sym.batch import check_manifest  # noqa: E402
from isval_sym.manifest import Entry  # noqa: E402
from test_impl import CORRECT, IMPLS, MUT, MUTANTS, SPECS  # noqa: E402

RESULTS = os.path.join(ROOT, "benchmarks", "results")


def prove_seed(seed: int) -> dict:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "isval_sym", "prove", "specs/", "--seed", str(seed), "--json"],
                         cwd=ROOT, capture_output=True, text=True)
    doc = json.loads(out.stdout)
    false_alarms, lost = [], []
    for r in doc["results"]:
        expect = r.get("expect") or {}
        broken = expect.get("verdict") == "FAILED"
        if not r.get("expectation_met", False):
            (lost if broken else false_alarms).append(f"{r['path']}: {r['verdict']}")
    return {"seed": seed, "exit_code": out.returncode, "specs": len(doc["results"]),
            "false_alarms": false_alarms, "lost_detections": lost, "seconds": time.perf_counter() - t0}


def impl_seed(seed: int, points: int) -> dict:
    entries = [Entry(spec=str(SPECS / f"{s}.yaml"), name=f, points=points, seed=seed,
                     precision="float32" if flt else "auto",
                     **{"py" if f.endswith(".py") else "c": str(IMPLS / f)})
               for s, f, flt in CORRECT]
    entries += [Entry(spec=str(SPECS / f"{s}.yaml"), name=f, points=points, seed=seed,
                      **{"py" if f.endswith(".py") else "c": str(MUT / f)})
                for s, f, _, _ in MUTANTS]
    t0 = time.perf_counter()
    reports = check_manifest(entries, cache=None, jobs=2)
    want = {f: fails for _, f, fails, _ in MUTANTS}
    false_alarms, lost = [], []
    for rep in reports:
        st = {c.check: c.status for c in rep.checks}
        if rep.name in want:
            missing = sorted(c for c in want[rep.name] if st.get(c) != "FAILED")
            if rep.verdict != "FAILED" or missing:
                lost.append(f"{rep.name}: {rep.verdict}, not FAILED: {missing}")
        elif rep.verdict != "VERIFIED":
            false_alarms.append(f"{rep.name}: {rep.verdict} {st}")
    return {"seed": seed, "correct": len(CORRECT), "mutants": len(MUTANTS), "false_alarms": false_alarms,
            "lost_detections": lost, "seconds": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--points", type=int, default=4096)
    args = ap.parse_args()
    prove = [prove_seed(k) for k in range(args.seeds)]
    impl = [impl_seed(k, args.points) for k in range(args.seeds)]
    doc = {"seeds": args.seeds, "points": args.points, "prove": prove, "check_impl": impl}
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "seeds.json"), "w") as fh:
        json.dump(doc, fh, indent=1)
    lines = ["# False alarms and lost detections across seeds", "",
             f"`isval prove specs/` and check-impl of the tests' implementations at seeds 0..{args.seeds - 1}.", "",
             "| part | seed | checked | false alarms | lost detections | seconds |", "|---|---|---|---|---|---|"]
    for p in prove:
        lines.append(f"| prove specs/ | {p['seed']} | {p['specs']} specs | {len(p['false_alarms'])} | "
                     f"{len(p['lost_detections'])} | {p['seconds']:.0f} |")
    for r in impl:
        lines.append(f"| check-impl | {r['seed']} | {r['correct']} correct + {r['mutants']} mutants | "
                     f"{len(r['false_alarms'])} | {len(r['lost_detections'])} | {r['seconds']:.0f} |")
    details = [x for p in prove + impl for x in p["false_alarms"] + p["lost_detections"]]
    if details:
        lines += ["", "Findings:", ""] + [f"- {d}" for d in details]
    with open(os.path.join(RESULTS, "seeds.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if not details else 1


if __name__ == "__main__":
    sys.exit(main())
