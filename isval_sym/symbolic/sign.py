"""Symbolic sign check: pdf(T(u)) ≥ 0, w(T(u)) ≥ 0 and p_in(u) ≥ 0 on the input box.

Companion of the squared identity (:mod:`.identity`).  Rules: structural sign
rules (products, sums of nonnegatives, even powers of reals, |·|, exp, and the
exp/power monotonicity of :func:`.core.proved_positive`) applied after sound
normalisation (:func:`.core.factor_sums`, optionally after the interval
substitution, then ``simplify``).  Piecewise quantities are checked per branch;
a branch whose condition is false on the box is vacuous.  A quantity negative
at a point of a rational grid over the open box, at both 30 and 50 digits, is
reported FAILED with that point.
"""
from __future__ import annotations

import itertools
import time
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..derive import Derivation
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from . import interval_sign
from .interval import initial_box, nonneg_boxes
from .core import (REPLAY_METHOD, Context, Runner, decide_rel, factor_sums, fold_job, gated, make_context, num_at,
                   piecewise_branches, proved_positive, replay, replay_failure, variant_sub)


def _nonneg(e: sp.Basic) -> bool:
    """Structural proof that ``e >= 0`` (True) — False means 'not proved'."""
    if e.is_nonnegative or proved_positive(e):
        return True
    if isinstance(e, sp.Piecewise):
        return all(_nonneg(b) for b, _ in e.args)
    if e.is_Mul:
        nonpos = 0
        for f in e.args:
            if f.is_nonpositive:
                nonpos += 1
            elif not _nonneg(f):
                return False
        return nonpos % 2 == 0
    if e.is_Add:
        return all(_nonneg(a) for a in e.args)
    if e.is_Pow:
        b, x = e.args
        if x.is_integer and x.is_even and b.is_extended_real:
            return True
        return bool(x.is_extended_real) and _nonneg(b)
    if isinstance(e, (sp.Abs, sp.exp)):
        return bool(e.args[0].is_extended_real) or isinstance(e, sp.Abs)
    if isinstance(e, sp.Max):       # at least its largest argument
        return any(_nonneg(a) for a in e.args)
    if isinstance(e, sp.Min):
        return all(_nonneg(a) for a in e.args)
    return False


def _nonneg_job(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> Optional[str]:
    """Which normalisation proves e >= 0 (None if none)."""
    if _nonneg(e):
        return "structural"
    if _nonneg(factor_sums(e)):
        return "norm"
    for variant in ("interval", "interval_all"):
        ei = e.xreplace(variant_sub(variant, sub, inputs))
        if _nonneg(ei) or _nonneg(factor_sums(ei)):
            return f"{variant}+norm"
    return None


def _nonneg_simplify_job(e: sp.Expr, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> Optional[str]:
    for variant in ("interval", "interval_all"):
        if _nonneg(factor_sums(sp.simplify(e.xreplace(variant_sub(variant, sub, inputs))))):
            return f"{variant}+simplify"
    return None


def _nonneg_by(e: sp.Expr, method: str, sub: dict[sp.Symbol, sp.Expr], inputs: tuple) -> bool:
    """Re-run the one normalisation ``method`` (as named by the jobs above) that proves e >= 0."""
    if method == "structural":
        return _nonneg(e)
    if method == "norm":
        return _nonneg(factor_sums(e))
    variant, _, how = method.partition("+")
    if variant not in ("interval", "interval_all"):
        return False
    ei = e.xreplace(variant_sub(variant, sub, inputs))
    if how == "norm":
        return _nonneg(ei) or _nonneg(factor_sums(ei))
    if how == "simplify":
        return _nonneg(factor_sums(sp.simplify(ei)))
    return False


FACTOR_BOXES = 200    # branch-and-bound boxes per input-free factor (:func:`_factors_job`)


def _factor_candidates(e: sp.Expr, ctx: Context) -> Optional[list[sp.Expr]]:
    """The factors of ``e`` that are not structurally nonnegative, when each of them is free of
    the inputs (only then can :func:`_factors_job` prove ``e >= 0``); else None.  Structural
    checks only, so cheap enough to decide in the parent whether the job is worth a child."""
    if not e.is_Mul:
        return None
    ins = set(ctx.inputs)
    rest = [f for f in e.args if not _nonneg(f)]
    if not rest or any(f.free_symbols & ins or not f.free_symbols <= set(ctx.ranges) for f in rest):
        return None
    return rest


def _factors_job(e: sp.Expr, ctx: Context) -> Optional[str]:
    """``e >= 0`` factor by factor: each factor structurally (:func:`_nonneg`) or, a factor free
    of the inputs, by interval arithmetic on the param box (``1/(1 + cos(th))`` beside a
    ``Max(0, ·)``); "factors", else None."""
    rest = _factor_candidates(e, ctx)
    if rest is None:
        return None
    pbox = initial_box((), {p: ctx.ranges[p] for p in ctx.params if p in ctx.ranges})
    if any(nonneg_boxes(f, sp.true, pbox, FACTOR_BOXES) is None for f in rest):
        return None
    return "factors"


def _nonneg_by_any(e: sp.Expr, cond: sp.Basic, method: str, ctx: Context) -> bool:
    """Replay one recorded method: interval arithmetic (:mod:`.interval_sign`), the factorwise
    rule (:func:`_factors_job`) or a normalisation."""
    if method == "factors":
        return _factors_job(e, ctx) == method
    if interval_sign.is_method(method):
        return interval_sign.replay(e, cond, method, ctx, _nonneg_by)
    return _nonneg_by(e, method, ctx.interval, ctx.inputs)


def _negative_job(e: sp.Expr, points: list[dict]) -> Optional[tuple[str, str]]:
    """First grid point where e is negative at 30 and at 50 digits: (point, value)."""
    for pt in points:
        v = num_at(e, pt, 30)
        if v is None or abs(v.imag) > 1e-25 or v.real >= -1e-20:
            continue
        v2 = num_at(e, pt, 50)
        if v2 is not None and abs(v2.imag) <= 1e-40 and v2.real < -1e-20:
            return (", ".join(f"{k}={v}" for k, v in pt.items()), f"{v2.real:.12g}")
    return None


def _grid(ctx: Context, per_axis: int = 5, cap: int = 400) -> list[dict[sp.Symbol, sp.Expr]]:
    """Rational grid over the open box (inputs and params) plus the probe points."""
    axes = []
    fr = [sp.Rational(2 * i + 1, 2 * per_axis) for i in range(per_axis)]
    fr = [sp.Rational(1, 100)] + fr + [sp.Rational(99, 100)]
    for v in ctx.variables:
        if v in ctx.ranges:
            lo, hi = ctx.ranges[v]
            axes.append([lo + (hi - lo) * f if hi.is_finite else lo + 1 + 4 * f for f in (fr[1], fr[len(fr) // 2], fr[-2])])
        else:
            axes.append(fr)
    pts = [dict(zip(ctx.variables, c)) for c in itertools.product(*axes)]
    step = max(1, len(pts) // cap)
    return pts[::step] + list(ctx.probes)


OUTPUT_METHODS = ("x:structural", "x:factors")


def _x_job(e: sp.Expr, ctx: Context) -> Optional[str]:
    """``e >= 0`` for a quantity in *output* coordinates (the pdf or the measure density as
    written, params on their ranges), structurally or factor by factor (:func:`_factors_job`:
    a factor that depends on an output must be structurally nonnegative).  The rules hold at
    every real point of the output space, so in particular at every ``x = T(u)``: the sign
    without the composed map.  One of :data:`OUTPUT_METHODS`, else None."""
    if e.has(sp.Piecewise):
        return None
    if _nonneg(e):
        return "x:structural"
    return "x:factors" if _factors_job(e, ctx) == "factors" else None


def _output_parts(spec: Spec, ctx: Context) -> dict[str, sp.Expr]:
    """The pdf and the measure density in output coordinates (see :func:`_x_job`)."""
    out = {"pdf": spec.pdf.xreplace(ctx.base)}
    if spec.measure.kind == "density" and spec.measure.density is not None:
        out["weight"] = spec.measure.density.xreplace(ctx.base)
    return out


def _in_outputs(name: str, spec: Spec, ctx: Context, run: Runner) -> Optional[str]:
    xq = _output_parts(spec, ctx).get(name)
    if xq is None or (not _nonneg(xq) and _factor_candidates(xq, ctx) is None):
        return None
    st, val = run.run(f"{name}:nonneg in output coordinates", 0.5, _x_job, xq, ctx)
    return val if st == "ok" and val else None


def prove_sign(spec: Spec, deriv: Derivation, budget: Budget) -> CheckResult:
    """Prove pdf(T(u)) >= 0, w(T(u)) >= 0 and p_in(u) >= 0 on the input box.

    On a staged spec the pdf and the measure density are tried in output coordinates first
    (:func:`_x_job`): its composed map is what its stages avoid."""
    t0 = time.monotonic()
    ctx = make_context(spec)
    run = Runner(budget)
    parts = _parts(deriv, ctx)
    details: dict[str, Any] = {}
    status = Status.PROVED
    where = None
    for name, q in parts.items():
        got = _in_outputs(name, spec, ctx, run) if spec.stages else None
        if got is not None:
            details[name] = {"status": Status.PROVED, "by": [got]}
            continue
        st, brs = run.run(f"{name}:piecewise_fold", 2.0, fold_job, q) if q.has(sp.Piecewise) \
            else ("ok", [(q, sp.true)])
        if st != "ok":
            brs = [(q, sp.true)]
        ok = True
        how = []
        for i, (e, cond) in enumerate(brs):
            tag = f"{name}:" + (f"branch{i}:" if len(brs) > 1 else "")
            if cond is not sp.true:
                st, val = run.run(f"{tag}decide condition", 1.0, decide_rel, cond, ctx.interval)
                if st == "ok" and val is False:
                    how.append("vacuous")
                    continue
            st, val = ("skipped", None)
            if _factor_candidates(e, ctx) is not None:   # cheap, so before the normalisations
                st, val = run.run(f"{tag}nonneg factor by factor", 0.5, _factors_job, e, ctx)
            if not (st == "ok" and val):
                st, val = run.run(f"{tag}nonneg", 1.5, _nonneg_job, e, ctx.interval, ctx.inputs)
            if not (st == "ok" and val):
                st, val = run.run(f"{tag}interval arithmetic", 0.6, interval_sign.nonneg_job, e, cond, ctx,
                                  _nonneg_job)
            if not (st == "ok" and val):
                st, val = run.run(f"{tag}nonneg simplify", 2.0, gated, "simplify", e, ctx.interval,
                                  _nonneg_simplify_job, e, ctx.interval, ctx.inputs)
            if st == "ok" and val:
                run.note(f"nonnegative ({val})")
                how.append(val)
            else:
                ok = False
                break
        if ok:
            details[name] = {"status": Status.PROVED, "by": how}
            continue
        st, neg = run.run(f"{name}:negative search", 3.0, _negative_job, q, _grid(ctx))
        if st == "ok" and neg:
            details[name] = {"status": Status.FAILED, "point": neg[0], "value": neg[1]}
            status = Status.FAILED
            where = {"point": neg[0], "value": neg[1], "quantity": name}
            break
        details[name] = {"status": Status.UNKNOWN}
        status = Status.UNKNOWN
    if status == Status.PROVED:
        msg = "pdf(T(u)), w and p_in are nonnegative on the input box" + interval_sign.summary(details)
    elif status == Status.FAILED:
        msg = f"{where['quantity']} is negative at {where['point']} (value {where['value']}, 50-digit evaluation)"
    else:
        msg = "sign not proved within budget"
    ev = {"strategy": "structural sign rules after sound normalisation", "assumptions": ctx.assumptions
          + ctx.interval_assumptions, "parts": details, "tried": run.tried}
    return CheckResult(check=CheckName.SIGN, status=status, method="symbolic (sympy)", message=msg,
                       evidence=ev, where=where, seconds=time.monotonic() - t0)


def _parts(deriv: Derivation, ctx: Context) -> dict[str, sp.Expr]:
    return {"pdf": deriv.pdf_at_T.xreplace(ctx.base), "weight": deriv.weight.xreplace(ctx.base),
            "input_pdf": deriv.p_in.xreplace(ctx.base)}


def sign_steps(result: CheckResult) -> Optional[dict[str, Any]]:
    """The replayable record of a PROVED sign check: per quantity, the method of each branch."""
    if result.status != Status.PROVED:
        return None
    return {"parts": {k: list(v["by"]) for k, v in result.evidence["parts"].items()}}


def _replay_job(parts: dict[str, sp.Expr], xparts: dict[str, sp.Expr], ctx: Context,
                record: dict[str, Any]) -> tuple[Optional[str], None]:
    """None if every recorded method reproduces its branch's proof of >= 0, else why not."""
    rec = record.get("parts") or {}
    if sorted(rec) != sorted(parts):
        return (f"the certificate covers {sorted(rec)}, the check needs {sorted(parts)}", None)
    for name, q in parts.items():
        how = list(rec[name])
        if len(how) == 1 and how[0] in OUTPUT_METHODS:
            if name not in xparts or _x_job(xparts[name], ctx) != how[0]:
                return (f"{name}: {how[0]} does not prove it nonnegative", None)
            continue
        brs = piecewise_branches(q)
        if len(brs) != len(how) and len(how) == 1:
            brs = [(q, sp.true)]   # the search proved the unfolded quantity
        if len(brs) != len(how):
            return (f"{name}: {len(brs)} branches, the certificate records {len(how)}", None)
        for i, ((e, cond), method) in enumerate(zip(brs, how)):
            if method == "vacuous":
                if decide_rel(cond, ctx.interval) is not False:
                    return (f"{name} branch {i}: condition is not false on the box", None)
            elif not _nonneg_by_any(e, cond, str(method), ctx):
                return (f"{name} branch {i}: {method} does not prove it nonnegative", None)
    return (None, None)


def replay_sign(spec: Spec, deriv: Derivation, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-execute a certificate's recorded sign methods (no search) under ``limit`` seconds."""
    t0 = time.monotonic()
    ctx = make_context(spec)
    run, why, _ = replay("certificate replay", limit, _replay_job, _parts(deriv, ctx), _output_parts(spec, ctx), ctx,
                         record)
    ev: dict[str, Any] = {"strategy": "structural sign rules after sound normalisation",
                          "assumptions": ctx.assumptions + ctx.interval_assumptions, "tried": run.tried}
    if why is not None:
        return replay_failure(CheckName.SIGN, why, ev, t0)
    ev["parts"] = {k: {"status": Status.PROVED, "by": list(v)} for k, v in record["parts"].items()}
    return CheckResult(check=CheckName.SIGN, status=Status.PROVED, method=REPLAY_METHOD,
                       message="pdf(T(u)), w and p_in are nonnegative on the input box", evidence=ev,
                       seconds=time.monotonic() - t0)
