"""The ``isval`` command line: ``prove``, ``gen`` and ``check-impl``.

Exit status: 0 when everything holds (a showcase spec that fails exactly as its
``expect`` block says counts as holding), 1 when something fails, 2 for bad
input or usage.  Bad input is one line on stderr naming the file and field.
Tables go to stdout (``--json`` for machines); progress goes to stderr.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Optional, Sequence

from . import __version__
from .errors import SpecError, printable
from .isolate import MEMORY_LIMIT_MB, megabytes
from .model import SpecReport
from .results import Status
from .progress import Progress


def _progress(done: int, total: int, report: SpecReport, bar: Progress) -> None:
    bar.step(done, f"[{done}/{total}] {printable(report.path)}: {report.verdict} ({report.seconds:.1f}s)")


def _prove_one(args: tuple[str, object]) -> SpecReport:
    from .prove import prove_path
    path, opts = args
    return prove_path(path, opts)  # type: ignore[arg-type]


def _once_each(paths: list[str]) -> list[str]:
    """Each spec file once, in first-named order (``prove specs/ specs/broken/``: specs/ already
    holds specs/broken/), compared by real path."""
    seen: set[str] = set()
    out = []
    for p in paths:
        key = os.path.realpath(p)
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def cmd_prove(ns: argparse.Namespace) -> int:
    from .prove import ProveOptions
    from .report import exit_code, write
    from .spec import find_specs
    paths: list[str] = []
    for p in ns.paths:
        paths += find_specs(p)
    if not paths:
        raise SpecError(ns.paths[0], "path", "no *.yaml specs found")
    paths = _once_each(paths)
    opts = ProveOptions(timeout=ns.timeout, points=ns.points, seed=ns.seed, explain=ns.explain,
                        chi2=ns.chi2, coverage_points=ns.coverage_points,
                        normalisation_points=ns.normalisation_points, inverse_points=ns.inverse_points,
                        mass_points=ns.mass_points, chi2_samples=ns.chi2_samples,
                        proofs="write" if ns.write_proofs else ("off" if ns.no_proofs else "use"))
    jobs = max(1, min(ns.jobs or os.cpu_count() or 1, len(paths)))
    reports: list[Optional[SpecReport]] = [None] * len(paths)
    t0 = time.perf_counter()
    bar = Progress.on(sys.stderr, len(paths), quiet=ns.quiet, as_json=ns.json)
    if jobs == 1:
        for k, p in enumerate(paths):
            reports[k] = _prove_one((p, opts))
            _progress(k + 1, len(paths), reports[k], bar)  # type: ignore[arg-type]
    else:
        from . import qmc
        from .loading import warm
        warm()          # the imports each pool worker (and each of its children) would make,
        qmc.load()      # once here: a fork inherits them
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {pool.submit(_prove_one, (p, opts)): k for k, p in enumerate(paths)}
            done = 0
            from concurrent.futures import as_completed
            for fut in as_completed(futures):
                k = futures[fut]
                reports[k] = fut.result()
                done += 1
                _progress(done, len(paths), reports[k], bar)  # type: ignore[arg-type]
    bar.close()
    final = [r for r in reports if r is not None]
    if not ns.quiet:
        sys.stderr.write(f"{len(final)} specs in {time.perf_counter() - t0:.1f}s wall\n")
    for r in final:
        if r.verdict == Status.ERROR and r.error:
            sys.stderr.write(f"isval: error: {printable(r.error)}\n")
    write(final, sys.stdout, as_json=ns.json, version=__version__, explain=ns.explain)
    _html(ns, final, "prove")
    from .certificate import FAILED, problems
    bad = problems(final) if ns.check_proofs else problems(final, (FAILED,))
    for line in bad if not ns.write_proofs else []:
        sys.stderr.write(f"isval: proof certificate: {line}\n")
    if ns.check_proofs and bad:
        sys.stderr.write(f"{len(bad)} spec(s) with missing, stale or failing certificates; "
                         "run: isval prove --write-proofs\n")
        return max(1, exit_code(final))
    return exit_code(final)


def cmd_gen(ns: argparse.Namespace) -> int:
    from . import codegen
    from .spec import find_specs
    if ns.harness:
        from .harness import write_harness
        path = write_harness(ns.harness)
        print(f"wrote {path}")
        if not ns.paths and not ns.check:
            return 0
    paths: list[str] = []
    for p in ns.paths or ["specs"]:
        find_specs(p)            # a missing path is a one-line error here
        paths.append(p)          # directories stay directories: the generated tree mirrors the spec tree
    langs = tuple(ns.lang) if ns.lang else ("c", "numpy")
    if ns.check:
        stale = codegen.check_generated(paths, ns.output, langs, ns.timeout)
        for s in stale:
            print(f"stale: {printable(s)}")
        if stale:
            print(f"{len(stale)} generated file(s) out of date; run: isval gen -o {ns.output}")
            return 1
        print(f"{printable(ns.output)}: up to date ({sum(len(find_specs(p)) for p in paths)} specs)")
        return 0
    written = codegen.write_generated(paths, ns.output, langs, ns.timeout)
    print(f"wrote {len(written)} files to {ns.output}")
    return 0


def _html(ns: argparse.Namespace, reports: list[SpecReport], command: str) -> None:
    if getattr(ns, "html", None):
        from .htmlreport import write_html
        page = write_html(reports, ns.html, version=__version__, command=command)
        if not ns.quiet:
            sys.stderr.write(f"wrote {page}\n")


def _check_progress(bar: Progress) -> Callable[[str], None]:
    done = [0]
    def step(name: str) -> None:
        bar.step(done[0], f"checking {name} ...")
        done[0] += 1
    return step


def cmd_check_manifest(ns: argparse.Namespace) -> int:
    """``check-impl --manifest FILE``: every entry in one process (``batch``); one table for all.

    Exit status by ``report.exit_code``: 2 if any entry is an ERROR (spec that does not
    load, C that does not compile: one line each on stderr), else 1 if any entry does not
    hold (an ``expect``ed failure holds), else 0.
    """
    from .batch import check_manifest
    from .cache import ReferenceCache
    from .manifest import load_manifest
    from .report import exit_code, write
    if ns.spec or ns.c or ns.py:
        raise SpecError("<command line>", "--manifest", "give either --manifest FILE or SPEC with --c/--py")
    entries = load_manifest(ns.manifest)
    bar = Progress.on(sys.stderr, len(entries), quiet=ns.quiet, as_json=ns.json)
    t0 = time.perf_counter()
    reports = check_manifest(entries, cache=None if ns.no_cache else ReferenceCache(),
                             jobs=ns.jobs, progress=lambda d, t, r: bar.step(
                                 d, f"[{d}/{t}] {printable(r.name)}: {r.verdict} ({r.seconds:.1f}s)"))
    bar.close()
    if not ns.quiet:
        sys.stderr.write(f"{len(reports)} implementations in {time.perf_counter() - t0:.1f}s wall\n")
    for r in reports:
        if r.verdict == Status.ERROR and r.error:
            sys.stderr.write(f"isval: error: {r.name}: {printable(r.error)}\n")
    write(reports, sys.stdout, as_json=ns.json, version=__version__)
    _html(ns, reports, "check-impl")
    return exit_code(reports)


def cmd_check_impl(ns: argparse.Namespace) -> int:
    from .impl import check_impl
    from .report import user_code_faults, write
    if ns.manifest:
        return cmd_check_manifest(ns)
    if not ns.spec:
        raise SpecError("<command line>", "spec", "give SPEC with --c/--py, or --manifest FILE")
    if bool(ns.c) == bool(ns.py):
        raise SpecError("<command line>", "--c/--py", "give exactly one of --c FILE or --py FILE_OR_MODULE")
    cflags = list(ns.cflags or []) + [f"-I{d}" for d in (ns.include or [])]
    from .loading import load_limited
    user_timeout = ns.user_timeout
    if ns.timeout is not None:
        sys.stderr.write("isval: warning: check-impl --timeout is deprecated; it means --user-timeout\n")
        user_timeout = ns.timeout
    spec = load_limited(ns.spec)
    bar = Progress.on(sys.stderr, 5 + ns.compare_samples + bool(ns.inverse) + ns.chi2,  # checks run
                      quiet=ns.quiet, as_json=ns.json)
    report = check_impl(spec, c=ns.c, py=ns.py, sample=ns.sample, pdf=ns.pdf, inverse=ns.inverse,
                        use_float=ns.float, precision=ns.precision,
                        compare_samples=ns.compare_samples, cflags=cflags,
                        points=ns.points, fd_points=ns.fd_points, normalisation_points=ns.normalisation_points,
                        coverage_points=ns.coverage_points, inverse_points=ns.inverse_points,
                        seed=ns.seed, user_timeout=user_timeout, chi2=ns.chi2, chi2_samples=ns.chi2_samples,
                        memory_limit=ns.memory_limit,
                        progress=_check_progress(bar))
    bar.close()
    if report.verdict == Status.ERROR:
        sys.stderr.write(f"isval: error: {printable(report.error)}\n")
        return 2
    write([report], sys.stdout, as_json=ns.json, version=__version__)
    _html(ns, [report], "check-impl")
    # a crash, NaN or hang of user code is a finding about the implementation: FAILED, exit 1
    # (as the JSON's exit_code says); exit 2 is only for input that cannot be checked
    for line in user_code_faults(report, ns.c or ns.py)[:1]:
        sys.stderr.write(f"isval: error: {line}\n")
    return 0 if report.verdict in (Status.PROVED, Status.VERIFIED) else 1


def _point_options(p: argparse.ArgumentParser, *, normalisation: int, coverage: int, inverse: int) -> None:
    """The per-check point counts that ``prove`` and ``check-impl`` share (their defaults differ)."""
    p.add_argument("--normalisation-points", type=int, default=normalisation,
                   help="RQMC points per replicate for the normalisation check (default %(default)s)")
    p.add_argument("--coverage-points", type=int, default=coverage,
                   help="jittered u points per param vector for the coverage check (default %(default)s)")
    p.add_argument("--inverse-points", type=int, default=inverse,
                   help="QMC points for the numeric inverse round trip (default %(default)s)")
    p.add_argument("--chi2-samples", type=int, default=2 ** 16,
                   help="i.i.d. samples of the --chi2 test (default %(default)s)")


def cmd_report(ns: argparse.Namespace) -> int:
    from .htmlreport import read_results, write_html_docs
    docs = [d for path in ns.results for d in read_results(path)]
    print(f"wrote {write_html_docs(docs, ns.html, version=__version__, command='report')}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="isval", description="Prove and check importance samplers.")
    ap.add_argument("--version", action="version", version=f"isval {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("prove", help="prove specs symbolically, then check them numerically")
    p.add_argument("paths", nargs="+", help="spec files or directories")
    p.add_argument("--timeout", type=float, default=8.0,
                   help="budget per spec in CPU seconds (default %(default)s): loading and derivation get "
                   "as much (at least 8 s), the symbolic steps as much in slices, the numeric checks 2x as much "
                   "(at least 2 s) in slices; replaying a spec's proof certificates gets max(30, 2x) s; each CPU "
                   "limit has a wall-clock backstop of 3x (replays: at least 10 s) that stretches with the machine's "
                   "load (up to 8x), so other jobs never decide a verdict; a check out of budget is UNKNOWN "
                   "(prove.total_bound states the whole bound)")
    p.add_argument("--points", type=int, default=4096,
                   help="QMC points for the identity check (default %(default)s)")
    _point_options(p, normalisation=2 ** 13, coverage=2 ** 12, inverse=2 ** 12)
    p.add_argument("--mass-points", type=int, default=2 ** 12,
                   help="coverage points that localise a failed normalisation (default %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", "-j", type=int, default=0, help="specs proved in parallel (default: cores)")
    p.add_argument("--explain", action="store_true", help="show J, det(JᵀJ) and the simplified product")
    p.add_argument("--chi2", action="store_true", help="also run a Pearson chi-square test (informational)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    p.add_argument("--write-proofs", action="store_true", help="write proof certificates to <spec dir>/.proofs/")
    p.add_argument("--check-proofs", action="store_true",
                   help="fail (exit 1) if a certificate is missing, stale or does not replay")
    p.add_argument("--no-proofs", action="store_true", help="ignore proof certificates (always search)")
    p.add_argument("--html", metavar="DIR", help="also write an HTML report with pictures to DIR/index.html")
    p.set_defaults(func=cmd_prove)

    g = sub.add_parser("gen", help="generate reference C and numpy code from specs")
    g.add_argument("paths", nargs="*", help="spec files or directories (default: specs/)")
    g.add_argument("-o", "--output", default="generated", help="output directory (default generated/)")
    g.add_argument("--lang", action="append", choices=("c", "numpy"), help="language (repeatable; default both)")
    g.add_argument("--check", action="store_true", help="fail (exit 1) if the output directory is stale")
    g.add_argument("--harness", metavar="DIR", help="write the isval_check.h in-situ harness to DIR")
    g.add_argument("--timeout", type=float, default=60.0,
                   help="budget per spec for loading and printing its code, seconds (default %(default)s)")
    g.set_defaults(func=cmd_gen)

    c = sub.add_parser("check-impl", help="check a hand-written C or Python implementation against a spec")
    c.add_argument("spec", nargs="?", help="spec file (or use --manifest)")
    c.add_argument("--manifest", metavar="FILE",
                   help="check every implementation of a manifest in one process (see isval_sym/manifest.py); "
                   "the entries' own fields set their options")
    c.add_argument("--no-cache", action="store_true",
                   help="with --manifest: do not read or write the reference cache "
                   "($ISVAL_CACHE_DIR, default ~/.cache/isval_sym)")
    c.add_argument("--jobs", "-j", type=int, default=0,
                   help="with --manifest: compilations and implementations in parallel (default: cores)")
    c.add_argument("--c", metavar="FILE", help="C source implementing <name>_sample and <name>_pdf")
    c.add_argument("--py", metavar="FILE_OR_MODULE", help="Python file or module with sample() and pdf()")
    c.add_argument("--sample", help="sample symbol/function name")
    c.add_argument("--pdf", help="pdf symbol/function name")
    c.add_argument("--inverse", help="inverse symbol/function name (checked as T⁻¹(T(u)) = u)")
    c.add_argument("--float", action="store_true", help="C float ABI (const float*, float*); = --precision float32")
    c.add_argument("--precision", choices=("float32", "float64", "auto"), default="auto",
                   help="precision model of every check (default auto: C follows its ABI, Python the "
                        "dtype of the arrays it returns)")
    c.add_argument("--compare-samples", action="store_true", help="also compare samples with the reference map")
    c.add_argument("--cflags", action="append", help="extra compiler flag (repeatable); $CC is respected")
    c.add_argument("-I", dest="include", action="append", help="include directory (repeatable)")
    c.add_argument("--points", type=int, default=2 ** 14,
                   help="Sobol points of the pdf/sample comparisons and the sanity check (default %(default)s)")
    c.add_argument("--fd-points", type=int, default=2 ** 14,
                   help="points of the self-consistency (finite-difference) check (default %(default)s)")
    _point_options(c, normalisation=2 ** 14, coverage=2 ** 14, inverse=2 ** 12)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--user-timeout", type=float, default=30.0,
                   help="time limit for each batched call into user code, seconds (default %(default)s)")
    c.add_argument("--timeout", type=float, default=None,
                   help="deprecated alias of --user-timeout (check-impl runs no symbolic step)")
    c.add_argument("--memory-limit", metavar="MB", type=megabytes, default=MEMORY_LIMIT_MB,
                   help=f"address-space limit of the worker running user code, MiB; 0: none (default {MEMORY_LIMIT_MB})")
    c.add_argument("--chi2", action="store_true", help="also run a Pearson chi-square test (informational)")
    c.add_argument("--json", action="store_true")
    c.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    c.add_argument("--html", metavar="DIR", help="also write an HTML report with pictures to DIR/index.html")
    c.set_defaults(func=cmd_check_impl)

    r = sub.add_parser("report", help="write the HTML report of saved --json results")
    r.add_argument("results", nargs="+", help="files written by isval prove/check-impl --json")
    r.add_argument("--html", metavar="DIR", required=True, help="write DIR/index.html and its pictures")
    r.set_defaults(func=cmd_report)
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    ns = build_parser().parse_args(argv)
    try:
        return int(ns.func(ns))
    except SpecError as err:
        sys.stderr.write(f"isval: error: {err}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("isval: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
