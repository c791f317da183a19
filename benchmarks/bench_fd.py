"""Throughput of the finite-difference identity engine (isval_sym.fd).

For every bundled 2-D spec (n == 2) the generated numpy module is run through
``fd.check_fd`` at 2^16 scrambled Sobol points, in float64 and in float32
(inputs/outputs cast to float32); points/s counts sample points (each costs
1 + 6n + 2 sampler evaluations plus refinement).  Writes
benchmarks/results/fd.json and benchmarks/results/fd.md.

    python benchmarks/bench_fd.py [--points 65536] [--repeat 1]
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from isval_sym import codegen, fd  # noqa: E402
from isval_sym.spec import load_spec  # noqa: E402


def _load(path: str, name: str):
    ms = importlib.util.spec_from_file_location(f"bench_gen_{name}", path)
    mod = importlib.util.module_from_spec(ms)
    ms.loader.exec_module(mod)
    return mod


def _fns(mod, prec: str):
    if prec == "float64":
        return mod.sample, mod.pdf

    def f32(a):
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    return (lambda u, P: f32(mod.sample(f32(u), f32(P)))), (lambda x, P: f32(mod.pdf(f32(x), f32(P))))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2 ** 16)
    ap.add_argument("--repeat", type=int, default=1)
    ns = ap.parse_args()
    spec_dir = os.path.join(ROOT, "specs")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in sorted(codegen.write_generated([spec_dir], tmp, langs=["numpy"])):
            if "/broken/" in path.replace(os.sep, "/"):
                continue
            name = os.path.splitext(os.path.basename(path))[0]
            spec = load_spec(os.path.join(spec_dir, name + ".yaml"))
            if spec.n != 2:
                continue
            mod = _load(path, name)
            for prec in ("float64", "float32"):
                best, res = float("inf"), None
                for _ in range(ns.repeat):
                    t0 = time.perf_counter()
                    res = fd.check_fd(spec, *_fns(mod, prec), precision=prec, points=ns.points, seed=0)
                    best = min(best, time.perf_counter() - t0)
                N = res.evidence["points"]
                rows.append({"spec": name, "precision": prec, "points": N, "seconds": round(best, 3),
                             "points_per_s": round(N / best), "status": res.status,
                             "counts": res.evidence["counts"], "refined": res.evidence["refined"]})
                print(f"{name:28s} {prec}  {N / best:10.0f} points/s  {res.status}", flush=True)
    out = {"benchmark": "fd", "points": ns.points, "seed": 0, "repeat": ns.repeat,
           "machine": {"python": platform.python_version(), "numpy": np.__version__,
                       "cpus": os.cpu_count(), "platform": platform.platform()},
           "results": rows}
    res_dir = os.path.join(ROOT, "benchmarks", "results")
    os.makedirs(res_dir, exist_ok=True)
    with open(os.path.join(res_dir, "fd.json"), "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    lines = ["# FD identity engine throughput", "",
             f"`fd.check_fd` on the generated numpy modules of the 2-D bundled specs, {ns.points} "
             f"scrambled Sobol points (seed 0), best of {ns.repeat}; machine: {os.cpu_count()} CPUs, "
             f"numpy {np.__version__}.  float32 = inputs and outputs cast to float32.", "",
             "| spec | precision | points/s | seconds | verdict | PASS | DISCONTINUITY | UNRESOLVED |",
             "|---|---|---:|---:|---|---:|---:|---:|"]
    for r in rows:
        c = r["counts"]
        lines.append(f"| {r['spec']} | {r['precision']} | {r['points_per_s']} | {r['seconds']} | {r['status']} "
                     f"| {c['PASS']} | {c['DISCONTINUITY']} | {c['UNRESOLVED']} |")
    with open(os.path.join(res_dir, "fd.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
