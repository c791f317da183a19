"""False-alarm and detection rates of check-impl on the float32 corpus (issue 10).

Corpus (tests/float32_corpus.py): the float32 numpy twin (``sample_f32``/``pdf_f32``,
precision auto from the returned dtype) and the float32 C reference (the generated
header's ``_f`` functions, C float ABI) of every bundled spec, and the float32 mutants
(each with the check its bug belongs to).  Every item is checked at ``--seeds`` seeds
with the corpus' reduced point counts.

- false-alarm rate: correct runs that are not VERIFIED in every check / correct runs;
- detection rate: mutant runs FAILED with the named check / mutant runs.

Also the same correct corpus judged at the float64 model (``--precision float64``, i.e.
what check-impl did before the precision model), as the baseline.  Writes
benchmarks/results/float32.json and benchmarks/results/float32.md.

    python benchmarks/bench_float32.py [--seeds 8] [--jobs 2] [--no-baseline]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

import float32_corpus as corpus  # noqa: E402


def _cpu() -> float:
    r, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-baseline", action="store_true")
    ns = ap.parse_args()
    t0, c0 = time.perf_counter(), _cpu()
    correct, mutants = corpus.correct(), corpus.mutants()
    libs: dict = {}
    alarms, missed = [], []
    n_correct = n_mut = n_det = 0
    per_check: dict[str, int] = {}
    try:
        for seed in range(ns.seeds):
            reps = corpus.run(correct + mutants, seed=seed, jobs=ns.jobs, libs=libs)
            for it, rep in zip(correct + mutants, reps):
                if it.fails:
                    n_mut += 1
                    if corpus.detected(it, rep):
                        n_det += 1
                    else:
                        missed.append({"item": it.name, "seed": seed, "check": it.fails,
                                       "checks": {str(c.check): str(c.status) for c in rep.checks}})
                else:
                    n_correct += 1
                    bad = corpus.false_alarms(it, rep)
                    if bad:
                        alarms.append({"item": it.name, "seed": seed, "problems": bad})
                        for b in bad:
                            per_check[b.split("=")[0]] = per_check.get(b.split("=")[0], 0) + 1
        baseline = None
        if not ns.no_baseline:
            as64 = [dataclasses.replace(i, precision="float64") for i in correct if i.py]
            reps = corpus.run(as64, seed=0, jobs=ns.jobs, libs=libs)
            fails = [(i.name, corpus.false_alarms(i, r)) for i, r in zip(as64, reps)]
            baseline = {"runs": len(as64), "not_verified": sum(bool(b) for _, b in fails),
                        "examples": [{"item": n, "problems": b} for n, b in fails if b][:8]}
    finally:
        corpus.cleanup(libs)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    doc = {"seeds": ns.seeds, "point_counts": corpus.POINTS,
           "correct_items": len(correct), "mutant_items": len(mutants),
           "correct_runs": n_correct, "false_alarms": len(alarms),
           "false_alarm_rate": len(alarms) / max(1, n_correct), "false_alarm_details": alarms,
           "false_alarms_by_check": per_check,
           "mutant_runs": n_mut, "detected": n_det, "detection_rate": n_det / max(1, n_mut),
           "missed": missed, "baseline_float64_model_on_float32_numpy": baseline,
           "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
           "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"}
    out = os.path.join(ROOT, "benchmarks", "results")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "float32.json"), "w") as fh:
        json.dump(doc, fh, indent=2, sort_keys=True)
        fh.write("\n")
    lines = ["# float32 corpus: false alarms and detection (benchmarks/bench_float32.py)", "",
             f"{len(correct)} correct float32 implementations (numpy twin + C float reference of "
             f"{len(correct) // 2} bundled specs) and {len(mutants)} float32 mutants, {ns.seeds} seeds, "
             f"point counts {corpus.POINTS}.", "",
             "| measure | value |", "|---|---|",
             f"| false alarms (correct runs not VERIFIED in every check) | {len(alarms)}/{n_correct} "
             f"({doc['false_alarm_rate']:.2%}) |",
             f"| detection (mutant runs FAILED by the named check) | {n_det}/{n_mut} "
             f"({doc['detection_rate']:.2%}) |"]
    if baseline:
        lines.append(f"| baseline: float32 numpy twins judged by the float64 model (before issue 10) | "
                     f"{baseline['not_verified']}/{baseline['runs']} not VERIFIED |")
    lines += [f"| wall / CPU | {wall:.0f} s / {cpu:.0f} s ({doc['machine']}, shared) |", ""]
    with open(os.path.join(out, "float32.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))
    return 0 if not alarms and n_det == n_mut else 1


if __name__ == "__main__":
    sys.exit(main())
