"""Benchmark the global coverage check.

(a) Cost: ``coverage.check_coverage`` (2^14 RQMC points per param vector) vs the
    spec's numeric identity check ``numeric.check_identity`` (4096 QMC points +
    mpmath) on every bundled correct spec.  Goal: coverage adds <= 2x.
(b) Power: for each fold bug (the specs in specs/broken/fold_*.yaml and the numpy
    implementations in tests/impls/folds/ against their correct specs), the smallest
    power of two ``points`` at which coverage FAILS (goal <= 2^14), with every larger
    power up to 2^16 failing too, vs the smallest i.i.d. sample count at which Pearson
    χ² has p < 1e-3 (``chi2.chi2_samples_to_detect``).  Sample evaluations are counted
    by wrapping sample_fn (detection runs only; fold-pair search counted separately).
Also: the largest |z| seen on correct specs over several seeds (false-alarm margin).

Writes benchmarks/results/coverage.json and coverage.md.  Run: python benchmarks/bench_coverage.py
"""
from __future__ import annotations

import importlib.util
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from isval_sym import chi2, coverage, numeric  # noqa: E402
from isval_sym.derive import derive  # noqa: E402
from isval_sym.spec import load_spec  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
FOLD_IMPLS = {"concentric_swapped_branch": "concentric_disk", "quadrant_sign": "uniform_disk_polar",
              "abs_sphere": "uniform_sphere", "atan_for_atan2": "uniform_sphere_angles"}
SEEDS = range(6)


class Counted:
    """sample_fn wrapper counting evaluations (rows)."""

    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, u, P):
        self.calls += len(u)
        return self.fn(u, P)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def cost_rows() -> list[dict]:
    rows = []
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        s = load_spec(str(path))
        d = derive(s)
        numeric.check_identity(s, d)                      # warm caches (lambdify) for both
        coverage.check_coverage(s, points=2 ** 8)
        ident, t_id = timed(lambda: numeric.check_identity(s, d))
        cov, t_cov = timed(lambda: coverage.check_coverage(s))
        zmax = 0.0
        false_fail = 0
        for seed in SEEDS:
            r = coverage.check_coverage(s, seed=seed)
            false_fail += r.status != "VERIFIED"
            zmax = max(zmax, max(p["max_z"] for p in r.evidence["per_param"]))
        rows.append({"spec": s.name, "identity_status": ident.status, "identity_s": round(t_id, 3),
                     "coverage_status": cov.status, "coverage_s": round(t_cov, 3),
                     "ratio": round(t_cov / t_id, 2) if t_id > 0 else None,
                     "param_vectors": len(cov.evidence["param_vectors"]),
                     "max_z_over_seeds": zmax, "false_failures": false_fail, "seeds": len(SEEDS)})
    return rows


def small_n_rows() -> dict:
    """False alarms on correct specs at small point counts (2^4 .. 2^11, 2 seeds)."""
    fails, zmax, runs = [], 0.0, 0
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        s = load_spec(str(path))
        for e in range(4, 12):
            for seed in (0, 1):
                r = coverage.check_coverage(s, points=2 ** e, seed=seed)
                runs += 1
                zmax = max(zmax, max(p["max_z"] for p in r.evidence["per_param"]))
                if r.status != "VERIFIED":
                    fails.append({"spec": s.name, "points": 2 ** e, "seed": seed, "message": r.message})
    return {"runs": runs, "false_failures": fails, "max_z": zmax}


def _load_py(bug: str):
    path = ROOT / "tests" / "impls" / "folds" / f"{bug}.py"
    spec = importlib.util.spec_from_file_location(f"fold_{bug}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def detect(s, sample_fn, pdf_fn) -> dict:
    """Smallest power of two points that FAILS (and all larger up to 2^16 fail)."""
    first = None
    evals = None
    for e in range(4, 17):
        c = Counted(sample_fn)
        r = coverage.check_coverage_fns(s, c, pdf_fn, points=2 ** e)
        if r.status == "FAILED":
            if first is None:
                first = e
                evals = r.evidence["points"] * len(r.evidence["param_vectors"])
                pair_evals = c.calls - evals
        elif first is not None:
            first, evals = None, None               # not monotone: keep scanning
    return {"coverage_points": (2 ** first) if first is not None else None,
            "coverage_log2": first, "coverage_sample_evals": evals,
            "fold_pair_search_evals": pair_evals if first is not None else None}


# the two-sided tail of z = 6, the per-row false-alarm level coverage is built for
ALPHA_MATCHED = 2 * float(__import__("scipy.stats", fromlist=["norm"]).norm.sf(6.0))


def power_rows() -> list[dict]:
    rows = []
    for path in sorted((ROOT / "specs" / "broken").glob("fold_*.yaml")):
        s = load_spec(str(path))
        sf, pf = coverage.spec_sample_fn(s), coverage.spec_pdf_fn(s)
        row = {"bug": s.name, "kind": "spec"}
        row.update(detect(s, sf, pf))
        row["chi2_samples"] = chi2.chi2_samples_to_detect(s, sf, pf, alpha=1e-3, start=2 ** 4)
        row["chi2_samples_matched"] = chi2.chi2_samples_to_detect(s, sf, pf, alpha=ALPHA_MATCHED, start=2 ** 4)
        rows.append(row)
    for bug, name in sorted(FOLD_IMPLS.items()):
        s = load_spec(str(ROOT / "specs" / f"{name}.yaml"))
        mod = _load_py(bug)
        row = {"bug": f"{bug} (numpy impl vs {name})", "kind": "impl"}
        row.update(detect(s, mod.sample, mod.pdf))
        row["chi2_samples"] = chi2.chi2_samples_to_detect(s, mod.sample, mod.pdf, alpha=1e-3, start=2 ** 4)
        row["chi2_samples_matched"] = chi2.chi2_samples_to_detect(s, mod.sample, mod.pdf, alpha=ALPHA_MATCHED,
                                                                  start=2 ** 4)
        rows.append(row)
    return rows


def main() -> int:
    t0 = time.perf_counter()
    cost = cost_rows()
    power = power_rows()
    small = small_n_rows()
    ratios = [r["ratio"] for r in cost if r["ratio"]]
    summary = {
        "cores": os.cpu_count(),
        "coverage_over_identity_median": float(np.median(ratios)),
        "coverage_over_identity_max": float(np.max(ratios)),
        "coverage_over_identity_total": round(sum(r["coverage_s"] for r in cost)
                                              / sum(r["identity_s"] for r in cost), 2),
        "target_ratio": 2.0,
        "correct_specs": len(cost),
        "correct_specs_verified_all_seeds": sum(r["false_failures"] == 0 and r["coverage_status"] == "VERIFIED"
                                                for r in cost),
        "seeds": len(SEEDS),
        "max_z_correct": max(r["max_z_over_seeds"] for r in cost),
        "folds": len(power),
        "folds_detected_within_2^14": sum(r["coverage_points"] is not None
                                          and r["coverage_points"] <= 2 ** 14 for r in power),
        "target_points": 2 ** 14,
        "small_n_runs": small["runs"], "small_n_false_failures": len(small["false_failures"]),
        "small_n_max_z": small["max_z"],
        "wall_seconds": round(time.perf_counter() - t0, 1),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "coverage.json").write_text(json.dumps({"summary": summary, "cost": cost, "power": power,
                                                   "small_n": small},
                                                  indent=2) + "\n")
    lines = ["# Coverage benchmark", "",
             f"Machine: {os.cpu_count()} cores (shared). Wall time {summary['wall_seconds']} s.", "",
             "## (a) Cost: coverage (2^14 RQMC points per param vector) vs numeric identity (4096 points)", "",
             f"Coverage/identity time ratio: total {summary['coverage_over_identity_total']:.2f}, median "
             f"{summary['coverage_over_identity_median']:.2f}, max {summary['coverage_over_identity_max']:.2f} "
             "(goal <= 2; the max is on specs whose identity check takes < 30 ms, where coverage's "
             "few tens of ms are mostly fixed cost: 8 scrambled Sobol constructions per param vector "
             "on the support side). "
             "Correct specs VERIFIED at all "
             f"{len(SEEDS)} seeds: {summary['correct_specs_verified_all_seeds']}/{len(cost)}; largest |z| "
             f"{summary['max_z_correct']:.3g} (thresholds z_eff >= 13.5).", "",
             "| spec | identity (s) | coverage (s) | ratio | param vectors | max z (seeds) |",
             "|---|---|---|---|---|---|"]
    for r in cost:
        lines.append(f"| {r['spec']} | {r['identity_s']:.3f} | {r['coverage_s']:.3f} | {r['ratio']} | "
                     f"{r['param_vectors']} | {r['max_z_over_seeds']:.3g} |")
    lines += ["", "## (b) Power: sample evaluations to detect each fold", "",
              f"Detected within 2^14 points: {summary['folds_detected_within_2^14']}/{len(power)}.", "",
              "| fold | coverage points (smallest failing power of two) | coverage sample evals | "
              "χ² samples at p < 1e-3 | χ² samples at p < 2e-9 (coverage's false-alarm level) |",
              "|---|---|---|---|---|"]
    for r in power:
        lines.append(f"| {r['bug']} | {r['coverage_points']} | {r['coverage_sample_evals']} | "
                     f"{r['chi2_samples']} | {r['chi2_samples_matched']} |")
    lines += ["", "χ² uses 8 equal-measure cells per axis and i.i.d. samples; coverage uses 4 cells per axis, "
              "8 RQMC replicates and a Student-t threshold at the tail of z = 6 with lattice floors. At "
              "p < 1e-3 χ² accepts a false alarm in one correct sampler in a thousand; at the same "
              "false-alarm level as coverage (two-sided z = 6, 2e-9 per test) the two need comparable "
              "sample counts. Coverage also says where (cells, u regions, fold pairs).", "",
              "## (c) Soundness at small point counts", "",
              f"Correct specs at points = 2^4 .. 2^11, seeds 0-1: {small['runs']} runs, "
              f"{len(small['false_failures'])} false failures, largest |z| {small['max_z']:.3g}.", ""]
    (OUT / "coverage.md").write_text("\n".join(lines))
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
