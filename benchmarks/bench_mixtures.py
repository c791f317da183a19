"""Benchmark multi-lobe samplers: ``isval prove`` per mixture spec and ``check-impl`` per
mixture implementation, beside single-lobe figures (cosine_hemisphere, ggx_isotropic).

Each measurement is one CLI process (``python -m isval_sym ...``), so wall time includes
interpreter start, loading and every check; CPU time is the process's and its children's
(sympy strategies and user code run in children), from the children's rusage.  The machine is
shared, so CPU time is the steadier figure.  Writes benchmarks/results/mixtures.json and
mixtures.md.  Run: ``python benchmarks/bench_mixtures.py``.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IMPLS = ROOT / "tests" / "impls"

PROVE = ["specs/cosine_hemisphere.yaml", "specs/ggx_isotropic.yaml",                   # single-lobe
         "specs/mixtures/two_lobe_interval.yaml", "specs/mixtures/mis_cosine_uniform.yaml",
         "specs/mixtures/diffuse_ggx.yaml", "specs/mixtures/fresnel_reflect_transmit.yaml",
         "specs/mixtures/hemisphere_folded_two_to_one.yaml",
         "specs/broken/mix_single_lobe_pdf.yaml", "specs/broken/mix_selection_probability_forgotten.yaml",
         "specs/broken/mix_remap_not_rescaled.yaml", "specs/broken/mix_weights_not_summing.yaml"]
IMPL = [  # (spec, --c/--py, file, float)
    ("specs/cosine_hemisphere.yaml", "--c", "cosine_hemisphere.c", False),
    ("specs/cosine_hemisphere.yaml", "--py", "cosine_hemisphere.py", False),
    ("specs/ggx_isotropic.yaml", "--c", "ggx_isotropic.c", False),
    ("specs/mixtures/mis_cosine_uniform.yaml", "--c", "mixtures/mis_cosine_uniform.c", False),
    ("specs/mixtures/mis_cosine_uniform.yaml", "--c", "mixtures/mis_cosine_uniform_f.c", True),
    ("specs/mixtures/mis_cosine_uniform.yaml", "--py", "mixtures/mis_cosine_uniform.py", False),
    ("specs/mixtures/diffuse_ggx.yaml", "--c", "mixtures/diffuse_ggx.c", False),
    ("specs/mixtures/diffuse_ggx.yaml", "--c", "mixtures/diffuse_ggx_f.c", True),
    ("specs/mixtures/fresnel_reflect_transmit.yaml", "--py", "mixtures/fresnel_reflect_transmit.py", False),
]


def run(args: list[str]) -> dict:
    """One CLI run: verdict, exit status and wall seconds (CPU: ``_cpu_run``)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "isval_sym", *args, "--json", "--quiet"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate()
    wall = time.perf_counter() - t0
    try:
        doc = json.loads(out)
        verdict = doc["results"][0]["verdict"]
    except (ValueError, KeyError, IndexError):
        verdict = "ERROR: " + err.strip().splitlines()[-1] if err.strip() else "ERROR"
    return {"verdict": verdict, "exit": proc.returncode, "wall_s": round(wall, 2)}


def _cpu_run(args: list[str]) -> dict:
    """``run`` with CPU seconds: the delta of RUSAGE_CHILDREN (the CLI process and everything it reaped)."""
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = run(args)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    res["cpu_s"] = round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 2)
    return res


def main() -> None:
    prove = []
    for spec in PROVE:
        r = _cpu_run(["prove", spec, "-j", "1"])
        r["spec"] = spec
        r["kind"] = "mixture" if ("mixtures/" in spec or "/mix_" in spec) else "single-lobe"
        prove.append(r)
        print(r, flush=True)
    impl = []
    for spec, flag, fname, flt in IMPL:
        args = ["check-impl", spec, flag, str(IMPLS / fname)] + (["--float"] if flt else [])
        r = _cpu_run(args)
        r.update(spec=spec, impl=fname, precision="float32" if flt else "float64",
                 kind="mixture" if "mixtures/" in spec else "single-lobe")
        impl.append(r)
        print(r, flush=True)
    doc = {"machine": platform.platform(), "python": platform.python_version(), "cores": os.cpu_count(),
           "note": "one CLI process per row (interpreter start included); CPU = process + children; "
                   "shared 2-core machine, so wall times vary by tens of percent",
           "prove": prove, "check_impl": impl}
    out = ROOT / "benchmarks" / "results"
    (out / "mixtures.json").write_text(json.dumps(doc, indent=1) + "\n")
    lines = ["# Multi-lobe samplers: prove and check-impl times", "",
             doc["note"], "", "| spec | kind | verdict | wall (s) | CPU (s) |", "|---|---|---|---|---|"]
    lines += [f"| {r['spec']} | {r['kind']} | {r['verdict']} | {r['wall_s']} | {r['cpu_s']} |" for r in prove]
    lines += ["", "| spec | implementation | precision | kind | verdict | wall (s) | CPU (s) |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['spec']} | {r['impl']} | {r['precision']} | {r['kind']} | {r['verdict']} | "
              f"{r['wall_s']} | {r['cpu_s']} |" for r in impl]
    (out / "mixtures.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
