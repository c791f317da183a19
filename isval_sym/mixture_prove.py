"""``isval prove`` for a multi-lobe spec: per-branch single-map checks plus the mixture's own.

With ``c_i = w_1 + … + w_i`` and branch ``i`` the single-map spec ``mixture.branch_spec``
(inputs ``(t, v)`` with density ``w_i``, pdf ``q_i``):

- **weights**: ``Σ w_i = 1`` (symbolic under budget, else at QMC points of (v, params))
  and ``w_i >= 0`` (exact for constants, else at the same points);
- per branch, reusing ``prove``'s units unchanged: **identity** ``|det J_i|·q_i(T_i) = w_i``
  and **sign** ``q_i(T_i) >= 0`` (symbolic + QMC), **inverse** / **coverage** (the branch
  is injective and its image density is ``q_i``); every result names its branch;
- **mixture-pdf**: every ``q_i >= 0`` at support points, and ``pdf = Σ q_i`` (symbolic, else
  at the same points, with evidence; a failure says whether the pdf is one branch's density alone);
- **normalisation** ``∫ pdf dμ = 1`` and **coverage** of the whole sampler (selection,
  remap and branches as one piecewise map: ``mixture.flat_spec``).

Verdict: ``pipeline.combine`` per group (the mixture's checks, each branch's checks) and
the worst of them.  The mixture coverage is REQUIRED (it is what ties ``q_i`` to zero
outside branch ``i``'s image), and it is numeric, so a mixture is at best VERIFIED.
"""
from __future__ import annotations

import os
import time
from typing import Any, Optional

import numpy as np
import sympy as sp

from . import certificate, coverage, qmc
from .budget import cpu_backstop, run_limited
from .compiled import vectorise
from .derive import Derivation, derive
from .errors import SpecError
from .mixture import Mixture, branch_label, branch_spec, flat_spec
from .model import Spec
from .pipeline import Role, combine
from .prove import (ProveContext, ProveOptions, count_premises, identity_and_sign, injectivity, normalisation,
                    report_errors)
from .results import CheckName, CheckResult, Localisation, SpecReport, Status

_RANK = {Status.INFO: -1, Status.SKIPPED: -1, Status.PROVED: 0, Status.VERIFIED: 1, Status.UNKNOWN: 2, Status.ERROR: 3, Status.FAILED: 4}
SUM_SLICE = 0.05        # fraction of --timeout for each small symbolic equality (Σw = 1, pdf = Σq)
REL_TOL = 1e-9


# -- loading ------------------------------------------------------------------------------
def is_mixture_path(path: str) -> bool:
    """Whether ``path`` is a multi-lobe spec (False for anything the normal loader should report)."""
    from .spec import peek_document
    from .mixture_load import is_mixture_doc
    doc = peek_document(path)
    return isinstance(doc, dict) and is_mixture_doc(doc)


def _derive_branches(mix: Any) -> tuple[Any, list[Derivation]]:
    if not isinstance(mix, Mixture):
        raise SpecError(getattr(mix, "path", "?"), "spec", "expected a multi-lobe spec")
    return mix, [derive(branch_spec(mix, i)) for i in range(len(mix.branches))]


def load_and_derive_mixture(path: str, timeout: float) -> tuple[Mixture, list[Derivation]]:
    from .loading import LOAD_FLOOR_S, run_on_spec
    return run_on_spec(path, _derive_branches, max(timeout, LOAD_FLOOR_S), "loading and derivation (--timeout)")


# -- certificates ---------------------------------------------------------------------------
def branch_certificate_path(mix: Mixture, i: int) -> Optional[str]:
    """``<dir>/.proofs/<stem>.<label>.json`` beside the mixture's own certificate."""
    if not mix.path.endswith((".yaml", ".yml")) or not os.path.isfile(mix.path):
        return None
    d, base = os.path.split(mix.path)
    safe = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in mix.branches[i].label)
    return os.path.join(d, ".proofs", f"{os.path.splitext(base)[0]}.{safe}.json")


class BranchSession(certificate.Session):
    """A certificate session for a branch spec, whose certificate lives at ``path`` (the
    branch has no file of its own); replay and writing are the base class's."""

    def __init__(self, spec: Spec, mode: str, path: Optional[str]) -> None:
        super().__init__(spec, "off")
        self.mode = mode
        if mode == "off" or path is None:
            return
        self.path = path
        self.key = certificate.key(spec)
        self.doc = certificate.load(path)
        self.stale = self.doc is not None and self.doc.get("key") != self.key
        rec = ((self.doc or {}).get("checks") or {}) if not self.stale else {}
        self.recorded = rec if isinstance(rec, dict) else {}


# -- symbolic helpers -----------------------------------------------------------------------
def _is_zero(expr: sp.Expr) -> Optional[bool]:
    """True if ``expr`` simplifies to 0, False if it simplifies to a nonzero constant, else None."""
    for step in (lambda e: e, sp.expand, sp.simplify, lambda e: sp.simplify(sp.piecewise_fold(e))):
        e = step(expr)
        if e == 0:
            return True
        if not e.free_symbols and e.is_number and e.is_zero is False:
            return False
    return None


def zero_within(expr: sp.Expr, seconds: float) -> Optional[bool]:
    """:func:`_is_zero` in a child limited to ``seconds`` of CPU time (rounded up to whole
    seconds by the kernel) and killed after ``seconds`` x ``deadline.contention()`` of wall
    clock, so a busy machine does not change the answer (None when it did not finish)."""
    status, value = run_limited(_is_zero, expr, timeout=cpu_backstop(seconds, 1.0), cpu_limit=seconds)
    return value if status == "ok" else None


def _points(mix: Mixture, symbols: tuple[sp.Symbol, ...], n: int, seed: int) -> np.ndarray:
    """Sobol points over the inputs ``symbols`` (in (0,1)) x the param box, columns in that order."""
    k, p = len(symbols), len(mix.params)
    pts = qmc.sobol(k + p, n, seed)
    lo = np.array([q.lo_f for q in mix.params]); hi = np.array([q.hi_f for q in mix.params])
    if p:
        pts[:, k:] = lo + (hi - lo) * pts[:, k:]
    return pts


# -- the mixture's own checks ---------------------------------------------------------------
def check_weights(mix: Mixture, opts: ProveOptions) -> CheckResult:
    """Σ w_i = 1 and w_i >= 0 (module doc)."""
    t0 = time.perf_counter()
    ws = [b.weight for b in mix.branches]
    total = sp.Add(*ws)
    cols = tuple(mix.rest) + mix.param_symbols
    N = qmc.pow2_at_least(opts.points)
    pts = _points(mix, tuple(mix.rest), N, opts.seed)
    vals = np.column_stack([np.broadcast_to(vectorise(w, cols)(pts), (N,)) for w in ws])
    evidence: dict[str, Any] = {"weights": [sp.sstr(w) for w in ws], "points": N, "generator": "scrambled Sobol",
                                "seed": opts.seed, "tolerance": REL_TOL, "precision": "float64"}
    symbolic = zero_within(total - 1, SUM_SLICE * opts.timeout + 1.0)
    const = all(not w.free_symbols for w in ws)
    neg = np.flatnonzero(np.any(vals < 0, axis=1) | ~np.all(np.isfinite(vals), axis=1))
    dev = np.abs(vals.sum(axis=1) - 1.0)
    bad_sum = np.flatnonzero(dev > REL_TOL * 10)
    where: dict[str, Any] = {}
    if symbolic is False or len(bad_sum):
        i = int(bad_sum[0]) if len(bad_sum) else 0
        where = {"sum_of_weights": sp.sstr(total) if not total.free_symbols else float(vals[i].sum()),
                 "at": {str(s): float(pts[i, k]) for k, s in enumerate(cols)} if total.free_symbols else {},
                 "branches": {branch_label(mix, j): float(vals[i, j]) for j in range(len(ws))},
                 "meaning": "the selection thresholds c_i = w_1 + … + w_i must end at 1; otherwise part of "
                            "[0,1) selects no branch (sum < 1) or a branch is cut short (sum > 1)"}
        msg = f"the weights sum to {where['sum_of_weights']}, not 1"
        return CheckResult(CheckName.WEIGHTS, Status.FAILED, "symbolic" if symbolic is False else "qmc",
                           msg, evidence, Localisation(where), time.perf_counter() - t0)
    if len(neg):
        i = int(neg[0])
        j = int(np.argmin(vals[i]))
        where = {"branch": branch_label(mix, j), "weight": float(vals[i, j]),
                 "at": {str(s): float(pts[i, k]) for k, s in enumerate(cols)}, "points_negative": int(len(neg))}
        return CheckResult(CheckName.WEIGHTS, Status.FAILED, "qmc",
                           f"{branch_label(mix, j)}: weight {vals[i, j]:.6g} < 0 (or not finite)",
                           evidence, Localisation(where), time.perf_counter() - t0)
    status = Status.PROVED if symbolic and const else Status.VERIFIED
    method = ("symbolic (exact constants)" if status == Status.PROVED else
              ("symbolic sum, qmc sign" if symbolic else "qmc"))
    if symbolic is None:
        evidence["symbolic"] = "Σ w_i - 1 did not simplify to 0 within its slice"
    return CheckResult(CheckName.WEIGHTS, status, method,
                       f"Σ w_i = 1 {'exactly' if symbolic else f'within {REL_TOL * 10:g}'} and every w_i >= 0"
                       + ("" if status == Status.PROVED else f" at {N} points"),
                       evidence, None, time.perf_counter() - t0)


def check_mixture_pdf(mix: Mixture, opts: ProveOptions, flat: Spec) -> CheckResult:
    """pdf = Σ q_i: symbolic, else at support quadrature points x a param grid (module doc)."""
    from . import domains
    t0 = time.perf_counter()
    qs = [b.contribution for b in mix.branches]
    total = sp.Add(*qs)
    on_support = {rel: sp.true for rel in mix.support.where}   # equality is claimed on the support only
    symbolic = zero_within((mix.pdf - total).xreplace(on_support), SUM_SLICE * opts.timeout + 1.0)
    xs = tuple(mix.outputs) + mix.param_symbols
    f_pdf, f_sum = vectorise(mix.pdf, xs), vectorise(total, xs)
    f_q = [vectorise(q, xs) for q in qs]
    grid = qmc.param_grid(flat, 4, opts.seed)
    per = max(256, qmc.pow2_at_least(opts.points) // len(grid))
    X, P = [], []
    for theta in grid:
        sup = domains.sample_support(flat, theta, per, opts.seed)
        x = sup.x[sup.inside]
        X.append(x)
        P.append(np.broadcast_to(theta, (len(x), len(theta))))
    x = np.vstack(X)
    P = np.vstack(P) if mix.params else np.zeros((len(x), 0))
    cols = np.hstack([x, P])
    N = len(x)
    a = np.broadcast_to(f_pdf(cols), (N,)).astype(float)
    b = np.broadcast_to(f_sum(cols), (N,)).astype(float)
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    dev = np.abs(a - b) / scale
    bad = np.flatnonzero((dev > 1e-8) | (np.isfinite(a) != np.isfinite(b)))
    evidence: dict[str, Any] = {"points": N, "generator": "scrambled Sobol on the support", "seed": opts.seed,
                                "param_vectors": len(grid), "tolerance": 1e-8, "precision": "float64",
                                "contributions": [sp.sstr(q) for q in qs]}
    for j, f in enumerate(f_q):   # a contribution is a density: q_j < 0 anywhere on the support is a bug
        qv = np.broadcast_to(f(cols), (N,)).astype(float)
        neg = np.flatnonzero(np.isfinite(qv) & (qv < -1e-12 * np.maximum(np.abs(a), 1.0)))
        if len(neg):
            i = int(neg[np.argmin(qv[neg])])
            where = {"branch": branch_label(mix, j), "failing_points": int(len(neg)), "of": N,
                     "worst_support_point": {"x": [float(v) for v in x[i]], "params": [float(v) for v in P[i]],
                                             f"q_{j + 1}": float(qv[i])}}
            return CheckResult(CheckName.MIXTURE_PDF, Status.FAILED, "support points",
                               f"{branch_label(mix, j)}: its contribution q_{j + 1} is negative at {len(neg)} of "
                               f"{N} support points (min {float(qv[i]):.6g})", evidence, Localisation(where),
                               time.perf_counter() - t0)
    if symbolic is True and not len(bad):
        return CheckResult(CheckName.MIXTURE_PDF, Status.PROVED, "symbolic (pdf - Σ q_i simplifies to 0)",
                           "pdf = Σ_i q_i identically (confirmed at every support point)", evidence, None,
                           time.perf_counter() - t0)
    if symbolic is False or len(bad):
        where: dict[str, Any] = {"failing_points": int(len(bad)) if len(bad) else "all (symbolic)",
                                 "of": N}
        msg = (f"pdf ≠ Σ q_i at {len(bad)} of {N} support points" if len(bad)
               else "pdf - Σ q_i simplifies to a nonzero constant")
        if len(bad):
            i = int(bad[np.argmax(dev[bad])])
            where["worst_support_point"] = {"x": [float(v) for v in x[i]], "params": [float(v) for v in P[i]],
                              "pdf": float(a[i]), "sum_q": float(b[i])}
        lone = _single_lobe(mix, f_q, cols, a)
        if lone:
            where["diagnosis"] = lone
            msg += f"; {lone}"
        return CheckResult(CheckName.MIXTURE_PDF, Status.FAILED, "symbolic" if symbolic is False else "support points",
                           msg, evidence, Localisation(where), time.perf_counter() - t0)
    evidence["symbolic"] = "pdf - Σ q_i did not simplify to 0 within its slice"
    return CheckResult(CheckName.MIXTURE_PDF, Status.VERIFIED, "support points",
                       f"pdf = Σ q_i within 1e-8 (relative) at all {N} support points", evidence, None,
                       time.perf_counter() - t0)


def _single_lobe(mix: Mixture, f_q: list, cols: np.ndarray, a: np.ndarray) -> Optional[str]:
    """Whether the pdf is one branch's density alone: q_j, or q_j / w_j for a constant w_j."""
    N = len(a)
    for j, (b, f) in enumerate(zip(mix.branches, f_q)):
        q = np.broadcast_to(f(cols), (N,)).astype(float)
        cands = [("branch's contribution q", q)]
        if not b.weight.free_symbols:
            cands.append(("branch's lobe density q/w", q / float(b.weight)))
        for what, v in cands:
            ok = np.isfinite(v) & np.isfinite(a)
            if ok.sum() > N // 2 and np.all(np.abs(v[ok] - a[ok]) <= 1e-8 * np.maximum(np.abs(a[ok]), 1e-300)):
                return (f"pdf equals {branch_label(mix, j)}'s density alone ({what}); "
                        "the mixture needs Σ over branches")
    return None


# -- per-branch checks ------------------------------------------------------------------------
def _name_branch(mix: Mixture, i: int, results: list[CheckResult]) -> list[CheckResult]:
    label = branch_label(mix, i)
    for r in results:
        r.message = f"{label}: {r.message}" if r.message else label
        r.evidence["branch"] = label
        if r.where is not None:
            r.where = r.where.merged({"branch": label})
    return results


def branch_checks(mix: Mixture, i: int, deriv: Derivation, opts: ProveOptions) -> tuple[list[CheckResult], Any]:
    spec = branch_spec(mix, i)
    session = BranchSession(spec, opts.proofs, branch_certificate_path(mix, i))
    ctx = ProveContext(spec, deriv, opts, session)
    out = identity_and_sign(ctx)
    out += injectivity(ctx)
    count_premises(out)
    session.finish(SpecReport(path=spec.path, name=spec.name, verdict=Status.UNKNOWN, assumptions=[],
                              checks=out))
    return _name_branch(mix, i, out), session


BRANCH_ROLES = {CheckName.IDENTITY: Role.REQUIRED, CheckName.SIGN: Role.REQUIRED,
                CheckName.INVERSE: Role.INJECTIVITY, CheckName.COVERAGE: Role.INJECTIVITY}
MIXTURE_ROLES = {CheckName.WEIGHTS: Role.REQUIRED, CheckName.MIXTURE_PDF: Role.REQUIRED,
                 CheckName.NORMALISATION: Role.REQUIRED, CheckName.COVERAGE: Role.REQUIRED,
                 CheckName.CHI2: Role.INFO}


def worst(statuses: list[Status]) -> Status:
    return max(statuses, key=lambda s: _RANK[s])


def prove_mixture(mix: Mixture, opts: ProveOptions, derivs: list[Derivation]) -> SpecReport:
    """Every check of a multi-lobe spec (module doc)."""
    t0 = time.perf_counter()
    flat = flat_spec(mix)
    mine = [check_weights(mix, opts)]
    groups = []
    branch_results: list[CheckResult] = []
    for i, d in enumerate(derivs):
        res, _ = branch_checks(mix, i, d, opts)
        groups.append(combine(res, BRANCH_ROLES))
        branch_results += res
    mine.append(check_mixture_pdf(mix, opts, flat))
    fsession = certificate.Session(flat, opts.proofs)
    fctx = ProveContext(flat, None, opts, fsession)  # type: ignore[arg-type]  (normalisation reads no derivation)
    norm = normalisation(fctx)
    cov = coverage.check_coverage(flat, points=opts.coverage_points, seed=opts.seed)
    cov.message = "whole sampler (selection, remap, every branch): " + cov.message
    mine += [norm, cov]
    if opts.chi2:   # INFO: Pearson χ² of the whole sampler against the mixture pdf
        from . import chi2
        mine.append(chi2.chi2_check(flat, samples=opts.chi2_samples, seed=opts.seed))
    fsession.finish(SpecReport(path=mix.path, name=mix.name, verdict=Status.UNKNOWN, assumptions=[], checks=[norm]))
    groups.append(combine(mine, MIXTURE_ROLES))
    checks = mine[:1] + branch_results + mine[1:]
    return SpecReport(path=mix.path, name=mix.name, verdict=worst(groups), assumptions=mix.assumptions(),
                      checks=checks, seconds=time.perf_counter() - t0, expect=mix.expect)


def prove_mixture_path(path: str, opts: ProveOptions) -> SpecReport:
    """Load and prove one multi-lobe spec file; bad input is an ERROR report."""
    def run() -> SpecReport:
        mix, derivs = load_and_derive_mixture(path, opts.timeout)
        return prove_mixture(mix, opts, derivs)
    return report_errors(path, run)
