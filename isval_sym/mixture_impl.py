"""``isval check-impl`` for a multi-lobe spec.

The implementation's ``sample`` takes every input, the selecting one included, and its
``pdf`` must return the mixture density.  The checks:

- **self-consistency, per branch** (the spec's branch rule): points ``(t, v)`` of branch
  ``i`` are mapped to ``s = c_{i-1}(v) + w_i(v)·t`` (the midpoint ``t = 1/2`` when the
  selector is consumed), so the implementation is called where the spec selects branch
  ``i``; finite differences of its own sample over ``(t, v)`` must satisfy
  ``|det J_impl| · q_i(x) = w_i(v)`` (``fd.check_fd`` on ``mixture.branch_spec``);
- **pdf-vs-reference, normalisation, sanity, coverage** (and ``--compare-samples``): the
  single-map checks of ``impl`` on the whole sampler (``mixture.flat_spec``: the mixture
  pdf, the spec's selection), so the returned pdf must be ``Σ q_i``; a failure says when
  the implementation's pdf is one branch's density alone.
"""
from __future__ import annotations

import dataclasses
import os
import time
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import fd as fd_mod
from .compiled import vectorise
from .impl import (Context, guarded, impl_checks, open_implementation, precision_source, probe_precision,
                   resolve_precision, symbol_names)
from .isolate import MEMORY_LIMIT_MB, ImplLoadError
from .model import Spec
from .precision import Tolerance
from .mixture import Mixture, branch_label, branch_spec, cumulative, flat_spec
from .mixture_prove import worst
from .pipeline import Role, combine, roles_of, run_checks
from .results import CheckName, CheckResult, Localisation, SpecReport, Status


def branch_sample_fn(mix: Mixture, i: int, sample_only: Callable[[np.ndarray, np.ndarray], np.ndarray]
                     ) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The implementation restricted to branch ``i``, as a function of the branch inputs ``(t, v)``."""
    c = cumulative(mix)
    rest = mix.rest
    cols = tuple(rest) + mix.param_symbols
    lo_f = vectorise(c[i], cols)
    w_f = vectorise(mix.branches[i].weight, cols)
    bin_ = mix.branch_inputs
    pos = {u: k for k, u in enumerate(bin_)}

    def call(ub: np.ndarray, P: np.ndarray) -> np.ndarray:
        ub = np.asarray(ub, dtype=float).reshape(-1, len(bin_))
        N = len(ub)
        V = np.column_stack([ub[:, pos[u]] for u in rest]) if rest else np.zeros((N, 0))
        cv = np.hstack([V, np.asarray(P, dtype=float).reshape(N, -1)])
        t = ub[:, pos[mix.remap]] if mix.remap is not None else np.full(N, 0.5)
        s = np.broadcast_to(lo_f(cv), (N,)) + np.broadcast_to(w_f(cv), (N,)) * t
        full = np.column_stack([s if u == mix.selector else ub[:, pos[u]] for u in mix.inputs])
        return sample_only(full, P)
    return call


def check_branch_self_consistency(mix: Mixture, i: int, ctx: Context, points: int, seed: int) -> CheckResult:
    """FD identity of the implementation's sample on branch ``i`` against the spec's q_i and w_i."""
    spec = branch_spec(mix, i)
    q = vectorise(mix.branches[i].contribution, tuple(mix.outputs) + mix.param_symbols)

    def q_fn(x: np.ndarray, P: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, mix.m)
        return np.broadcast_to(q(np.hstack([x, np.asarray(P, dtype=float).reshape(len(x), -1)])), (len(x),))

    res = fd_mod.check_fd(spec, branch_sample_fn(mix, i, ctx.sample_only), q_fn, precision=ctx.tol.precision,
                          points=points, seed=seed)
    label = branch_label(mix, i)
    msg = res.message or ""
    if res.status == Status.FAILED:
        msg = f"{label}: implementation's sample and the spec's q_{i + 1} disagree: {msg}"
    else:
        msg = f"{label}: {msg}"
    where = res.where.merged({"branch": label}) if res.where is not None else None
    ev = dict(res.evidence, branch=label,
              rule=f"|det J_impl(t, v)| · q_{i + 1}(x) = w_{i + 1}(v) at s = c_{i} + w_{i + 1}·t")
    return dataclasses.replace(res, check=CheckName.SELF_CONSISTENCY, message=msg, where=where, evidence=ev)


def lone_lobe(mix: Mixture, f: np.ndarray, x: np.ndarray, P: np.ndarray) -> Optional[str]:
    """Which branch's density alone the values ``f`` at ``x`` equal (q_j, or q_j/w_j for a constant w_j)."""
    xs = tuple(mix.outputs) + mix.param_symbols
    cols = np.hstack([x, P])
    N = len(x)
    for j, b in enumerate(mix.branches):
        q = np.broadcast_to(vectorise(b.contribution, xs)(cols), (N,)).astype(float)
        cands = [("its contribution q", q)]
        if not b.weight.free_symbols:
            cands.append(("its lobe density q/w, the selection probability not applied", q / float(b.weight)))
        for what, v in cands:
            ok = np.isfinite(v) & np.isfinite(f) & (np.abs(f) > 0)
            if ok.sum() > N // 2 and np.all(np.abs(v[ok] - f[ok]) <= 1e-4 * np.abs(f[ok])):
                return (f"pdf equals {branch_label(mix, j)}'s density alone ({what}); "
                        "the mixture needs Σ over branches")
    if all(not b.weight.free_symbols for b in mix.branches):
        v = sum(np.broadcast_to(vectorise(b.contribution, xs)(cols), (N,)).astype(float) / float(b.weight)
                for b in mix.branches)
        ok = np.isfinite(v) & np.isfinite(f) & (np.abs(f) > 0)
        if ok.sum() > N // 2 and np.all(np.abs(v[ok] - f[ok]) <= 1e-4 * np.abs(f[ok])):
            return "pdf equals Σ q_i/w_i: the lobe densities summed without their selection probabilities"
    return None


def _diagnose_pdf(mix: Mixture, ctx: Context, res: CheckResult) -> CheckResult:
    """A failed pdf comparison: say whether the returned pdf is one branch's density alone."""
    if res.status != Status.FAILED:
        return res
    x, rp, _, _ = ctx.sampled()
    ok = np.all(np.isfinite(x), axis=1)
    if not ok.any():
        return res
    xk, Pk = x[ok], ctx.P[ok]
    for what, f in (("pdf", ctx.iso.pdf(xk, Pk)), ("returned pdf", None if rp is None else rp[ok])):
        if f is None:
            continue
        lone = lone_lobe(mix, np.asarray(f, dtype=float), xk, Pk)
        if lone:
            res.message = f"{res.message}; the implementation's {what}: {lone}"
            res.where = (res.where or Localisation({})).merged({"diagnosis": f"{what}: {lone}"})
            break
    return res


def _open(flat: Spec, *, c: Optional[str], py: Optional[str], sample: Optional[str], pdf: Optional[str],
          use_float: bool, cflags: Sequence[str], points: int, seed: int, user_timeout: float,
          memory_limit: float, lib: Optional[str], precision: Optional[str] = None
          ) -> "tuple[Context, Any, str] | str":
    """The check context on the whole sampler, the isolated implementation and where the
    precision model comes from (as ``impl.check_impl``), or the one-line error."""
    try:
        use_float, precision = resolve_precision(c=c, py=py, use_float=use_float, precision=precision)
    except ValueError as err:
        return str(err)
    symbols = symbol_names(flat, c=c, sample=sample, pdf=pdf, inverse=None)
    try:
        iso = open_implementation(flat, c=c, py=py, symbols=symbols, use_float=use_float, cflags=cflags,
                                  user_timeout=user_timeout, memory_limit=memory_limit, lib=lib)
    except ImplLoadError as err:
        return str(err)
    try:
        iso.require(symbols)
    except ImplLoadError as err:
        iso.close()
        return str(err)
    source = precision_source(c=c, use_float=use_float, precision=precision)
    if precision in (None, "auto"):
        precision = probe_precision(flat, iso, seed)
    ctx = Context(flat, iso, Tolerance(precision), points, seed)
    return ctx, iso, source


def check_mixture_impl(mix: Mixture, *, c: Optional[str] = None, py: Optional[str] = None,
                       sample: Optional[str] = None, pdf: Optional[str] = None, inverse: Optional[str] = None,
                       use_float: bool = False, precision: Optional[str] = None,
                       compare_samples: bool = False, cflags: Sequence[str] = (), points: int = 2 ** 14,
                       seed: int = 0, user_timeout: float = 30.0, fd_points: int = 2 ** 14,
                       normalisation_points: int = 2 ** 14, coverage_points: int = 2 ** 14,
                       chi2: bool = False, chi2_samples: int = 2 ** 16, memory_limit: Optional[float] = None,
                       progress: Optional[Callable[[str], None]] = None, lib: Optional[str] = None,
                       **_: Any) -> SpecReport:
    """Check an implementation of the multi-lobe spec ``mix`` (module doc)."""
    t0 = time.perf_counter()
    flat = flat_spec(mix)

    def error(msg: str) -> SpecReport:
        return SpecReport(path=mix.path, name=mix.name, verdict=Status.ERROR, assumptions=mix.assumptions(),
                          checks=[], seconds=time.perf_counter() - t0, error=msg)

    if inverse:
        return error("--inverse is not supported for a multi-lobe spec (the whole sampler is not injective)")
    setup = _open(flat, c=c, py=py, sample=sample, pdf=pdf, use_float=use_float, precision=precision, cflags=cflags,
                  points=points, seed=seed, user_timeout=user_timeout,
                  memory_limit=MEMORY_LIMIT_MB if memory_limit is None else memory_limit, lib=lib)
    if isinstance(setup, str):
        return error(setup)
    ctx, iso, source = setup
    try:
        branch_units = [(i, guarded(CheckName.SELF_CONSISTENCY, "fd",
                                    lambda ctx, i=i: check_branch_self_consistency(mix, i, ctx, fd_points, seed)))
                        for i in range(len(mix.branches))]
        groups, results = [], []
        for i, run in branch_units:
            if progress:
                progress(f"{CheckName.SELF_CONSISTENCY} ({branch_label(mix, i)})")
            t1 = time.perf_counter()
            r = run(ctx)
            r.seconds = r.seconds or time.perf_counter() - t1
            if r.status == Status.FAILED and branch_label(mix, i) not in r.message:
                r.message = f"{branch_label(mix, i)}: {r.message}"
            results.append(r)
            groups.append(combine([r], {CheckName.SELF_CONSISTENCY: Role.REQUIRED}))
        checks = [ch for ch in impl_checks(compare_samples=compare_samples, inverse=False, chi2=chi2,
                                           fd_points=fd_points, normalisation_points=normalisation_points,
                                           coverage_points=coverage_points, inverse_points=0,
                                           chi2_samples=chi2_samples, seed=seed)
                  if ch.name != CheckName.SELF_CONSISTENCY]
        rest = run_checks(checks, ctx, progress)
        rest = [_diagnose_pdf(mix, ctx, r) if r.check == CheckName.PDF_VS_REFERENCE else r for r in rest]
        for r in rest:
            if r.check == CheckName.COVERAGE:
                r.message = "whole sampler (selection, remap, every branch): " + r.message
        groups.append(combine(rest, roles_of(checks)))
        results += rest
    finally:
        iso.close()
    target = c or py
    return SpecReport(path=mix.path, name=f"{mix.name} [{os.path.basename(str(target))}]",
                      verdict=worst(groups), assumptions=mix.assumptions(), checks=results,
                      seconds=time.perf_counter() - t0, expect=None,
                      precision=dict(ctx.tol.model(), summary=ctx.tol.summary(), source=source))


