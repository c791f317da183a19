"""Regression-check a hand-written sampler (C or Python) against its spec.

The user's code runs isolated (``isolate``); every check below is a separate
:class:`CheckResult` with its own localisation:

1. ``self-consistency``: the FD identity sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u) on the
   implementation's *own* sample and pdf (``fd.check_fd``, precision per ABI).
2. ``pdf-vs-reference``: the implementation's pdf against the spec pdf (which is 0
   off the support) (a) at its own samples, (b) at the reference samples T(u),
   (c) on points spread over the whole support domain (``domains.sample_support``):
   a pdf wrong where this sampler never goes still breaks MIS.
3. ``sample-vs-reference`` (opt-in): sample(u) against the spec's T(u).
4. ``normalisation``: ∫_support pdf dμ = 1 (``numeric.check_normalisation``).
5. ``sanity``: samples finite and inside the support (with a round-off band), pdf
   finite and > 0 at own samples, a returned pdf equal to pdf(x); probed also at
   the edges u_k ∈ {0, largest value below 1} of the input cube.
6. ``coverage`` (``coverage.check_coverage_fns``) and ``inverse`` (with an inverse).

Tolerances follow the implementation precision (``precision.Tolerance``).  User crashes, time-outs,
exceptions and malformed outputs become FAILED checks; a compile error, a missing
symbol or a bad spec is an ERROR report.
"""
from __future__ import annotations

import dataclasses
import itertools
import os
import time
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import chi2 as chi2_mod
from . import coverage as coverage_mod
from . import fd as fd_mod
from . import inverse as inverse_mod
from . import impl_normalisation
from . import domains
from .compiled import compiled
from .domains import sample_support
from .errors import SpecError
from .isolate import MEMORY_LIMIT_MB, ImplLoadError, Isolated, UserCodeError, open_c, open_py
from .localise import constant_ratio, localise, rounded
from .model import CheckResult, Spec, SpecReport
from .numeric import check_normalisation
from .precision import COND_C, PRECISIONS, U_HI, Tolerance, from_dtype
from .qmc import input_param_points, param_bounds, param_grid
from .pipeline import Check, Role, combine, roles_of, run_checks
from .results import CheckName, Localisation, Status

GENERATOR = "scrambled Sobol (scipy.stats.qmc)"
SUPPORT_PARAM_SETS = 8
# ----------------------------------------------------------------------------- helpers

def _user_failure(check: str, method: str, err: UserCodeError, t0: float,
                  evidence: Optional[dict[str, Any]] = None) -> CheckResult:
    """A FAILED check for a crash / time-out / exception / malformed output in user code."""
    where = None
    if err.at:
        where = {"failing": 1, "total": 1, "crash_point": err.at, "kind": err.kind}
    return CheckResult(check=check, status=Status.FAILED, method=method, message=err.message,
                       evidence=dict(evidence or {}, user_error=err.kind, symbol=err.symbol),
                       where=where, seconds=time.perf_counter() - t0)


def guarded(name: CheckName, method: str, fn: Callable[["_Context"], CheckResult]
            ) -> Callable[["_Context"], CheckResult]:
    """``fn`` with a UserCodeError inside it turned into that check's FAILED result."""
    def run(ctx: "_Context") -> CheckResult:
        t0 = time.perf_counter()
        try:
            res = fn(ctx)
        except UserCodeError as err:
            return _user_failure(name, method, err, t0)
        res.seconds = time.perf_counter() - t0
        return res
    return run


def _edge_points(spec: Spec, precision: str) -> tuple[np.ndarray, np.ndarray]:
    """Grid probes of the input cube's edges (u_k in {0, U_HI}) x param corners and centre."""
    n, p = spec.n, len(spec.params)
    levels = [0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, U_HI[precision]]
    if n > 3:
        levels = [0.0, 0.5, U_HI[precision]]
    grid = np.array([g for g in itertools.product(levels, repeat=n)
                     if any(v in (0.0, U_HI[precision]) for v in g)], dtype=float)
    lo, hi = param_bounds(spec)
    pl = [np.array(c) for c in itertools.product(*[(l, (l + h) / 2, h) for l, h in zip(lo, hi)])] \
        if p else [np.zeros(0)]
    if len(pl) > 9:
        pl = pl[:1] + pl[-1:] + [(lo + hi) / 2]
    u = np.vstack([grid for _ in pl])
    P = np.vstack([np.broadcast_to(c, (len(grid), p)) for c in pl])
    return u, P


# ----------------------------------------------------------------------------- the checks

@dataclasses.dataclass(frozen=True)
class Reference:
    """The spec side of a check-impl run that does not depend on the implementation:
    Sobol points ``u``, ``P`` and the edge probes ``eu``, ``eP`` (per precision), with the
    spec's T at both (``x_ref``, ``ex_ref``).  Deterministic in (spec, points, seed,
    precision), so a batch run shares it and ``cache`` stores it."""

    u: np.ndarray
    P: np.ndarray
    eu: np.ndarray
    eP: np.ndarray
    x_ref: np.ndarray
    ex_ref: np.ndarray

    FIELDS = ("u", "P", "eu", "eP", "x_ref", "ex_ref")
    VERSION = 2     # 2: u and params rounded to the precision


def reference(spec: Spec, points: int, seed: int, precision: str) -> Reference:
    """The :class:`Reference` of ``spec`` for ``points`` Sobol points, ``seed`` and ``precision``
    (points and params rounded to the precision: the reference sees what the implementation sees)."""
    tol = Tolerance(precision)
    u, P = input_param_points(spec, points, seed)
    u, P = tol.round_inputs(u), tol.round_params(P)      # the inputs the implementation sees
    eu, eP = _edge_points(spec, precision)
    eP = tol.round_params(eP)
    T = compiled(spec).T
    with np.errstate(all="ignore"):
        return Reference(u=u, P=P, eu=eu, eP=eP, x_ref=T(u, P), ex_ref=T(eu, eP))


class _Context:
    """Shared evaluations (one round-trip each) reused by several checks."""

    def __init__(self, spec: Spec, iso: Isolated, tol: Tolerance, points: int, seed: int,
                 ref: Optional[Reference] = None,
                 norm_ref: Optional[Callable[[int], impl_normalisation.Prepared]] = None) -> None:
        self.spec, self.iso, self.tol, self.seed = spec, iso, tol, seed
        self.norm_ref = norm_ref    # normalisation points -> the spec side of that check (shared)
        self.u_names = [s.name for s in spec.inputs]
        self.x_names = [s.name for s in spec.outputs]
        self.p_names = [p.name for p in spec.params]
        self.p_ranges = [(p.lo_f, p.hi_f) for p in spec.params]
        self.T = compiled(spec).T
        self.ref_pdf_formula = compiled(spec).pdf
        if ref is None:
            ref = reference(spec, points, seed, tol.precision)
        self.u, self.P, self.eu, self.eP = ref.u, ref.P, ref.eu, ref.eP
        self.x_ref, self.ex_ref = ref.x_ref, ref.ex_ref
        self.N = len(self.u)
        self._sampled: Optional[tuple] = None

    def loc(self, u, P, bad, score=None, values=None) -> dict[str, Any]:
        return localise(u, bad, u_names=self.u_names, params=P, p_names=self.p_names,
                        p_ranges=self.p_ranges, score=score, values=values)

    def ref_pdf(self, x: np.ndarray, P: np.ndarray, masked: bool) -> np.ndarray:
        """Spec pdf at x; with ``masked`` 0 where x is outside the support."""
        with np.errstate(all="ignore"):
            f = np.asarray(self.ref_pdf_formula(x, P), dtype=float)
        if masked:
            f = np.where(domains.margin(self.spec, x, P, self.tol.band) > 0, f, 0.0)
        return f

    def pdf_conditioning(self, x: np.ndarray, P: np.ndarray, value: Optional[np.ndarray]) -> np.ndarray:
        """How much the spec pdf moves at x when x and params move by one rounding (N,)."""
        return self.tol.conditioning(self.ref_pdf_formula, x, P, seed=self.seed + 7, value=value)

    def margin_conditioning(self, u: np.ndarray, P: np.ndarray) -> np.ndarray:
        """How much the support margin of the spec's T(u) moves when u, params move by one rounding."""
        def marg(uu: np.ndarray, PP: np.ndarray) -> np.ndarray:
            return domains.margin(self.spec, self.T(uu, PP), PP, self.tol.band)
        c = self.tol.conditioning(marg, u, P, seed=self.seed + 11, clip=(0.0, self.tol.u_hi))
        return np.where(np.isfinite(c), c, 0.0)

    def sample_only(self, u: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The implementation's x = sample(u) (without a returned pdf)."""
        return self.iso.sample(u, P)[0]

    def sampled(self):
        """(x, returned_pdf | None) at the Sobol points and at the edge probes: one call."""
        if self._sampled is None:
            x, rp = self.iso.sample(np.vstack([self.u, self.eu]), np.vstack([self.P, self.eP]))
            N = self.N
            self._sampled = (x[:N], None if rp is None else rp[:N],
                             x[N:], None if rp is None else rp[N:])
        return self._sampled

    def evidence(self, **kw: Any) -> dict[str, Any]:
        return dict({"points": self.N, "generator": GENERATOR, "seed": self.seed,
                     "precision": self.tol.precision, "tolerance": self.tol.describe(),
                     "precision_model": self.tol.model()}, **kw)


Context = _Context   # the check context, public for the multi-lobe pipeline (mixture_impl)


def check_self_consistency(ctx: _Context, points: int, seed: int) -> CheckResult:
    """FD identity on the implementation's own sample and pdf."""
    tol = ctx.tol

    def roundoff(u: np.ndarray, P: np.ndarray, x: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            ref = ctx.T(u, P)
            err = np.max(np.abs(x - ref) / np.maximum(1.0, np.abs(ref)), axis=1)
        return np.all(np.isfinite(ref), axis=1) & (err <= tol.rtol)

    res = fd_mod.check_fd(ctx.spec, ctx.sample_only, ctx.iso.pdf, precision=tol.precision,
                          points=points, seed=seed, roundoff=roundoff)
    msg = res.message
    if res.status == Status.FAILED and msg and not msg.startswith("implementation"):
        msg = f"implementation's own sample and pdf disagree: {msg}"
    return dataclasses.replace(res, check=CheckName.SELF_CONSISTENCY, message=msg)


def check_pdf_vs_reference(ctx: _Context) -> CheckResult:
    """Implementation pdf vs spec pdf at own samples, reference samples and over the support."""
    spec, tol, iso = ctx.spec, ctx.tol, ctx.iso
    x_impl, _, _, _ = ctx.sampled()
    fin_a = np.all(np.isfinite(x_impl), axis=1)
    xa = np.where(fin_a[:, None], x_impl, 0.0)
    fin_b = np.all(np.isfinite(ctx.x_ref), axis=1)
    xb = np.where(fin_b[:, None], ctx.x_ref, 0.0)
    # (c): the whole support domain at a few param vectors
    grid = param_grid(spec, SUPPORT_PARAM_SETS if spec.params else 1, ctx.seed)
    per = max(256, ctx.N // len(grid))
    xs, Ps, cells, names = [], [], [], []
    for j, pv in enumerate(grid):
        S = sample_support(spec, pv, per, ctx.seed + 1 + j)
        xs.append(S.x)
        Ps.append(np.broadcast_to(pv, (len(S.x), len(pv))))
        cells.append(S.cell)
        names = S.cell_names
    xc, Pc = np.vstack(xs), np.vstack(Ps)
    cell_c = np.concatenate(cells)
    f = iso.pdf(np.vstack([xa, xb, xc]), np.vstack([ctx.P, ctx.P, Pc]))
    N = ctx.N
    fa, fb, fc = f[:N], f[N:2 * N], f[2 * N:]
    ra = ctx.ref_pdf(xa, ctx.P, masked=False)
    rb = ctx.ref_pdf(xb, ctx.P, masked=False)
    marg_c = domains.margin(spec, xc, Pc, tol.band)
    in_band = np.abs(marg_c) <= tol.band
    rc = np.where(marg_c > 0, ctx.ref_pdf(xc, Pc, masked=False), 0.0)

    cond_a = ctx.pdf_conditioning(xa, ctx.P, ra)
    cond_b = ctx.pdf_conditioning(xb, ctx.P, rb)
    cond_c = np.where(marg_c > 0, ctx.pdf_conditioning(xc, Pc, None), 0.0)

    def compare(fi, ri, use, cond):
        ok_ref = np.isfinite(ri)
        bad = use & ok_ref & ~(np.isfinite(fi) & tol.close(fi, ri, cond))
        return bad, int((use & ~ok_ref).sum())

    bad_a, skip_a = compare(fa, ra, fin_a, cond_a)
    bad_b, skip_b = compare(fb, rb, fin_b, cond_b)
    bad_c, skip_c = compare(fc, rc, ~in_band, cond_c)
    n_cond = int((tol.close(fa, ra, cond_a) & ~tol.close(fa, ra) & fin_a).sum()
                 + (tol.close(fb, rb, cond_b) & ~tol.close(fb, rb) & fin_b).sum())
    outside = marg_c < -tol.band
    parts = {
        "at_own_samples": {"points": int(fin_a.sum()), "failing": int(bad_a.sum()),
                           "skipped_reference_nonfinite": skip_a},
        "at_reference_samples": {"points": int(fin_b.sum()), "failing": int(bad_b.sum()),
                                 "skipped_reference_nonfinite": skip_b},
        "over_support": {"points": int(len(xc)), "param_sets": len(grid),
                         "outside_support_points": int(outside.sum()),
                         "boundary_band_skipped": int(in_band.sum()),
                         "failing": int(bad_c.sum()),
                         "failing_outside_support": int((bad_c & outside).sum())},
    }
    ev = ctx.evidence(parts=parts, reference="spec pdf (sympy lambdify, float64), 0 off the support",
                      accepted_by_conditioning=n_cond,
                      support_points=f"domains.sample_support, {per} per param set, seeds {ctx.seed + 1}..")
    if not (bad_a.any() or bad_b.any() or bad_c.any()):
        return CheckResult(CheckName.PDF_VS_REFERENCE, Status.VERIFIED, "compare",
                           f"pdf matches the spec pdf at {int(fin_a.sum() + fin_b.sum() + (~in_band).sum())} "
                           "points (own samples, reference samples, whole support)", ev)
    where: dict[str, Any] = {}
    msgs = []
    with np.errstate(all="ignore"):
        for key, bad, fi, ri, x in (("at_own_samples", bad_a, fa, ra, xa),
                                    ("at_reference_samples", bad_b, fb, rb, xb)):
            if bad.any():
                rel = np.abs(fi - ri) / np.maximum(np.abs(ri), tol.atol)
                w = ctx.loc(ctx.u, ctx.P, bad, score=rel,
                            values={"x": x, "pdf_impl": fi, "pdf_ref": ri})
                cr = _pdf_ratio(np.where(bad, fi / ri, np.nan))
                if cr:
                    w["constant_ratio"] = cr
                where[key] = w
                msgs.append(f"{int(bad.sum())}/{len(bad)} {key.replace('_', ' ')}")
        if bad_c.any():
            rel = np.abs(fc - rc) / np.maximum(np.abs(rc), tol.atol)
            w = localise(np.zeros((len(xc), 0)), bad_c, u_names=[], params=Pc, p_names=ctx.p_names,
                         p_ranges=ctx.p_ranges, score=rel,
                         values={"x": xc, "pdf_impl": fc, "pdf_ref": rc})
            w.pop("u_cells", None)
            w["x_bbox"] = {nm: [rounded(xc[bad_c, k].min(), 6), rounded(xc[bad_c, k].max(), 6)]
                           for k, nm in enumerate(ctx.x_names)}
            w["support_cells"] = _cell_counts(cell_c, bad_c, names)
            n_out = int((bad_c & outside).sum())
            if n_out:
                w["outside_support"] = {"failing": n_out, "of": int(outside.sum()),
                                        "meaning": "pdf nonzero where the spec pdf is 0 (off the support)"}
            cr = _pdf_ratio(np.where(bad_c & (rc > 0), fc / rc, np.nan))
            if cr:
                w["constant_ratio"] = cr
            where["over_support"] = w
            msgs.append(f"{int(bad_c.sum())}/{len(xc)} support points"
                        + (f" ({n_out} of them off the support, where the spec pdf is 0)" if n_out else ""))
    return CheckResult(CheckName.PDF_VS_REFERENCE, Status.FAILED, "compare",
                       "pdf differs from the spec pdf at " + "; ".join(msgs), ev, Localisation.nested(where))


def _pdf_ratio(ratio: np.ndarray) -> Optional[dict[str, Any]]:
    """A constant k = pdf_impl / pdf_ref over the failing points, if there is one."""
    cr = constant_ratio(ratio)
    if cr:
        cr["meaning"] = (f"implementation pdf = {cr['ratio']} x spec pdf "
                         f"({'too large' if cr['ratio'] > 1 else 'too small'}: a wrong constant or a "
                         "missing/extra factor)")
    return cr


def _cell_counts(cell: np.ndarray, bad: np.ndarray, names: Sequence[str]) -> list[dict[str, Any]]:
    out = []
    for c in np.unique(cell[bad]):
        inside = cell == c
        out.append({"cell": names[c] if 0 <= c < len(names) else "outside the domain",
                    "failing": int((inside & bad).sum()), "count": int(inside.sum()),
                    "fail_fraction": rounded((inside & bad).sum() / inside.sum(), 4)})
    out.sort(key=lambda d: (-d["fail_fraction"], -d["failing"]))
    return out


def check_sample_vs_reference(ctx: _Context) -> CheckResult:
    """sample(u) equals the spec's T(u) to RTOL·max(1, |T(u)|) per coordinate."""
    tol = ctx.tol
    x_impl, _, _, _ = ctx.sampled()
    ref = ctx.x_ref
    use = np.all(np.isfinite(ref), axis=1)
    with np.errstate(all="ignore"):
        err = np.max(np.abs(x_impl - ref) / np.maximum(1.0, np.abs(ref)), axis=1)
    bad = use & ~(err <= tol.rtol)
    ev = ctx.evidence(tolerance=f"|x-T(u)| <= {tol.rtol:.3g}*max(1,|T(u)|) per coordinate "
                                f"(8*sqrt(eps), {tol.precision})",
                      skipped_reference_nonfinite=int((~use).sum()))
    if not bad.any():
        return CheckResult(CheckName.SAMPLE_VS_REFERENCE, Status.VERIFIED, "compare",
                           f"sample(u) = T(u) at {int(use.sum())} points", ev)
    w = ctx.loc(ctx.u, ctx.P, bad, score=err, values={"x_impl": x_impl, "x_ref": ref})
    return CheckResult(CheckName.SAMPLE_VS_REFERENCE, Status.FAILED, "compare",
                       f"sample(u) differs from the spec's T(u) at {int(bad.sum())}/{ctx.N} points "
                       f"(max deviation {np.nanmax(np.where(bad, err, np.nan)):.3g})", ev, w)


def check_sanity(ctx: _Context) -> CheckResult:
    """Finite samples inside the support, finite positive pdf at them, returned pdf = pdf(x).

    Support membership: a sample is outside when its relative margin is below
    ``-(band + COND_C·cond)`` (cond: the margin's conditioning at u, ``precision``).  At an
    exact edge of the input cube (a probe with some u_k in {0, U_HI}) a finite sample off
    the support by at most ``edge_bound`` is an *edge warning* (printed with its distance;
    not a failure); beyond it, or at a Sobol point, it is a failure.  NaN/Inf is a failure
    everywhere, edges included (u = 0 occurs with float RNGs).
    """
    spec, tol, iso = ctx.spec, ctx.tol, ctx.iso
    x, rp, ex, erp = ctx.sampled()
    u = np.vstack([ctx.u, ctx.eu])
    P = np.vstack([ctx.P, ctx.eP])
    X = np.vstack([x, ex])
    Xref = np.vstack([ctx.x_ref, ctx.ex_ref])
    N = ctx.N
    at_edge = np.zeros(len(u), dtype=bool)
    at_edge[N:] = True
    ref_ok = np.all(np.isfinite(Xref), axis=1)     # where T(u) itself is finite
    fin = np.all(np.isfinite(X), axis=1)
    Xs = np.where(fin[:, None], X, 0.0)
    f = iso.pdf(Xs, P)
    fref = ctx.ref_pdf(Xs, P, masked=False)
    cond_f = ctx.pdf_conditioning(Xs, P, fref)
    marg = domains.margin(spec, Xs, P, tol.band)
    bound = tol.band + COND_C * ctx.margin_conditioning(u, P)
    off = fin & (marg < -bound)
    edge_warn = off & at_edge & (marg >= -np.maximum(tol.edge_bound, bound))
    problems: dict[str, np.ndarray] = {}
    problems["nonfinite_sample"] = ref_ok & ~fin
    problems["outside_support"] = off & ~edge_warn
    problems["nonfinite_pdf"] = fin & ~np.isfinite(f) & np.isfinite(fref)
    problems["negative_pdf"] = fin & (f < 0)
    # pdf == 0 at a sample: a bug unless the true pdf there is within the underflow floor
    # (plus the formula's conditioning): float32 underflow is round-off
    floor = tol.atol + COND_C * cond_f
    problems["zero_pdf"] = fin & (f == 0) & (np.abs(fref) > floor) & (marg > bound)
    underflow = fin & (f == 0) & ~(np.abs(fref) > floor)
    returned = None
    if rp is not None:
        returned = np.concatenate([rp, erp])
        with np.errstate(all="ignore"):
            problems["returned_pdf_differs"] = fin & np.isfinite(f) & ~tol.close(returned, f, cond_f)
    counts = {k: {"sobol": int(v[:N].sum()), "edges": int(v[N:].sum())} for k, v in problems.items()}
    warnings = _edge_warnings(ctx, u, P, X, marg, edge_warn)
    ev = ctx.evidence(edge_probes=len(ctx.eu),
                      edge_levels=f"u_k in {{0, 1/8, ..., 7/8, {tol.u_hi!r} (largest {tol.precision} below 1)}}, "
                      "at least one coordinate at an edge; params at lo, centre, hi",
                      support_band=f"relative margin {tol.band:.3g} (64*eps) + {COND_C:g}*conditioning "
                                   "of the margin at u",
                      edge_bound=f"off the support by <= {tol.edge_bound:.3g} (8*sqrt(eps)) at an exact "
                                 "edge: warning",
                      counts=counts, edge_warnings=warnings,
                      zero_pdf_underflow=int(underflow.sum()),
                      skipped_reference_nonfinite=int((~ref_ok).sum()),
                      returned_pdf=rp is not None)
    warn_msg = ""
    if warnings["count"]:
        worst = warnings["worst"][0]
        warn_msg = (f"; warning: {warnings['count']} sample(s) at exact edges of [0,1)^n just off the "
                    f"support (max distance {warnings['max_distance']:.3g} <= {tol.edge_bound:.3g}, "
                    f"e.g. u={worst['u']})")
    bad = np.zeros(len(u), dtype=bool)
    for v in problems.values():
        bad |= v
    if not bad.any():
        return CheckResult(CheckName.SANITY, Status.VERIFIED, "pointwise",
                           f"samples finite and inside the support, pdf finite and > 0 at {len(u)} "
                           "samples (incl. edges)" + (", returned pdf = pdf(x)" if rp is not None else "")
                           + warn_msg, ev)
    values = {"x": X, "pdf": f}
    if returned is not None:
        values["returned_pdf"] = returned
    where: dict[str, Any] = {}
    msgs = []
    labels = {"nonfinite_sample": "sample is NaN/Inf", "outside_support": "sample outside the support",
              "nonfinite_pdf": "pdf is NaN/Inf at own sample", "negative_pdf": "pdf < 0 at own sample",
              "zero_pdf": "pdf = 0 at own sample",
              "returned_pdf_differs": "pdf returned by sample() differs from pdf(x)"}
    for key, mask in problems.items():
        if not mask.any():
            continue
        score = None
        if key == "returned_pdf_differs":
            with np.errstate(all="ignore"):
                score = np.abs(returned - f) / np.maximum(np.abs(f), tol.atol)
        elif key == "outside_support":
            score = -marg
        w = ctx.loc(u, P, mask, score=score, values=values)
        if key == "returned_pdf_differs":
            with np.errstate(all="ignore"):
                cr = constant_ratio(np.where(mask, returned / f, np.nan))
            if cr:
                cr["meaning"] = f"returned pdf = {cr['ratio']} x pdf(x)"
                w["constant_ratio"] = cr
        w["at_edges"] = int(mask[N:].sum())
        where[key] = w
        n_e = int(mask[N:].sum())
        first = int(np.flatnonzero(mask)[0])
        at = "" if key == "outside_support" else f", first at u={_fmt_u(u[first])}"
        if key == "outside_support":
            at = f", max distance {float(np.max(-marg[mask])):.3g} (bound {float(np.max(bound[mask])):.3g})"
        msgs.append(f"{labels[key]} at {int(mask.sum())} point(s)"
                    + (f" ({n_e} at the edges of [0,1)^n)" if n_e else "") + at)
    return CheckResult(CheckName.SANITY, Status.FAILED, "pointwise", "; ".join(msgs) + warn_msg, ev,
                       Localisation.nested(where))


def _fmt_u(u: np.ndarray) -> str:
    return "(" + ", ".join(repr(float(v)) for v in u) + ")"


def _edge_warnings(ctx: _Context, u: np.ndarray, P: np.ndarray, X: np.ndarray, marg: np.ndarray,
                   mask: np.ndarray) -> dict[str, Any]:
    """The edge-warning class: count, max distance off the support, the worst points."""
    idx = np.flatnonzero(mask)
    out: dict[str, Any] = {"count": int(len(idx)), "bound": ctx.tol.edge_bound}
    if not len(idx):
        return out
    order = idx[np.argsort(marg[idx])][:5]
    out["max_distance"] = float(-marg[order[0]])
    out["worst"] = [{"u": [float(v) for v in u[i]], "params": [float(v) for v in P[i]],
                     "x": [float(v) for v in X[i]], "distance": float(-marg[i])} for i in order]
    return out


def normalisation_reference(spec: Spec, points: int, seed: int, precision: str) -> impl_normalisation.Prepared:
    """The spec side of check-impl's normalisation check (``impl_normalisation.prepare`` with
    the check's options at ``precision``'s support band); deterministic in its arguments."""
    return impl_normalisation.prepare(spec, points=points, seed=seed, band=Tolerance(precision).band)


def check_normalisation_impl(ctx: _Context, points: int, seed: int) -> CheckResult:
    """∫_support pdf dμ = 1 for the implementation's pdf: importance-sampled with the spec's
    sampler plus the stray mass (``impl_normalisation``); plain RQMC for a broken spec."""
    if impl_normalisation.is_reference(ctx.spec):
        prep = ctx.norm_ref(points) if ctx.norm_ref is not None else \
            normalisation_reference(ctx.spec, points, seed, ctx.tol.precision)
        return impl_normalisation.check(ctx.spec, ctx.iso.pdf, points=points, seed=seed, eps=ctx.tol.eps,
                                        band=ctx.tol.band, precision=ctx.tol.precision, prepared=prep)
    res = check_normalisation(ctx.spec, pdf_fn=ctx.iso.pdf, points=points, seed=seed)
    res.evidence = dict(res.evidence, precision=ctx.tol.precision, pdf="implementation (isolated)")
    if ctx.tol.precision != "float64" and res.status == Status.FAILED:
        res = _rejudge_low_precision(res, ctx.tol)
    return res


def _rejudge_low_precision(res: CheckResult, tol: Tolerance) -> CheckResult:
    """A float32 pdf's constants are rounded (1/pi to 4e-8): accept |I - 1| <= k se + 64 eps.

    Only rows with a finite, non-negative pdf everywhere qualify; anything else keeps
    the FAILED verdict of ``numeric.check_normalisation``.
    """
    ev = res.evidence
    rows, k = ev.get("param_sets"), ev.get("t_quantile")
    if not rows or k is None:
        return res
    floor = 64.0 * tol.eps
    for row in rows:
        if row.get("nonfinite_pdf") or row.get("negative_pdf"):
            return res
        if abs(row["integral"] - 1.0) > k * row["se"] + floor:
            return res
    noisy = any(k * row["se"] > ev.get("resolution", 1e-3) for row in rows)
    ev = dict(ev, tolerance=f"|I-1| <= {k}*se + {floor:.3g} (64*eps, {tol.precision} pdf)")
    status = Status.UNKNOWN if noisy else Status.VERIFIED
    msg = (f"∫ pdf dμ = 1 within {k}*se + {floor:.3g} ({tol.precision} round-off of the pdf) "
           f"at {len(rows)} param vector(s)") if not noisy else "integral not resolved"
    return dataclasses.replace(res, status=status, message=msg, evidence=ev, where=None)


def check_coverage_impl(ctx: _Context, points: int, seed: int) -> CheckResult:
    """Global coverage of the implementation's samples against its own pdf (coverage module).

    Coverage tests the distribution; membership is the sanity check's (at the precision's
    band).  So below float64, a direction within ``edge_bound`` of the unit sphere is
    normalised before it is binned (a float32 GGX normal at small alpha is ~1e-5 off the
    sphere: cancellation in 1 + (alpha^2 - 1) u1), and a sample within the support band
    of a ``where`` boundary counts inside."""
    sample_fn = ctx.sample_only
    if ctx.tol.precision != "float64" and ctx.spec.support.domain == "sphere":
        lim = ctx.tol.edge_bound

        def sample_fn(u: np.ndarray, P: np.ndarray) -> np.ndarray:
            x = ctx.sample_only(u, P)
            with np.errstate(all="ignore"):
                r = np.sqrt(np.sum(x * x, axis=1))
                near = np.isfinite(r) & (np.abs(r - 1.0) <= lim)
                return np.where(near[:, None], x / np.where(near, r, 1.0)[:, None], x)
    band = ctx.tol.band if ctx.tol.precision != "float64" else 0.0
    res = coverage_mod.check_coverage_fns(ctx.spec, sample_fn, ctx.iso.pdf, points=points, seed=seed,
                                          band=band)
    res.evidence = dict(res.evidence, precision=ctx.tol.precision)
    return res


def check_inverse_impl(ctx: _Context, points: int, seed: int) -> CheckResult:
    """inverse(sample(u)) = u, by the same rule as a spec's inverse (inverse module).

    No wrap-around is forgiven: returning 0.999 for u = 0.001 is a wrong inverse.  The
    tolerance is 8·sqrt(eps) of the implementation's precision.
    """
    res = inverse_mod.check_inverse_numeric(ctx.spec, inverse_fn=ctx.iso.inverse,
                                            sample_fn=ctx.sample_only,
                                            points=points, seed=seed, tol=ctx.tol.rtol)
    res.method = "round-trip (qmc)"
    res.evidence["precision"] = ctx.tol.precision
    return res


# ----------------------------------------------------------------------------- entry point

PROBE_POINTS = 8


def probe_precision(spec: Spec, iso: Isolated, seed: int) -> str:
    """float32 if the implementation returns float32 (or float16) arrays from sample or pdf.

    One small call of each at interior points; a user error here leaves float64 (the
    checks then report that error themselves, the role being poisoned)."""
    u, P = input_param_points(spec, PROBE_POINTS, seed)
    u = np.clip(u, 0.125, 0.875)
    try:
        x, _ = iso.sample(u, P)
        iso.pdf(np.where(np.isfinite(x), x, 0.0), P)
    except UserCodeError:
        pass
    return from_dtype(*iso.dtypes.get("sample", []), *iso.dtypes.get("pdf", []))


def impl_checks(*, compare_samples: bool, inverse: bool, chi2: bool, fd_points: int,
                normalisation_points: int, coverage_points: int, inverse_points: int,
                chi2_samples: int, seed: int) -> list[Check["_Context"]]:
    """The checks of ``check-impl``, in order; every one is REQUIRED but the χ² (INFO)."""
    def unit(name: CheckName, method: str, fn: Callable[["_Context"], CheckResult],
             role: Role = Role.REQUIRED) -> Check["_Context"]:
        return Check(name, role, guarded(name, method, fn))

    checks = [unit(CheckName.SELF_CONSISTENCY, "fd", lambda ctx: check_self_consistency(ctx, fd_points, seed)),
              unit(CheckName.PDF_VS_REFERENCE, "compare", check_pdf_vs_reference)]
    if compare_samples:
        checks.append(unit(CheckName.SAMPLE_VS_REFERENCE, "compare", check_sample_vs_reference))
    checks += [unit(CheckName.NORMALISATION, "importance sampling",
                    lambda ctx: check_normalisation_impl(ctx, normalisation_points, seed)),
               unit(CheckName.SANITY, "pointwise", check_sanity),
               unit(CheckName.COVERAGE, "coverage", lambda ctx: check_coverage_impl(ctx, coverage_points, seed))]
    if inverse:
        checks.append(unit(CheckName.INVERSE, "round-trip",
                           lambda ctx: check_inverse_impl(ctx, inverse_points, seed)))
    if chi2:
        checks.append(unit(CheckName.CHI2, "chi-square",
                           lambda ctx: chi2_mod.chi2_check(ctx.spec, ctx.sample_only, ctx.iso.pdf,
                                                           samples=chi2_samples, seed=seed), Role.INFO))
    return checks



def resolve_precision(*, c: Optional[str], py: Optional[str], use_float: bool,
                      precision: Optional[str]) -> tuple[bool, Optional[str]]:
    """(float ABI?, precision) from the options: C's ABI decides its precision (``--float`` is
    float32); Python keeps None/auto (read from the returned dtype later).  ValueError: the
    one-line error of contradicting or unknown options."""
    if bool(c) == bool(py):
        raise ValueError("give exactly one of c= (C file) or py= (Python file or module)")
    if precision not in (None, "auto", *PRECISIONS):
        raise ValueError(f"precision must be float32, float64 or auto, not {precision!r}")
    if c:
        if use_float and precision == "float64":
            raise ValueError("--float is the float32 ABI; it contradicts precision float64")
        use_float = use_float or precision == "float32"
        return use_float, ("float32" if use_float else "float64")
    if use_float and precision in (None, "auto"):
        return use_float, "float32"
    return use_float, precision


def symbol_names(spec: Spec, *, c: Optional[str], sample: Optional[str], pdf: Optional[str],
                 inverse: Optional[str]) -> dict[str, Optional[str]]:
    """The implementation's symbols: C defaults ``<name>_sample`` / ``<name>_pdf``, Python
    ``sample`` / ``pdf``."""
    if c:
        return {"sample": sample or f"{spec.name}_sample", "pdf": pdf or f"{spec.name}_pdf", "inverse": inverse}
    return {"sample": sample or "sample", "pdf": pdf or "pdf", "inverse": inverse}


def open_implementation(spec: Spec, *, c: Optional[str], py: Optional[str], symbols: dict[str, Optional[str]],
                        use_float: bool, cflags: Sequence[str], user_timeout: float, memory_limit: float,
                        lib: Optional[str]) -> Isolated:
    """The isolated implementation (C file or Python module), started without waiting."""
    if c:
        return open_c(c, symbols=symbols, m=spec.m, n=spec.n, use_float=use_float, cflags=cflags,
                      timeout=user_timeout, wait=False, memory_limit=memory_limit, lib=lib)
    return open_py(py, symbols=symbols, m=spec.m, n=spec.n, timeout=user_timeout, wait=False,
                   memory_limit=memory_limit)


def precision_source(*, c: Optional[str], use_float: bool, precision: Optional[str]) -> str:
    """Where the precision model comes from (the report prints it beside the model), given what
    ``resolve_precision`` returned."""
    if c:
        return "C float ABI" if use_float else "C double ABI"
    return "given" if precision in PRECISIONS else "auto: dtype of the arrays the implementation returns"


def check_impl(spec: Spec | str, *, c: Optional[str] = None, py: Optional[str] = None,
               sample: Optional[str] = None, pdf: Optional[str] = None,
               inverse: Optional[str] = None, use_float: bool = False,
               compare_samples: bool = False, cflags: Sequence[str] = (),
               points: int = 2 ** 14, seed: int = 0, user_timeout: float = 30.0,
               fd_points: int = 2 ** 14, normalisation_points: int = 2 ** 14,
               coverage_points: int = 2 ** 14, inverse_points: int = 2 ** 12,
               chi2: bool = False, chi2_samples: int = 2 ** 16, memory_limit: float = MEMORY_LIMIT_MB,
               progress: Optional[Callable[[str], None]] = None,
               timeout: Optional[float] = None, lib: Optional[str] = None,
               ref: Optional[Reference | Callable[[str], Reference]] = None,
               norm_ref: Optional[Callable[[str, int], impl_normalisation.Prepared]] = None,
               precision: Optional[str] = None) -> SpecReport:
    """Check the implementation in ``c`` (C file) or ``py`` (Python file/module) against ``spec``.

    C symbols default to ``<name>_sample`` / ``<name>_pdf``, Python names to
    ``sample`` / ``pdf``.  ``user_timeout`` limits every batched call into user code.
    ``points``: Sobol points of the comparisons and the sanity check; ``fd_points``,
    ``normalisation_points``, ``coverage_points``, ``inverse_points``: those checks'.
    ``timeout`` is a deprecated alias of ``user_timeout``.  Batch mode (``batch``) passes
    ``lib``, the C file already compiled by ``isolate.compile_c``, and ``ref``, the shared
    :func:`reference` for (spec, points, seed, precision); neither changes a verdict.
    ``progress(check_name)`` is called before each check.  Returns a SpecReport with
    verdict VERIFIED (every check holds), FAILED (some check failed) or ERROR (bad
    spec, compile error, missing symbol, unloadable module: ``error`` says why).

    ``precision`` (``precision.Tolerance``): ``float32``, ``float64`` or ``auto`` (default).
    C: float32 is the float ABI (``use_float`` is a synonym); auto follows the ABI.
    Python: auto reads it from the dtype of the arrays the implementation returns
    (float32/float16 -> float32).  ``ref`` may be a function of the precision.
    ``norm_ref(precision, normalisation_points)``: the shared :func:`normalisation_reference`
    (batch mode); it never changes a verdict.
    """
    t0 = time.perf_counter()
    if timeout is not None:
        user_timeout = timeout
    path = spec if isinstance(spec, str) else spec.path
    try:
        if isinstance(spec, str):
            from .spec import load_spec
            spec = load_spec(spec)
    except SpecError as err:
        return SpecReport(path=path, name=os.path.basename(path), verdict=Status.ERROR, assumptions=[],
                          checks=[], seconds=time.perf_counter() - t0, error=str(err))
    from .mixture import Mixture
    if isinstance(spec, Mixture):   # select: / preimages: (a multi-lobe sampler)
        from .mixture_impl import check_mixture_impl
        return check_mixture_impl(spec, c=c, py=py, sample=sample, pdf=pdf, inverse=inverse, use_float=use_float,
                                  precision=precision, compare_samples=compare_samples, cflags=cflags, points=points, seed=seed,
                                  user_timeout=user_timeout, fd_points=fd_points,
                                  normalisation_points=normalisation_points, coverage_points=coverage_points,
                                  chi2=chi2, chi2_samples=chi2_samples, memory_limit=memory_limit,
                                  progress=progress, lib=lib)
    assert isinstance(spec, Spec)

    def error(msg: str) -> SpecReport:
        return SpecReport(path=spec.path, name=spec.name, verdict=Status.ERROR,
                          assumptions=spec.assumptions(), checks=[],
                          seconds=time.perf_counter() - t0, error=msg)

    try:
        use_float, precision = resolve_precision(c=c, py=py, use_float=use_float, precision=precision)
    except ValueError as err:
        return error(str(err))
    source = precision_source(c=c, use_float=use_float, precision=precision)
    symbols = symbol_names(spec, c=c, sample=sample, pdf=pdf, inverse=inverse)
    try:
        iso = open_implementation(spec, c=c, py=py, symbols=symbols, use_float=use_float, cflags=cflags,
                                  user_timeout=user_timeout, memory_limit=memory_limit, lib=lib)
    except ImplLoadError as err:
        return error(str(err))
    try:
        if precision in (None, "auto"):
            try:
                iso.require(symbols)
            except ImplLoadError as err:
                return error(str(err))
            precision = probe_precision(spec, iso, seed)
        the_ref = ref(precision) if callable(ref) else ref
        prec = precision
        ctx = _Context(spec, iso, Tolerance(precision), points, seed, the_ref,   # overlaps the worker start
                       None if norm_ref is None else (lambda n: norm_ref(prec, n)))
        try:
            iso.require(symbols)
        except ImplLoadError as err:
            return error(str(err))
        checks = impl_checks(compare_samples=compare_samples, inverse=bool(inverse), chi2=chi2,
                             fd_points=fd_points, normalisation_points=normalisation_points,
                             coverage_points=coverage_points, inverse_points=inverse_points,
                             chi2_samples=chi2_samples, seed=seed)
        results = run_checks(checks, ctx, progress)
    finally:
        iso.close()
    target = c or py
    model = dict(ctx.tol.model(), summary=ctx.tol.summary(), source=source)
    return SpecReport(path=spec.path, name=f"{spec.name} [{os.path.basename(str(target))}]",
                      verdict=combine(results, roles_of(checks)), assumptions=spec.assumptions(),
                      checks=results,
                      seconds=time.perf_counter() - t0, expect=None, precision=model)
