"""Benchmark batch mode: ``isval check-impl --manifest`` over 50 implementations.

The manifest: the generated C reference of each of the 19 bundled correct specs
(``generated/c/NAME.h`` behind a small wrapper exposing the check-impl ABI,
``templates/ref_wrapper.c.in``), in double and in float (38 entries), plus the C
mutants of ``tests/impls/mutants`` (the 8 whose expected failing checks
``tests/test_impl.py`` states) and the 4 C folds of ``tests/impls/folds``, each with
``expect: FAILED`` at its check (12 entries).

Measured:
- cold and warm wall time of the whole run, each in a fresh ``python`` process (import
  included), cold with an empty ``$ISVAL_CACHE_DIR``, warm with the one cold filled;
- the phases (import, spec loading, parallel compilation, checks) and per entry the
  fixed part (worker start, reference, report) vs the checks (per-point work);
- the same verdicts and per-check statuses as one-at-a-time ``check_impl`` runs
  (``manifest.check_entry``, one call per entry, no sharing) on a subset, and the wall
  time of a few separate ``isval check-impl`` processes for comparison;
- sample/pdf evaluations (rows passed to the user's code) per check, on that subset and
  (``cpu_split``) on every entry, with the CPU seconds by part of a warm run in one process;
- detection power: every mutant fails every check ``tests/test_impl.py`` requires.

Goals (issue 15): cold <= 25 s, warm <= 15 s wall on this 2-core machine.
Writes benchmarks/results/batch.json and batch.md.  Run: ``python benchmarks/bench_batch.py``.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
TEMPLATE = ROOT / "benchmarks" / "templates" / "ref_wrapper.c.in"
GOAL_COLD_S, GOAL_WARM_S = 25.0, 15.0
BEFORE = ("Before the issue-15 speed-ups (commit 4fcd04a: normalisation at 2^14 points x 16 replicates per "
          "param vector with one pdf call per replicate, spec side recomputed per entry, threads, no library cache): "
          "idle machine 34.9 s cold / 38.2 s warm wall, 56.6 / 62.1 s CPU; the same code at load 8-10 beside this "
          "run's: 58.8 / 57.7 s CPU (141 / 148 s wall).")

BEFORE_FORK = ("Before the fork server (commit c0487c0, each worker an interpreter start + numpy import, "
               "~0.16 CPU s): cold 19.78 s / 35.66 CPU s, warm 15.71 s / 28.58 CPU s wall at load 1.5; isolated "
               "workers 14.73 CPU s of the warm run's.")

# (spec, file, checks that must fail): as tests/test_impl.py MUTANTS (C only); folds fail coverage
MUTANTS = [
    ("concentric_disk", "mutants/concentric_branch_bug.c", ["self-consistency", "coverage"]),
    ("uniform_sphere", "mutants/uniform_sphere_pdf101.c", ["self-consistency", "pdf-vs-reference", "normalisation"]),
    ("ggx_isotropic", "mutants/ggx_alpha_remap.c", ["self-consistency"]),
    ("uniform_cone", "mutants/uniform_cone_pdf_outside.c", ["pdf-vs-reference"]),
    ("uniform_sphere", "mutants/uniform_sphere_fold.c", ["coverage"]),
    ("ggx_anisotropic", "mutants/ggx_aniso_swapped_pdf.c", ["self-consistency", "pdf-vs-reference"]),
    ("beckmann", "mutants/beckmann_log_u.c", ["sanity"]),
    ("cosine_hemisphere", "mutants/cosine_hemisphere_area.c", ["self-consistency", "pdf-vs-reference",
                                                               "normalisation"]),
    ("concentric_disk", "folds/concentric_swapped_branch.c", ["coverage"]),
    ("uniform_disk_polar", "folds/quadrant_sign.c", ["coverage"]),
    ("uniform_sphere", "folds/abs_sphere.c", ["coverage"]),
    ("uniform_sphere_angles", "folds/atan_for_atan2.c", ["coverage"]),
]
# one-at-a-time comparison subset (entry names): double, float, mutants, folds
SUBSET = ["gen:cosine_hemisphere", "gen:cosine_hemisphere:f", "gen:ggx_anisotropic", "gen:uniform_triangle:f",
          "gen:box_muller:f", "mut:concentric_branch_bug", "mut:uniform_sphere_pdf101", "mut:beckmann_log_u",
          "mut:quadrant_sign", "mut:atan_for_atan2"]
CLI_SUBSET = ["gen:cosine_hemisphere", "gen:ggx_anisotropic:f", "mut:uniform_sphere_fold"]


def build_manifest(work: Path) -> Path:
    """Write the wrappers and the 50-entry manifest into ``work``; return the manifest path."""
    specs = sorted(p.stem for p in (ROOT / "specs").glob("*.yaml"))
    template = TEMPLATE.read_text()
    entries = []
    for name in specs:
        c = work / f"ref_{name}.c"
        c.write_text(template.replace("@NAME@", name))
        for suffix, precision in (("", "float64"), ("_f", "float32")):
            entries.append({"name": f"gen:{name}" + (":f" if suffix else ""), "spec": str(ROOT / "specs" / f"{name}.yaml"),
                            "c": str(c), "sample": f"bench_{name}_sample{suffix}", "pdf": f"bench_{name}_pdf{suffix}",
                            "precision": precision, "cflags": ["-I", str(ROOT / "generated" / "c")]})
    for spec, rel, fails in MUTANTS:
        entries.append({"name": f"mut:{Path(rel).stem}", "spec": str(ROOT / "specs" / f"{spec}.yaml"),
                        "c": str(ROOT / "tests" / "impls" / rel), "expect": {"verdict": "FAILED", "check": fails[0]}})
    path = work / "bench-manifest.yaml"
    path.write_text(json.dumps({"implementations": entries}, indent=1))   # JSON is YAML
    return path


def child(manifest: str, cache_dir: str, out: str, fork_server: bool = True) -> None:
    """One timed batch run in this (fresh) process: import, then ``Batch.run``."""
    t0 = time.perf_counter()
    sys.path.insert(0, str(ROOT))
    from isval_sym import __version__
    from isval_sym.batch import Batch
    from isval_sym.cache import ReferenceCache
    from isval_sym.manifest import load_manifest
    from isval_sym.report import exit_code, to_json
    t_import = time.perf_counter() - t0
    entries = load_manifest(manifest)
    cache = ReferenceCache(cache_dir)
    batch = Batch(cache=cache, fork_server=fork_server)
    reports = batch.run(entries)
    doc = {"import_s": t_import, "phases": batch.timings, "in_process_s": time.perf_counter() - t0,
           "cache": {"hits": cache.hits, "misses": cache.misses, "corrupt": cache.corrupt,
                     "lib_hits": cache.lib_hits, "lib_misses": cache.lib_misses},
           "exit_code": exit_code(reports), "report": json.loads(to_json(reports, __version__))}
    Path(out).write_text(json.dumps(doc))


def timed_run(manifest: Path, cache_dir: str, work: Path, label: str, fork_server: bool = True) -> dict:
    out = work / f"{label}.json"
    load = os.getloadavg()[0]
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    c0 = ru.ru_utime + ru.ru_stime
    t0 = time.perf_counter()
    subprocess.run([sys.executable, __file__, "--child", str(manifest), cache_dir, str(out),
                    *([] if fork_server else ["--no-fork-server"])], check=True, cwd=str(work))
    wall = time.perf_counter() - t0
    doc = json.loads(out.read_text())
    doc["wall_s"] = wall
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    doc["cpu_s"] = ru.ru_utime + ru.ru_stime - c0   # the run, its compilers and its workers
    doc["load_avg_before"] = load
    return doc


def per_entry(doc: dict) -> list[dict]:
    rows = []
    for r in doc["report"]["results"]:
        checks_s = sum(c.get("seconds") or 0.0 for c in r["checks"])
        rows.append({"name": r["name"], "verdict": r["verdict"], "expectation_met": r["expectation_met"],
                     "statuses": {c["check"]: c["status"] for c in r["checks"]},
                     "seconds": r["seconds"], "checks_s": checks_s, "fixed_s": r["seconds"] - checks_s})
    return rows


def breakdown(doc: dict) -> dict:
    """Where a run's time goes: seconds summed over entries per check and the fixed part,
    the share of each spec (both precisions), and the slowest entries."""
    by_check: dict[str, float] = {}
    by_spec: dict[str, float] = {}
    slow = []
    for r in doc["report"]["results"]:
        for c in r["checks"]:
            by_check[c["check"]] = by_check.get(c["check"], 0.0) + (c.get("seconds") or 0.0)
        fixed = r["seconds"] - sum(c.get("seconds") or 0.0 for c in r["checks"])
        by_check["fixed (worker start, reference, report)"] = by_check.get(
            "fixed (worker start, reference, report)", 0.0) + fixed
        spec = os.path.splitext(os.path.basename(r["path"]))[0]
        by_spec[spec] = by_spec.get(spec, 0.0) + r["seconds"]
        slow.append((r["seconds"], r["name"], {c["check"]: round(c.get("seconds") or 0.0, 2) for c in r["checks"]}))
    slow.sort(reverse=True)
    total = sum(r["seconds"] for r in doc["report"]["results"])
    return {"entry_seconds_total": round(total, 1),
            "by_check_s": {k: round(v, 1) for k, v in sorted(by_check.items(), key=lambda kv: -kv[1])},
            "by_spec_s": {k: round(v, 1) for k, v in sorted(by_spec.items(), key=lambda kv: -kv[1])[:6]},
            "slowest": [{"name": n, "seconds": round(t, 2), "checks_s": c} for t, n, c in slow[:4]]}


def one_at_a_time(manifest: Path, names: list[str]) -> dict:
    """``check_impl`` per entry, nothing shared; counts rows sent to sample/pdf/inverse per check."""
    sys.path.insert(0, str(ROOT))
    import dataclasses
    from isval_sym import isolate
    from isval_sym.impl import check_impl
    from isval_sym.manifest import load_manifest
    entries = {e.name: e for e in load_manifest(str(manifest))}
    current = ["setup"]
    counts: dict[str, dict[str, int]] = {}

    def counting(role: str):
        orig = getattr(isolate.Isolated, role)

        def call(self, a, params):
            d = counts.setdefault(current[0], {})
            d[role] = d.get(role, 0) + len(a)
            return orig(self, a, params)
        return orig, call

    saved = {}
    for role in ("sample", "pdf", "inverse"):
        saved[role], wrapped = counting(role)
        setattr(isolate.Isolated, role, wrapped)
    out = {}
    try:
        for name in names:
            e = entries[name]
            counts.clear()
            current[0] = "setup"
            t0 = time.perf_counter()
            rep = check_impl(e.spec, c=e.c, py=e.py, sample=e.sample, pdf=e.pdf, inverse=e.inverse,
                             use_float=e.precision == "float32", compare_samples=e.compare_samples,
                             cflags=list(e.cflags), points=e.points, seed=e.seed, user_timeout=e.timeout,
                             progress=lambda check: current.__setitem__(0, str(check)))
            rep = dataclasses.replace(rep, expect=e.expect)
            out[name] = {"verdict": str(rep.verdict), "statuses": {str(c.check): str(c.status) for c in rep.checks},
                         "seconds": time.perf_counter() - t0, "evaluations": {k: dict(v) for k, v in counts.items()}}
    finally:
        for role, orig in saved.items():
            setattr(isolate.Isolated, role, orig)
    return out


def cpu_split(manifest: Path, cache_dir: str) -> dict:
    """CPU seconds by part of a warm batch run, in this process, one entry at a time (``jobs=1``):
    per check (this process's CPU between the checks' starts), the per-entry rest (worker
    start-up on our side, reference look-up, report), and the isolated workers' CPU (the fork
    server's start, the forks, the user code's evaluations: counted when the fork server is
    reaped, after the last entry), with the number of workers forked; plus the rows sent to
    sample/pdf/inverse per check, for every entry."""
    sys.path.insert(0, str(ROOT))
    from isval_sym import impl, isolate
    from isval_sym.batch import Batch
    from isval_sym.cache import ReferenceCache
    from isval_sym.manifest import load_manifest

    def cpu() -> tuple[float, float]:
        a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime, b.ru_utime + b.ru_stime

    entries = load_manifest(str(manifest))
    by_check: dict[str, float] = {}
    rows: dict[str, dict[str, list[int]]] = {}
    current, counts = ["setup"], {}
    orig_run = impl.run_checks

    def run_checks(checks, ctx, progress=None):
        mark = [time.process_time(), "setup"]

        def step(name: str) -> None:
            now = time.process_time()
            if mark[1] != "setup":
                by_check[mark[1]] = by_check.get(mark[1], 0.0) + now - mark[0]
            mark[0], mark[1] = now, str(name)
            current[0] = str(name)
            if progress:
                progress(name)
        out = orig_run(checks, ctx, step)
        by_check[mark[1]] = by_check.get(mark[1], 0.0) + time.process_time() - mark[0]
        return out

    saved = {role: getattr(isolate.Isolated, role) for role in ("sample", "pdf", "inverse")}

    def counting(role: str):
        orig = saved[role]

        def call(self, a, params):
            counts[current[0]] = counts.get(current[0], 0) + len(a)
            return orig(self, a, params)
        return call

    impl.run_checks = run_checks
    for role in saved:
        setattr(isolate.Isolated, role, counting(role))
    batch = Batch(cache=ReferenceCache(cache_dir), jobs=1)
    c0 = cpu()
    try:
        for path in dict.fromkeys(e.spec for e in entries):
            batch.spec(path)
        c1 = cpu()
        libs = batch._compile_all(entries, [])
        c2 = cpu()
        entry_self = 0.0
        with batch.workers() as fs:      # as Batch.run: workers forked from one fork server
            for k, e in enumerate(entries):
                counts.clear()
                current[0] = "setup"
                a = cpu()
                batch.check(e, libs.get(k))
                b = cpu()
                entry_self += b[0] - a[0]
                for check, n in counts.items():
                    rows.setdefault(check, {}).setdefault("rows", []).append(n)
        c3 = cpu()   # the fork server is reaped on leaving: its and its workers' CPU is counted now
        entry_children = c3[1] - c2[1]
        spawned = getattr(fs, "spawned", None)
    finally:
        impl.run_checks = orig_run
        for role, orig in saved.items():
            setattr(isolate.Isolated, role, orig)
    checks_total = sum(by_check.values())
    return {"load_s": {"self": round(c1[0] - c0[0], 2), "children": round(c1[1] - c0[1], 2)},
            "compile_s": {"self": round(c2[0] - c1[0], 2), "children": round(c2[1] - c1[1], 2)},
            "checks_self_s": {k: round(v, 2) for k, v in sorted(by_check.items(), key=lambda kv: -kv[1])},
            "per_entry_rest_self_s": round(entry_self - checks_total, 2),
            "workers_s": round(entry_children, 2), "workers_forked": spawned, "entries": len(entries),
            "rows_per_check": {k: {"min": min(v["rows"]), "median": statistics.median(v["rows"]),
                                   "max": max(v["rows"]), "total": sum(v["rows"])} for k, v in rows.items()}}


def worker_ab(manifest: Path, cache_dir: str, rounds: int = 2) -> dict:
    """CPU seconds of the isolated workers alone, started vs forked from a fork server: per
    entry open the worker on its (cached) library, one 256-point sample and pdf call, close;
    all entries, the two ways alternating ``rounds`` times.  CPU = this process + reaped
    children (a fork server's and its workers' counted when it is reaped, inside the round)."""
    sys.path.insert(0, str(ROOT))
    import numpy as np

    from isval_sym import isolate
    from isval_sym.batch import Batch, _symbols
    from isval_sym.cache import ReferenceCache
    from isval_sym.manifest import load_manifest
    entries = load_manifest(str(manifest))
    batch = Batch(cache=ReferenceCache(cache_dir), jobs=1)
    libs = batch._compile_all(entries, [])
    specs = {e.spec: batch.spec(e.spec) for e in entries}

    def cpu() -> float:
        a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    def one_round() -> None:
        for k, e in enumerate(entries):
            spec = specs[e.spec]
            iso = isolate.open_c(e.c, symbols=_symbols(e, spec), m=spec.m, n=spec.n,
                                 use_float=e.precision == "float32", cflags=e.cflags, lib=libs[k])
            try:
                u = np.full((256, spec.n), 0.5)
                x, _ = iso.sample(u, np.zeros((256, len(spec.params))))
                iso.pdf(np.nan_to_num(x), np.zeros((256, len(spec.params))))
            finally:
                iso.close()

    out: dict[str, list[float]] = {"started": [], "forked": []}
    for _ in range(rounds):
        for mode in ("started", "forked"):
            c0 = cpu()
            with (isolate.forking() if mode == "forked" else contextlib.nullcontext()):
                one_round()
            out[mode].append(round(cpu() - c0, 2))
    return {"entries": len(entries), "rounds": out, "load_avg": os.getloadavg()[0],
            "median_per_worker_ms": {m: round(1000 * statistics.median(v) / len(entries), 1) for m, v in out.items()}}


def cli_one(manifest: Path, name: str, work: Path) -> float:
    """Wall time of a separate ``isval check-impl SPEC --c FILE`` process for one entry."""
    sys.path.insert(0, str(ROOT))
    from isval_sym.manifest import load_manifest
    e = next(x for x in load_manifest(str(manifest)) if x.name == name)
    cmd = [sys.executable, "-m", "isval_sym", "check-impl", e.spec, "--c", e.c, "--json", "-q"]
    for flag, val in (("--sample", e.sample), ("--pdf", e.pdf)):
        if val:
            cmd += [flag, val]
    if e.precision == "float32":
        cmd.append("--float")
    if e.cflags:                      # ["-I", DIR] of the generated-reference wrappers
        cmd += ["-I", e.cflags[1]]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=str(work), stdout=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="isval_bench_batch_"))
    manifest = build_manifest(work)
    cache_dir = str(work / "cache")
    load_start = os.getloadavg()
    cold = timed_run(manifest, cache_dir, work, "cold")
    warm = timed_run(manifest, cache_dir, work, "warm")
    # A/B at the same load: warm runs with workers started (no fork server) and forked, alternating
    ab = [(timed_run(manifest, cache_dir, work, f"ab{i}-started", fork_server=False),
           timed_run(manifest, cache_dir, work, f"ab{i}-forked")) for i in range(2)]
    rows_cold, rows_warm = per_entry(cold), per_entry(warm)
    split = cpu_split(manifest, cache_dir)
    workers = worker_ab(manifest, cache_dir)
    singles = one_at_a_time(manifest, SUBSET)
    cli_walls = {n: cli_one(manifest, n, work) for n in CLI_SUBSET}

    by_cold = {r["name"]: r for r in rows_cold}
    same_cold_warm = all(by_cold[r["name"]]["statuses"] == r["statuses"] and by_cold[r["name"]]["verdict"] == r["verdict"]
                         for r in rows_warm)
    mismatches = [n for n, s in singles.items()
                  if s["verdict"] != by_cold[n]["verdict"] or s["statuses"] != by_cold[n]["statuses"]]
    detection = []
    for spec, rel, fails in MUTANTS:
        r = by_cold[f"mut:{Path(rel).stem}"]
        detection.append({"name": r["name"], "must_fail": fails,
                          "failed": sorted(c for c, s in r["statuses"].items() if s == "FAILED"),
                          "all_required_failed": all(r["statuses"].get(c) == "FAILED" for c in fails)})
    evals: dict[str, list[int]] = {}
    for s in singles.values():
        for check, d in s["evaluations"].items():
            evals.setdefault(check, []).append(sum(d.values()))

    def summary(doc: dict, rows: list[dict]) -> dict:
        secs = [r["seconds"] for r in rows]
        return {"wall_s": round(doc["wall_s"], 2), "cpu_s": round(doc["cpu_s"], 2), "import_s": round(doc["import_s"], 2),
                "phases_s": {k: round(v, 2) for k, v in doc["phases"].items()},
                "cache": doc["cache"], "exit_code": doc["exit_code"],
                "median_per_impl_s": round(statistics.median(secs), 3),
                "sum_per_impl_s": round(sum(secs), 2),
                "median_fixed_per_impl_s": round(statistics.median(r["fixed_s"] for r in rows), 3),
                "median_checks_per_impl_s": round(statistics.median(r["checks_s"] for r in rows), 3),
                "sum_fixed_per_impl_s": round(sum(r["fixed_s"] for r in rows), 2),
                "sum_checks_s": round(sum(r["checks_s"] for r in rows), 2)}

    doc = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_avg_at_start": load_start, "load_avg_at_end": os.getloadavg()},
        "kinds": {"gen": sum(r["name"].startswith("gen:") for r in rows_cold),
                  "mut": sum(r["name"].startswith("mut:") for r in rows_cold)},
        "implementations": len(rows_cold),
        "goals_s": {"cold": GOAL_COLD_S, "warm": GOAL_WARM_S},
        "cold": summary(cold, rows_cold), "warm": summary(warm, rows_warm),
        "met": {"cold": cold["wall_s"] <= GOAL_COLD_S, "warm": warm["wall_s"] <= GOAL_WARM_S},
        "fork_server_ab_warm": [{"started": {"wall_s": round(a["wall_s"], 2), "cpu_s": round(a["cpu_s"], 2),
                                             "load": a["load_avg_before"]},
                                 "forked": {"wall_s": round(b["wall_s"], 2), "cpu_s": round(b["cpu_s"], 2),
                                            "load": b["load_avg_before"]},
                                 "same_verdicts": [(r["verdict"], r["statuses"]) for r in per_entry(a)]
                                 == [(r["verdict"], r["statuses"]) for r in per_entry(b)]} for a, b in ab],
        "same_verdicts_cold_warm": same_cold_warm,
        "one_at_a_time": {"entries": SUBSET, "mismatches": mismatches,
                          "median_in_process_s": round(statistics.median(s["seconds"] for s in singles.values()), 3),
                          "cli_process_wall_s": {k: round(v, 2) for k, v in cli_walls.items()}},
        "evaluations_per_check": {k: {"min": min(v), "median": statistics.median(v), "max": max(v)}
                                  for k, v in evals.items()},
        "detection": detection,
        "time_breakdown_cold": breakdown(cold),
        "time_breakdown_warm": breakdown(warm),
        "cpu_split_warm": split,
        "worker_cpu_ab": workers,
        "entries": [dict(r, warm_seconds=rw["seconds"]) for r, rw in zip(rows_cold, rows_warm)],
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "batch.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    (RESULTS / "batch.md").write_text(markdown(doc))
    print(markdown(doc))


def markdown(doc: dict) -> str:
    c, w = doc["cold"], doc["warm"]
    kinds = doc.get("kinds", {})
    lines = ["# Batch mode: `isval check-impl --manifest`, 50 implementations", "",
             "Run: `python benchmarks/bench_batch.py` (writes this file and batch.json).", "",
             f"{doc['implementations']} implementations ({kinds.get('gen', '?')} generated references double+float, "
             f"{kinds.get('mut', '?')} C mutants and folds); {doc['machine']['cpus']} cores, shared: load average "
             f"{doc['machine'].get('load_avg_at_start', [0])[0]:.1f} at the start, "
             f"{doc['machine']['load_avg_at_end'][0]:.1f} at the end (other jobs run beside it: the wall times are "
             "upper bounds, the CPU seconds are what the run costs).", "",
             "| run | wall (s) | CPU (s) | goal (wall) | import | checks phase (load, compile, check) | median per impl | "
             "median fixed / checks per impl | reference cache hits/misses | library cache hits/misses |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label, s, goal in (("cold", c, doc["goals_s"]["cold"]), ("warm", w, doc["goals_s"]["warm"])):
        p = s["phases_s"]
        lines.append(f"| {label} | **{s['wall_s']}** | {s.get('cpu_s', '-')} | ≤ {goal} | {s['import_s']} | "
                     f"{round(p['load'] + p['compile'] + p['check'], 2)} | "
                     f"{s['median_per_impl_s']} | {s['median_fixed_per_impl_s']} / {s['median_checks_per_impl_s']} | "
                     f"{s['cache']['hits']}/{s['cache']['misses']} | "
                     f"{s['cache'].get('lib_hits', '-')}/{s['cache'].get('lib_misses', '-')} |")
    o = doc["one_at_a_time"]
    lines += ["", BEFORE, "", BEFORE_FORK]
    ab = doc.get("fork_server_ab_warm")
    if ab:
        lines += ["", "Fork server A/B (warm runs alternating, same load; workers started as before vs forked):", "",
                  "| pair | load (1 min) | started: wall / CPU s | forked: wall / CPU s | CPU saved | same verdicts |",
                  "|---|---|---|---|---|---|"]
        for i, r in enumerate(ab):
            a, b = r["started"], r["forked"]
            lines.append(f"| {i + 1} | {a['load']:.1f} / {b['load']:.1f} | {a['wall_s']} / {a['cpu_s']} | "
                         f"{b['wall_s']} / {b['cpu_s']} | {round(a['cpu_s'] - b['cpu_s'], 2)} | {r['same_verdicts']} |")
    wa = doc.get("worker_cpu_ab")
    if wa:
        lines += ["", f"Isolated workers alone (each of the {wa['entries']} entries: open the worker on its library, "
                  "a 256-point sample and pdf call, close; the two ways alternating; CPU s of all of them, "
                  f"load {wa['load_avg']:.1f}): started {wa['rounds']['started']}, forked {wa['rounds']['forked']}; "
                  f"median per worker {wa['median_per_worker_ms']['started']} ms started, "
                  f"{wa['median_per_worker_ms']['forked']} ms forked."]
    lines += ["", "CPU = user + system seconds of the batch process, its forked checking processes, compilers and "
              "isolated workers (on an idle 2-core machine the wall time is at least CPU / 2). Entries are checked in "
              "2 forked processes, one spec file's entries in one process (which loads the spec and compiles its C "
              "files), so the load and compile phases are inside the checks phase. Each checking process starts one "
              "fork server (numpy imported, no user code) and forks every entry's isolated worker from it.", "",
              f"Sum over entries (2 at a time, wall): fixed {c['sum_fixed_per_impl_s']} s, checks {c['sum_checks_s']} s "
              f"(cold); fixed {w['sum_fixed_per_impl_s']} s, checks {w['sum_checks_s']} s (warm).",
              f"Verdicts cold = warm: {doc['same_verdicts_cold_warm']}; one-at-a-time `check_impl` on {len(o['entries'])} "
              f"entries: {'same verdicts and per-check statuses' if not o['mismatches'] else 'MISMATCH ' + ', '.join(o['mismatches'])}; "
              f"median {o['median_in_process_s']} s each in process; separate `isval check-impl` processes: "
              + ", ".join(f"{k} {v} s" for k, v in o["cli_process_wall_s"].items()) + ".", "",
              "Detection power (every check tests/test_impl.py requires to fail, fails):", ""]
    for d in doc["detection"]:
        lines.append(f"- {d['name']}: {'yes' if d['all_required_failed'] else 'NO'} (failed: {', '.join(d['failed'])})")
    sp = doc.get("cpu_split_warm")
    if sp:
        total = (sum(sp["load_s"].values()) + sum(sp["compile_s"].values()) + sum(sp["checks_self_s"].values())
                 + sp["per_entry_rest_self_s"] + sp["workers_s"])
        lines += ["", f"Where the CPU goes (warm cache, {sp['entries']} entries one at a time in one process, "
                  f"{total:.1f} CPU s besides the ~1 s import):", "", "| part | CPU s |", "|---|---|",
                  f"| spec loading (parse in a budgeted child + lambdify) | {sp['load_s']['self']} + "
                  f"{sp['load_s']['children']} (child) |",
                  f"| C compilation (library cache) | {sp['compile_s']['self']} + {sp['compile_s']['children']} (cc) |"]
        lines += [f"| check {k} (our side) | {v} |" for k, v in sp["checks_self_s"].items()]
        lines += [f"| per entry, not in a check (worker launch, references from the cache, report) | "
                  f"{sp['per_entry_rest_self_s']} |",
                  f"| isolated workers ({sp.get('workers_forked', '?')} forked from one fork server, which "
                  f"started once with numpy imported: the server's start, two forks per worker, the user "
                  f"code's evaluations) | {sp['workers_s']} |"]
        lines += ["", "Rows sent to the user's sample/pdf/inverse per check (every entry, warm):", "",
                  "| check | min | median | max | total |", "|---|---|---|---|---|"]
        for k, v in sp["rows_per_check"].items():
            lines.append(f"| {k} | {v['min']} | {v['median']} | {v['max']} | {v['total']} |")
    for label in ("cold", "warm"):
        b = doc.get(f"time_breakdown_{label}")
        if not b:
            continue
        lines += ["", f"Entry wall seconds by part ({label}; summed over entries, {b['entry_seconds_total']} s, "
                  "2 at a time; under load these include waiting):", "", "| part | seconds |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in b["by_check_s"].items()]
        lines += ["", "Most expensive specs (both precisions and mutants): "
                  + ", ".join(f"{k} {v} s" for k, v in b["by_spec_s"].items()) + ".",
                  "Slowest entries: " + "; ".join(f"{e['name']} {e['seconds']} s {e['checks_s']}" for e in b["slowest"]) + "."]
    lines += ["", "Rows sent to the user's sample/pdf/inverse per check (one-at-a-time subset):", "",
              "| check | min | median | max |", "|---|---|---|---|"]
    for k, v in doc["evaluations_per_check"].items():
        lines.append(f"| {k} | {v['min']} | {v['median']} | {v['max']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", nargs=3, metavar=("MANIFEST", "CACHE_DIR", "OUT"))
    ap.add_argument("--no-fork-server", action="store_true", help="with --child: start every worker")
    ns = ap.parse_args()
    if ns.child:
        child(*ns.child, fork_server=not ns.no_fork_server)
    else:
        main()
