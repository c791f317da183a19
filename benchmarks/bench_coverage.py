"""Benchmark the global coverage check.

(a) Cost: ``coverage.check_coverage`` (default 4096 jittered points per param vector)
    against the spec's numeric checks on every bundled correct spec: the numeric
    identity check ``numeric.check_identity`` (4096 QMC points + mpmath) alone, and all
    of the numeric checks ``isval prove`` can run for the spec (identity, RQMC
    normalisation, numeric inverse round trip).  Goal: coverage adds <= 2x.  Each time
    is the best of 3 runs after a warm-up (lambdify caches).
(b) Power: for each fold bug (specs/broken/fold_*.yaml, and the numpy implementations
    in tests/impls/folds/ against their correct specs) and each of ``SEEDS`` seeds, the
    smallest N on ``GRID`` from which coverage FAILS at every larger N of the grid
    (goal <= 2^14); the same for Pearson χ² (i.i.d. samples, 8 cells per axis) at
    p < 1e-3 (its customary level) and at p < 1e-7 (coverage's false-alarm bound per
    param vector, ``coverage.ALPHA``).  Medians and maxima over seeds.  Sample
    evaluations are counted by wrapping sample_fn (the fold-pair search, run only after
    a failure, is counted separately).
(c) Soundness: correct specs at small N (4 .. 2048), several seeds: false failures and the
    smallest tail bound seen against the failing threshold.

Writes benchmarks/results/coverage.json and coverage.md.  Run: python benchmarks/bench_coverage.py
"""
from __future__ import annotations

import importlib.util
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from isval_sym import chi2, coverage, inverse, numeric  # noqa: E402
from isval_sym.compiled import compiled  # noqa: E402
from isval_sym.derive import derive  # noqa: E402
from isval_sym.spec import load_spec  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
FOLD_IMPLS = {"concentric_swapped_branch": "concentric_disk", "quadrant_sign": "uniform_disk_polar",
              "abs_sphere": "uniform_sphere", "atan_for_atan2": "uniform_sphere_angles"}
SEEDS = range(8)
GRID = [8, 12, 16, 20, 24, 28, 32, 36, 40, 48, 56, 64, 80, 96, 112, 128, 160, 192, 224, 256, 320,
        384, 448, 512, 640, 768, 1024]
CHI2_ALPHAS = (1e-3, coverage.ALPHA)
COVERAGE_ALPHAS = (coverage.ALPHA, 1e-3)      # the default, and χ²'s customary level


class Counted:
    """sample_fn wrapper counting evaluations (rows)."""

    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, u, P):
        self.calls += len(u)
        return self.fn(u, P)


def best_of(fn, k: int = 3) -> tuple[object, float]:
    out, best = None, math.inf
    for _ in range(k):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def cost_rows() -> list[dict]:
    rows = []
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        s = load_spec(str(path))
        d = derive(s)
        numeric.check_identity(s, d)                      # warm caches (lambdify) for all
        numeric.check_normalisation(s)
        coverage.check_coverage(s, points=64)
        if s.inverse is not None:
            inverse.check_inverse_numeric(s)
        ident, t_id = best_of(lambda: numeric.check_identity(s, d))
        _, t_norm = best_of(lambda: numeric.check_normalisation(s))
        t_inv = best_of(lambda: inverse.check_inverse_numeric(s))[1] if s.inverse is not None else 0.0
        cov, t_cov = best_of(lambda: coverage.check_coverage(s))
        t_all = t_id + t_norm + t_inv
        rows.append({"spec": s.name, "identity_status": ident.status, "identity_s": round(t_id, 4),
                     "numeric_all_s": round(t_all, 4), "coverage_status": cov.status,
                     "coverage_s": round(t_cov, 4), "ratio_identity": round(t_cov / t_id, 2),
                     "ratio_numeric_all": round(t_cov / t_all, 2),
                     "param_vectors": len(cov.evidence["param_vectors"]), "regions": cov.evidence["regions"]})
    return rows


def first_failing(fails: list[bool]) -> int | None:
    """The smallest grid N from which every larger grid N fails (None if the last passes)."""
    first = None
    for N, f in zip(GRID, fails):
        if f and first is None:
            first = N
        elif not f:
            first = None
    return first


def coverage_detect(s, sample_fn, pdf_fn, seed: int, alpha: float) -> tuple[int | None, int | None, int]:
    """(first failing N, sample evaluations of the check at that N, fold-pair search evals)."""
    fails, evals, pair_evals = [], {}, {}
    for N in GRID:
        c = Counted(sample_fn)
        r = coverage.check_coverage_fns(s, c, pdf_fn, points=N, seed=seed, alpha=alpha)
        fails.append(r.status == "FAILED")
        evals[N] = N * len(r.evidence["param_vectors"])
        pair_evals[N] = c.calls - evals[N]
    first = first_failing(fails)
    return first, (evals[first] if first else None), (pair_evals[first] if first else 0)


def chi2_detect(s, sample_fn, pdf_fn, seed: int, probs: np.ndarray, theta: np.ndarray) -> dict[float, int | None]:
    pvals = [chi2.chi2_test(s, sample_fn, pdf_fn, samples=N, seed=seed, params=theta, probabilities=probs)["p_value"]
             for N in GRID]
    return {a: first_failing([p < a for p in pvals]) for a in CHI2_ALPHAS}


def _stat(values: list) -> dict:
    vals = [v if v is not None else math.inf for v in values]
    return {"median": float(np.median(vals)), "max": float(max(vals)), "all": values}


def _load_py(bug: str):
    path = ROOT / "tests" / "impls" / "folds" / f"{bug}.py"
    spec = importlib.util.spec_from_file_location(f"fold_{bug}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def power_row(label: str, kind: str, s, sample_fn, pdf_fn) -> dict:
    theta = chi2._params(s, None, 0)
    probs = chi2.expected_probabilities(s, pdf_fn, theta, cells_per_axis=8, support_points=2 ** 18, seed=0)
    ev, pairs, ch = {a: [] for a in COVERAGE_ALPHAS}, [], {a: [] for a in CHI2_ALPHAS}
    for seed in SEEDS:
        for a in COVERAGE_ALPHAS:
            first, evals, pe = coverage_detect(s, sample_fn, pdf_fn, seed, a)
            ev[a].append(evals)
            if a == coverage.ALPHA:
                pairs.append(pe)
        for a, v in chi2_detect(s, sample_fn, pdf_fn, seed, probs, theta).items():
            ch[a].append(v)
    return {"bug": label, "kind": kind, "coverage_sample_evals": _stat(ev[coverage.ALPHA]),
            "coverage": {f"{a:g}": _stat(v) for a, v in ev.items()},
            "fold_pair_search_evals_median": float(np.median(pairs)),
            "chi2": {f"{a:g}": _stat(v) for a, v in ch.items()}}


def power_rows() -> list[dict]:
    rows = []
    for path in sorted((ROOT / "specs" / "broken").glob("fold_*.yaml")):
        s = load_spec(str(path))
        rows.append(power_row(s.name, "spec", s, compiled(s).T, compiled(s).pdf))
    for bug, name in sorted(FOLD_IMPLS.items()):
        s = load_spec(str(ROOT / "specs" / f"{name}.yaml"))
        mod = _load_py(bug)
        rows.append(power_row(f"{bug} (numpy impl vs {name})", "impl", s, mod.sample, mod.pdf))
    return rows


def small_n_rows() -> dict:
    """False alarms on correct specs at small point counts, 3 seeds."""
    fails, runs, margin = [], 0, math.inf
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        s = load_spec(str(path))
        for N in (4, 8, 16, 24, 32, 64, 128, 256, 512, 1024, 2048):
            for seed in (0, 1, 2):
                r = coverage.check_coverage(s, points=N, seed=seed)
                runs += 1
                low = min(p["min_log10_p"] for p in r.evidence["per_param"])
                margin = min(margin, low - math.log10(r.evidence["tail_bound"]))
                if r.status != "VERIFIED":
                    fails.append({"spec": s.name, "points": N, "seed": seed, "message": r.message})
    return {"runs": runs, "false_failures": fails, "smallest_margin_log10": round(margin, 2)}


def _fmt(st: dict) -> str:
    med, mx = st["median"], st["max"]
    f = lambda v: "none" if math.isinf(v) else f"{v:g}"  # noqa: E731
    return f"{f(med)} ({f(mx)})"


def main() -> int:
    t0 = time.perf_counter()
    cost = cost_rows()
    power = power_rows()
    small = small_n_rows()
    r_id = [r["ratio_identity"] for r in cost]
    r_all = [r["ratio_numeric_all"] for r in cost]
    summary = {
        "cores": os.cpu_count(),
        "coverage_over_identity": {"median": float(np.median(r_id)), "max": float(np.max(r_id)),
                                   "total": round(sum(r["coverage_s"] for r in cost)
                                                  / sum(r["identity_s"] for r in cost), 2),
                                   "specs_within_2x": sum(v <= 2.0 for v in r_id)},
        "coverage_over_numeric_checks": {"median": float(np.median(r_all)), "max": float(np.max(r_all))},
        "target_ratio": 2.0, "correct_specs": len(cost),
        "correct_specs_verified": sum(r["coverage_status"] == "VERIFIED" for r in cost),
        "folds": len(power),
        "folds_detected_within_2^14": sum(r["coverage_sample_evals"]["max"] <= 2 ** 14 for r in power),
        "target_points": 2 ** 14, "alpha": coverage.ALPHA, "seeds": len(SEEDS),
        "small_n_runs": small["runs"], "small_n_false_failures": len(small["false_failures"]),
        "small_n_smallest_margin_log10": small["smallest_margin_log10"],
        "wall_seconds": round(time.perf_counter() - t0, 1),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "coverage.json").write_text(json.dumps({"summary": summary, "grid": GRID, "cost": cost,
                                                   "power": power, "small_n": small}, indent=2) + "\n")
    ci, cn = summary["coverage_over_identity"], summary["coverage_over_numeric_checks"]
    lines = ["# Coverage benchmark", "",
             f"Machine: {os.cpu_count()} cores (shared). Wall time {summary['wall_seconds']} s.", "",
             "## (a) Cost: coverage (4096 jittered points per param vector) vs the spec's numeric checks", "",
             f"Coverage / numeric identity check: median {ci['median']:.2f}, max {ci['max']:.2f}, total "
             f"{ci['total']:.2f}; within 2x on {ci['specs_within_2x']}/{len(cost)} specs. Coverage / all "
             f"numeric checks of the spec (identity + RQMC normalisation + inverse round trip): median "
             f"{cn['median']:.2f}, max {cn['max']:.2f}. Best of 3 runs each. Correct specs VERIFIED: "
             f"{summary['correct_specs_verified']}/{len(cost)}.", "",
             "| spec | identity (s) | all numeric (s) | coverage (s) | ÷ identity | ÷ all numeric | param vectors | regions |",
             "|---|---|---|---|---|---|---|---|"]
    for r in cost:
        lines.append(f"| {r['spec']} | {r['identity_s']:.3f} | {r['numeric_all_s']:.3f} | {r['coverage_s']:.3f} | "
                     f"{r['ratio_identity']} | {r['ratio_numeric_all']} | {r['param_vectors']} | {r['regions']} |")
    lines += ["", "## (b) Power: sample evaluations to detect each fold", "",
              f"Median (max) over {len(SEEDS)} seeds of the smallest N on the grid {GRID[0]}..{GRID[-1]} "
              "from which the test fails at every larger grid N. Detected within 2^14: "
              f"{summary['folds_detected_within_2^14']}/{len(power)}.", "",
              "| fold | coverage, false alarm <= 1e-7 (default) | χ², p < 1e-7 | coverage, alpha = 1e-3 | χ², p < 1e-3 |",
              "|---|---|---|---|---|"]
    a7 = f"{coverage.ALPHA:g}"
    for r in power:
        lines.append(f"| {r['bug']} | {_fmt(r['coverage'][a7])} | {_fmt(r['chi2'][a7])} | "
                     f"{_fmt(r['coverage']['0.001'])} | {_fmt(r['chi2']['0.001'])} |")
    lines += ["", "Coverage: exact Chernoff/Bernstein bounds on jittered points over ~140-4100 regions, "
              "Bonferroni at 1e-7 per param vector (rigorous given the pdf-side band). χ²: Pearson on "
              "i.i.d. samples, 8 equal-measure cells per axis, pooled to expected counts >= 5, asymptotic "
              "p-value. The fold-pair search (run only after a failure) adds a median of "
              f"{int(np.median([r['fold_pair_search_evals_median'] for r in power]))} evaluations.", "",
              "## (c) Soundness at small point counts", "",
              f"Correct specs at N = 4 .. 2048, seeds 0-2: {small['runs']} runs, "
              f"{len(small['false_failures'])} false failures; the smallest row bound stayed "
              f"10^{small['smallest_margin_log10']} above the failing threshold.", ""]
    (OUT / "coverage.md").write_text("\n".join(lines))
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
