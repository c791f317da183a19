"""The float32 corpus of issue 10: float32 twins of every bundled spec and float32 mutants.

``correct()``: per bundled spec (specs/*.yaml) its generated numpy module's float32 twin
(``sample_f32``/``pdf_f32``, auto precision from the returned dtype) and its generated C
header's float functions (``tests/impls/float32/ref_f.c``, C float ABI).  ``mutants()``:
hand-written float32 bugs with the check that must catch each.  ``run(items, seed)``
checks them in one process (C compiled once per item, two at a time; each spec and its
references made once), with reduced point counts: the tests and ``benchmarks/bench_float32.py``
share it.
"""
from __future__ import annotations

import glob
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

ROOT = Path(__file__).resolve().parents[1]
F32 = ROOT / "tests" / "impls" / "float32"
CHECKS = ("self-consistency", "pdf-vs-reference", "normalisation", "sanity", "coverage")
# reduced point counts: every check keeps its false-alarm bound, the run stays cheap
POINTS = dict(points=2 ** 12, fd_points=2 ** 12, normalisation_points=2 ** 13,
              coverage_points=2 ** 13)


@dataclass(frozen=True)
class Item:
    name: str
    spec: str
    py: Optional[str] = None
    c: Optional[str] = None
    sample: Optional[str] = None
    pdf: Optional[str] = None
    cflags: tuple[str, ...] = ()
    precision: str = "auto"
    fails: Optional[str] = None        # mutants: the check that must be FAILED


def spec_names() -> list[str]:
    return sorted(os.path.basename(p)[:-5] for p in glob.glob(str(ROOT / "specs" / "*.yaml")))


def correct() -> list[Item]:
    out = []
    for n in spec_names():
        spec = str(ROOT / "specs" / f"{n}.yaml")
        out.append(Item(f"{n}[f32 numpy]", spec, py=str(ROOT / "generated" / "numpy" / f"{n}.py"),
                        sample="sample_f32", pdf="pdf_f32"))
        out.append(Item(f"{n}[f32 C]", spec, c=str(F32 / "ref_f.c"), sample="isval_ref_sample",
                        pdf="isval_ref_pdf", precision="float32",
                        cflags=(f"-I{ROOT / 'generated' / 'c'}", f"-DISVAL_SPEC={n}")))
    return out


MUTANTS = {   # file in tests/impls/float32/mutants: (spec, check that must fail)
    "hemisphere_sphere_constant": ("uniform_hemisphere", "pdf-vs-reference"),
    "cosine_scale_1pct": ("cosine_hemisphere", "pdf-vs-reference"),
    "concentric_swapped_branch": ("concentric_disk", "coverage"),
    "sphere_fold": ("uniform_sphere", "coverage"),
    "cone_pdf_outside": ("uniform_cone", "pdf-vs-reference"),
    "ggx_alpha_remap": ("ggx_isotropic", "self-consistency"),
    "box_muller_missing_two": ("box_muller", "self-consistency"),
    "disk_linear_radius": ("uniform_disk_polar", "self-consistency"),
    "disk_clamped": ("uniform_disk_polar", "self-consistency"),
    "beckmann_returned_pdf_1pct": ("beckmann", "sanity"),
    "sphere_nan_at_edge": ("uniform_sphere", "sanity"),
}


def mutants() -> list[Item]:
    return [Item(f"{spec}[{f}]", str(ROOT / "specs" / f"{spec}.yaml"),
                 py=str(F32 / "mutants" / f"{f}.py"), fails=check)
            for f, (spec, check) in MUTANTS.items()]


def run(items: list[Item], seed: int = 0, jobs: int = 2, libs: Optional[dict] = None,
        batch=None, **options):
    """check_impl reports of ``items`` at ``seed`` (C libraries compiled once, kept in ``libs``).

    Through batch mode's seams (``batch.Batch``, whose verdicts are the one-at-a-time ones,
    test_batch): each spec is loaded once, its references are made once per (points, seed,
    precision) and shared by its numpy and C twins, and the workers are forked from one fork
    server.  ``batch``: a ``Batch`` to share across calls (a test module's)."""
    from isval_sym.batch import Batch
    from isval_sym.impl import check_impl
    from isval_sym.isolate import compile_c, make_workdir

    libs = {} if libs is None else libs
    batch = Batch() if batch is None else batch
    for it in items:
        if it.c and it.name not in libs:
            wd = make_workdir()
            sym = {"sample": it.sample, "pdf": it.pdf, "inverse": None}
            libs[it.name] = (compile_c(it.c, sym, it.precision == "float32", wd, list(it.cflags))[0], wd)
    opts = dict(POINTS, **options)
    specs = {it.spec: batch.spec(it.spec) for it in items}

    def one(it: Item):
        spec = specs[it.spec]
        return check_impl(spec, c=it.c, py=it.py, sample=it.sample, pdf=it.pdf,
                          precision=it.precision, cflags=list(it.cflags), seed=seed,
                          lib=libs[it.name][0] if it.c else None,
                          ref=lambda prec: batch.reference(spec, opts["points"], seed, prec),
                          norm_ref=lambda prec, n: batch.normalisation_reference(spec, n, seed, prec),
                          **opts)

    with batch.workers(), ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, items))


def cleanup(libs: dict) -> None:
    for _, wd in libs.values():
        shutil.rmtree(wd, ignore_errors=True)


def false_alarms(item: Item, report) -> list[str]:
    """What is wrong with a correct item's report: not VERIFIED, or a check missing/not VERIFIED."""
    by = {c.check: c.status for c in report.checks}
    bad = [f"{c}={by.get(c, 'missing')}" for c in CHECKS if by.get(c) != "VERIFIED"]
    if report.verdict != "VERIFIED":
        bad.insert(0, f"verdict {report.verdict} ({report.error or ''})")
    return bad


def detected(item: Item, report) -> bool:
    """A mutant is detected when the verdict is FAILED and its named check is FAILED."""
    by = {c.check: c.status for c in report.checks}
    return report.verdict == "FAILED" and by.get(item.fails) == "FAILED"
