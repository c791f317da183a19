"""Benchmark the normalisation estimators on peaky and singular pdfs.

For each spec, at its default param grid (4 param vectors, 16 replicates of 2^13 points):

- ``old``: plain and warped RQMC over the support (``numeric.check_normalisation``), the
  method prove and check-impl used before;
- ``prove``: the change of variables plus the stray mass (``image_normalisation.check``;
  needs the identity and an inverse, which every spec here has);
- ``check-impl``: importance sampling with the spec's own sampler plus the stray mass
  (``impl_normalisation.check``), here with the spec's compiled pdf standing in for the
  implementation's (the estimator is the same; only the pdf's source differs).

Reported: status, the largest standard error over the param vectors (the quantity the
UNKNOWN/VERIFIED decision k·se <= 0.02 rests on), and CPU and wall seconds (best of 2).
Also the 28-let visible-normal GGX spec's ``isval prove --timeout 8`` CPU and wall time
(the total-budget target; its stated bound is ``prove.total_bound(8)``).

Writes benchmarks/results/normalisation.json and normalisation.md.
Run: python benchmarks/bench_normalisation.py
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from isval_sym import image_normalisation, impl_normalisation, numeric  # noqa: E402
from isval_sym.compiled import compiled  # noqa: E402
from isval_sym.prove import total_bound  # noqa: E402
from isval_sym.spec import load_spec  # noqa: E402

SPECS = ["ggx_reflection", "spherical_triangle", "ggx_isotropic", "beckmann", "phong_lobe",
         "uniform_spherical_cap", "cosine_hemisphere"]
OUT = ROOT / "benchmarks" / "results"


def timed(fn):
    best = None
    for _ in range(2):
        c0, w0 = time.process_time(), time.perf_counter()
        res = fn()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        if best is None or cpu < best[1]:
            best = (res, cpu, wall)
    return best


def row(name: str) -> dict:
    spec = load_spec(str(ROOT / "specs" / f"{name}.yaml"))
    pdf = compiled(spec).pdf
    out = {"spec": name}
    for label, fn in (("old", lambda: numeric.check_normalisation(spec)),
                      ("prove", lambda: image_normalisation.check(spec)),
                      ("check-impl", lambda: impl_normalisation.check(spec, pdf))):
        res, cpu, wall = timed(fn)
        out[label] = {"status": str(res.status), "max_se": res.evidence["max_se"],
                      "bound": res.evidence.get("bound"), "cpu_s": round(cpu, 2), "wall_s": round(wall, 2)}
    return out


def vndf() -> dict:
    path = ROOT / "tests" / "specs_budget" / "vndf_ggx_many_lets.yaml"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "isval_sym", "prove", str(path), "--timeout", "8",
                           "--no-proofs", "--json", "--quiet"], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    verdict = json.loads(proc.stdout)["results"][0]["verdict"] if proc.stdout else "?"
    return {"spec": "vndf_ggx_many_lets (28 lets)", "timeout": 8, "verdict": verdict,
            "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "stated_bound_s": total_bound(8.0)["total"]}


def main() -> None:
    rows = [row(n) for n in SPECS]
    budget = vndf()
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "normalisation.json").write_text(json.dumps({"normalisation": rows, "budget": budget}, indent=2) + "\n")
    lines = ["| spec | old RQMC: status, max se | prove (change of variables): status, max se | "
             "check-impl (reference IS): status, max se | CPU s old / prove / impl |",
             "|---|---|---|---|---|"]
    for r in rows:
        o, p, i = r["old"], r["prove"], r["check-impl"]
        lines.append(f"| {r['spec']} | {o['status']}, {o['max_se']:.2g} | {p['status']}, {p['max_se']:.2g} | "
                     f"{i['status']}, {i['max_se']:.2g} | {o['cpu_s']} / {p['cpu_s']} / {i['cpu_s']} |")
    lines += ["", f"`isval prove --timeout 8` on {budget['spec']}: {budget['verdict']} in {budget['wall_s']} s wall, "
              f"{budget['cpu_s']} s CPU (stated bound {budget['stated_bound_s']:g} s)."]
    (OUT / "normalisation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
