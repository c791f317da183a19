"""Batch mode: check every entry of an implementation manifest in one process.

What one-at-a-time ``check-impl`` runs repeat is done once here:

- each spec file is loaded once (``loading.load_limited``, under its budget) and compiled
  once (``compiled.compiled``, cached per spec object);
- the reference side (``impl.Reference``: Sobol points, edge probes, T at both, and
  ``impl_normalisation.Prepared``: the normalisation check's reference samples, p_in/pdf_ref
  there and the support points outside the image) is computed once per (spec, points,
  seed, precision) and, with a ``cache.ReferenceCache``, read from disk on the next run;
- C files are compiled once per (file, symbols, ABI, flags), in parallel (a thread pool
  over the compiler), and with a cache the built library is reused while nothing the
  compilation read has changed (``ReferenceCache.compile``);
- entries are checked ``jobs`` at a time: in ``jobs`` forked processes, the entries of one
  spec file in one process, which loads the spec, compiles their C files and checks them
  (so the spec and its references are made once, and no interpreter lock serialises the
  two cores' Python work); or, where fork is not available (or other threads run) or
  ``jobs`` is 1, in threads after every spec is loaded and every C file compiled.  Each
  entry's user code still runs in its own isolated worker, as in ``check-impl``; the
  workers are forked from one fork server per checking process (``isolate.forking``,
  started with the process, stopped at its exit: a fork, not an interpreter start and a
  numpy import, per entry), with the limits, containment and reports of a started worker.

Every entry goes through ``impl.check_impl`` with the same options as alone, so its
verdict is the one-at-a-time verdict; the shared pieces are deterministic functions of
their keys.  A spec that does not load or a C file that does not compile is an ERROR
report for that entry only (its message names the file); the other entries still run.
"""
from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import multiprocessing.util
import os
import shutil
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from typing import Callable, Optional, Sequence

from . import qmc
from .cache import ReferenceCache
from .compiled import compiled
from .errors import SpecError
from .impl import Reference, check_impl, normalisation_reference, reference
from .impl_normalisation import Prepared
from .isolate import ImplLoadError, compile_c, forking, make_workdir
from .loading import load_limited
from .manifest import Entry
from .model import Spec, SpecReport
from .results import Status


def _symbols(entry: Entry, spec: Spec) -> dict[str, Optional[str]]:
    """The C symbol names ``check_impl`` would use for this entry."""
    return {"sample": entry.sample or f"{spec.name}_sample", "pdf": entry.pdf or f"{spec.name}_pdf",
            "inverse": entry.inverse}


class Batch:
    """Per-process shared state of batch checks: loaded specs and references (thread-safe).

    ``cache``: a ``ReferenceCache`` (None: compute every reference, store nothing).
    ``jobs``: compilations and entries run in parallel (default: the number of cores).
    ``fork_server``: workers forked from a fork server (False: each started as in check-impl).
    """

    def __init__(self, cache: Optional[ReferenceCache] = None, jobs: int = 0,
                 fork_server: bool = True) -> None:
        self.cache = cache
        self.fork_server = fork_server
        self.jobs = max(1, jobs or os.cpu_count() or 1)
        self._specs: dict[str, Spec | SpecError] = {}
        self._refs: dict[tuple, Reference | Prepared] = {}
        self._lock = threading.Lock()
        self._key_locks: dict[object, threading.Lock] = {}
        self.timings: dict[str, float] = {}   # wall seconds of run()'s phases: load, compile, check

    def _once(self, key: object) -> threading.Lock:
        with self._lock:
            return self._key_locks.setdefault(key, threading.Lock())

    def spec(self, path: str) -> Spec:
        """The spec at ``path``, loaded once (SpecError, also remembered, if it does not load)."""
        with self._once(("spec", path)):
            if path not in self._specs:
                try:
                    spec = load_limited(path)
                    if isinstance(spec, Spec):   # a multi-lobe spec compiles its branches per check
                        compiled(spec)            # lambdify here, once, not in parallel threads
                    self._specs[path] = spec
                except SpecError as err:
                    self._specs[path] = err
        got = self._specs[path]
        if isinstance(got, SpecError):
            raise got
        return got

    def reference(self, spec: Spec, points: int, seed: int, precision: str) -> Reference:
        """The shared reference of (spec, points, seed, precision), from the cache when it has it."""
        key = (spec.path, points, seed, precision)
        with self._once(("ref", key)):
            if key not in self._refs:
                self._refs[key] = (self.cache.get_or_compute(spec, points, seed, precision)
                                   if self.cache is not None else reference(spec, points, seed, precision))
        got = self._refs[key]
        assert isinstance(got, Reference)
        return got

    def normalisation_reference(self, spec: Spec, points: int, seed: int, precision: str) -> Prepared:
        """The shared spec side of the normalisation check, from the cache when it has it."""
        key = ("normalisation", spec.path, points, seed, precision)
        with self._once(("ref", key)):
            if key not in self._refs:
                self._refs[key] = (self.cache.get_or_compute_normalisation(spec, points, seed, precision)
                                   if self.cache is not None else
                                   normalisation_reference(spec, points, seed, precision))
        got = self._refs[key]
        assert isinstance(got, Prepared)
        return got

    def check(self, entry: Entry, lib: Optional[str] = None) -> SpecReport:
        """Check one entry (``lib``: its C file compiled by :meth:`run`); carries the entry's expect."""
        t0 = time.perf_counter()
        try:
            spec = self.spec(entry.spec)
        except SpecError as err:
            return SpecReport(path=entry.spec, name=entry.name, verdict=Status.ERROR, assumptions=[],
                              checks=[], seconds=time.perf_counter() - t0, error=str(err),
                              expect=entry.expect)
        def ref(precision: str) -> Reference:
            return self.reference(spec, entry.points, entry.seed, precision)

        def norm_ref(precision: str, points: int) -> Prepared:
            return self.normalisation_reference(spec, points, entry.seed, precision)

        report = check_impl(spec, c=entry.c, py=entry.py, sample=entry.sample, pdf=entry.pdf,
                            inverse=entry.inverse, precision=entry.precision,
                            compare_samples=entry.compare_samples, cflags=list(entry.cflags),
                            points=entry.points, seed=entry.seed, user_timeout=entry.timeout,
                            lib=lib, ref=ref if isinstance(spec, Spec) else None,
                            norm_ref=norm_ref if isinstance(spec, Spec) else None)
        return dataclasses.replace(report, name=entry.name, expect=entry.expect,
                                   seconds=time.perf_counter() - t0)

    def _entry(self, e: Entry, lib: "str | ImplLoadError | None") -> SpecReport:
        """``check`` of one entry, or its ERROR report when its C file did not compile."""
        if isinstance(lib, ImplLoadError):
            return SpecReport(path=e.spec, name=e.name, verdict=Status.ERROR, assumptions=[],
                              checks=[], seconds=0.0, error=str(lib), expect=e.expect)
        return self.check(e, lib)

    def workers(self) -> "contextlib.AbstractContextManager[object]":
        """Where the entries' workers come from: a fork server, or (``fork_server`` False) none."""
        return forking() if self.fork_server else contextlib.nullcontext()

    def _run_forked(self, entries: Sequence[Entry], groups: list[list[int]],
                    finished: Callable[[int, SpecReport], None]) -> None:
        """Check ``groups`` (entry indices sharing a spec file) in ``jobs`` forked processes:
        each loads its group's spec, compiles its C files and checks its entries, so the
        spec, its references (computed or read from the cache) and its libraries are made
        once, in one process.  Cache counts are added to ``self.cache``'s."""
        global _FORKED
        _FORKED = (self, list(entries))
        qmc.load()         # imported once here, not once in each forked process
        try:
            ctx = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=min(self.jobs, len(groups)), mp_context=ctx,
                                     initializer=_start_workers) as pool:
                futures = [pool.submit(_check_group, g) for g in groups]
                for fut in as_completed(futures):
                    out, counts = fut.result()
                    if self.cache is not None:
                        for name, n in zip(_COUNTERS, counts):
                            setattr(self.cache, name, getattr(self.cache, name) + n)
                    for k, rep in out:
                        finished(k, rep)
        finally:
            _FORKED = None

    def _compile_all(self, entries: Sequence[Entry], work: list[str]
                     ) -> dict[int, str | ImplLoadError]:
        """Compile every distinct C build of ``entries`` in a thread pool; entry index -> lib or error."""
        builds: dict[tuple, list[int]] = {}
        for k, e in enumerate(entries):
            if not e.c:
                continue
            try:
                spec = self.spec(e.spec)
            except SpecError:
                continue                      # the entry becomes an ERROR report in check()
            sym = _symbols(e, spec)
            key = (e.c, tuple(sorted((r, n) for r, n in sym.items() if n)), e.precision, e.cflags)
            builds.setdefault(key, []).append(k)

        def build(key: tuple) -> str | ImplLoadError:
            source, sym, precision, cflags = key
            wd = make_workdir()
            work.append(wd)
            try:
                if self.cache is not None:
                    return self.cache.compile(source, dict(sym), precision == "float32", wd, cflags)
                return compile_c(source, dict(sym), precision == "float32", wd, cflags)[0]
            except ImplLoadError as err:
                return err

        out: dict[int, str | ImplLoadError] = {}
        with ThreadPoolExecutor(max_workers=self.jobs) as pool:
            for key, lib in zip(builds, pool.map(build, builds)):
                for k in builds[key]:
                    out[k] = lib
        return out

    def run(self, entries: Sequence[Entry],
            progress: Optional[Callable[[int, int, SpecReport], None]] = None) -> list[SpecReport]:
        """Check every entry; reports in manifest order.  ``progress(done, total, report)`` after each."""
        reports: list[Optional[SpecReport]] = [None] * len(entries)
        done = [0]

        def finished(k: int, rep: SpecReport) -> None:
            reports[k] = rep
            done[0] += 1
            if progress:
                progress(done[0], len(entries), rep)

        t0 = time.perf_counter()
        groups = _groups(entries)
        if self.jobs > 1 and len(groups) > 1 and _can_fork():
            self._run_forked(entries, groups, finished)
            self.timings = {"load": 0.0, "compile": 0.0, "check": time.perf_counter() - t0}
            return [r for r in reports if r is not None]
        work: list[str] = []
        try:
            for path in dict.fromkeys(e.spec for e in entries):   # load each spec once, in order
                try:
                    self.spec(path)
                except SpecError:
                    pass
            t1 = time.perf_counter()
            libs = self._compile_all(entries, work)
            t2 = time.perf_counter()
            lock = threading.Lock()

            def one(k: int) -> None:
                rep = self._entry(entries[k], libs.get(k))
                with lock:
                    finished(k, rep)

            with self.workers(), ThreadPoolExecutor(max_workers=self.jobs) as pool:
                list(pool.map(one, range(len(entries))))
            self.timings = {"load": t1 - t0, "compile": t2 - t1, "check": time.perf_counter() - t2}
            return [r for r in reports if r is not None]
        finally:
            for wd in work:
                shutil.rmtree(wd, ignore_errors=True)


_FORKED: Optional[tuple[Batch, list[Entry]]] = None
"""What a forked checking process inherits (set by ``Batch._run_forked`` before the fork)."""


_COUNTERS = ("hits", "misses", "corrupt", "lib_hits", "lib_misses")   # of a ReferenceCache


def _start_workers() -> None:
    """Initializer of a forked checking process: where its entries' workers come from
    (``Batch.workers``: one fork server for every group it checks), stopped when the process
    exits (a multiprocessing finalizer), so the server and its workers are reaped (their
    CPU counted) before the process ends."""
    global _WORKERS
    assert _FORKED is not None
    _WORKERS = _FORKED[0].workers()     # referenced here: not finalised early (nor in a fork of us)
    _WORKERS.__enter__()
    multiprocessing.util.Finalize(None, _WORKERS.__exit__, args=(None, None, None), exitpriority=100)


_WORKERS: Optional[contextlib.AbstractContextManager[object]] = None
"""The fork server context of a forked checking process (``_start_workers``)."""


def _check_group(group: list[int]) -> tuple[list[tuple[int, SpecReport]], tuple[int, ...]]:
    """In a forked process: load the group's spec, compile its C files, check its entries;
    the reports and the cache counts this added."""
    assert _FORKED is not None
    batch, entries = _FORKED
    c = batch.cache
    before = tuple(getattr(c, n) for n in _COUNTERS) if c is not None else (0,) * len(_COUNTERS)
    mine = [entries[k] for k in group]
    work: list[str] = []
    try:
        for path in dict.fromkeys(e.spec for e in mine):
            try:
                batch.spec(path)
            except SpecError:
                pass
        libs = batch._compile_all(mine, work)
        out = [(k, batch._entry(e, libs.get(j))) for j, (k, e) in enumerate(zip(group, mine))]
    finally:
        for wd in work:
            shutil.rmtree(wd, ignore_errors=True)
    after = tuple(getattr(c, n) for n in _COUNTERS) if c is not None else (0,) * len(_COUNTERS)
    return out, tuple(a - b for a, b in zip(after, before))


def _groups(entries: Sequence[Entry]) -> list[list[int]]:
    """Entry indices grouped by spec file (they share the spec's references), largest first."""
    by: dict[str, list[int]] = {}
    for k, e in enumerate(entries):
        by.setdefault(e.spec, []).append(k)
    return sorted(by.values(), key=lambda g: (-len(g), g[0]))


def _can_fork() -> bool:
    """Fork is available and safe: no other thread runs here (one could hold a lock the
    child would inherit held; e.g. a caller's own threads)."""
    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def check_manifest(entries: Sequence[Entry], *, cache: Optional[ReferenceCache] = None, jobs: int = 0,
                   progress: Optional[Callable[[int, int, SpecReport], None]] = None,
                   fork_server: bool = True) -> list[SpecReport]:
    """Check the manifest ``entries`` in one process (module doc); reports in manifest order."""
    return Batch(cache=cache, jobs=jobs, fork_server=fork_server).run(entries, progress)
