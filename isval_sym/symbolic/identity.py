"""Symbolic proof of the change-of-variables identity.

Preferred, branch-free (squared) form::

    det(JᵀJ) · (w(T(u)) · pdf(T(u)))² − p_in(u)² ≡ 0          on (0,1)^n × params,

which together with the sign check (:mod:`.sign`) gives
``sqrt(det JᵀJ) · w · pdf = p_in``.  For m == n the direct form
``|det J| · w · pdf − p_in ≡ 0`` is tried as well.

Rules: the sound strategies and interval substitutions of :mod:`.core` (no forced
rewrite; PROVED only when a strategy returns the literal 0 or the ratio the
literal 1); ``sign(a)**k → sign(a)**(k mod 2)`` adds the null set ``a != 0`` to the
printed assumptions.  Stepwise: J entrywise, then det(JᵀJ); for a map onto the
unit sphere with |T| = 1 proved, det(JᵀJ) = det[T, ∂₁T, ∂₂T]².  Piecewise
residuals are proved per branch; a branch whose condition is false on the box
is vacuous.  A residual that is nonzero at an exact probe point is diagnosed:
if the ratio A/B simplifies to a constant ≠ 1 on a reachable branch the identity
is FAILED with that constant (named where possible).
"""
from __future__ import annotations

import time
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..derive import Derivation, det_explicit, jacobian
from ..localise import name_constant
from .. import domains
from . import branches, inverse_side
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from .core import (MIN_SLICE, REPLAY_METHOD, STRATEGIES, Context, Runner, apply_strategy, apply_strategy_gated, canon, common_factor,
                   decide_rel, drop_real_max, fold_job, is_zero, make_context, mid_params, num_at,
                   piecewise_branches, pull_max_factors, replay, replay_failure, sstr, tan_as_ratio, variant_sub)

_NONZERO_REL = 1e-12

# (variant, strategy, max seconds), fast first.  Variants: raw; interval (inputs
# u = t/(1+t)); interval_all (inputs and finite-range params)
_ZERO_PLAN: tuple[tuple[str, str, float], ...] = (
    ("raw", "cancel", 1.0), ("raw", "canon", 1.5), ("interval", "canon", 1.5),
    ("raw", "trigsimp", 1.5), ("interval_all", "canon", 1.5), ("raw", "simplify", 2.5),
    ("interval", "simplify", 2.5), ("raw", "rewrite_exp", 2.0),
)
_DIRECT_PLAN = (("raw", "cancel", 1.0), ("interval", "canon", 1.5), ("interval", "simplify", 2.0))
_RATIO_PLAN = (("raw", "cancel", 1.0), ("raw", "canon", 1.5), ("interval", "canon", 1.5),
               ("raw", "simplify", 2.0), ("interval", "simplify", 2.0))


def _sign_assumptions(e: sp.Basic) -> list[str]:
    """Null sets excluded by sign-power reduction: 'a != 0' for every sign(a) in e."""
    return sorted({f"{sstr(a.args[0])} != 0 (null set excluded)" for a in e.atoms(sp.sign)})


def _free_of_inputs(e: sp.Basic, ctx: Context) -> bool:
    ins = set(ctx.inputs) | {ctx.fresh[u] for u in ctx.inputs}
    return not (e.free_symbols & ins)


def _back(e: sp.Expr, ctx: Context) -> sp.Expr:
    """Undo the interval substitution of params in a param-only expression."""
    inv = {}
    for p in ctx.params:
        s = ctx.fresh.get(p)
        if s is None:
            continue
        lo, hi = ctx.ranges[p]
        inv[s] = (p - lo) / (hi - p) if hi.is_finite else p - lo
    return sp.simplify(e.xreplace(inv)) if inv and e.free_symbols & set(inv) else e


def _probe_job(r: sp.Expr, B: sp.Expr, cond: sp.Basic, probes: list[dict]) -> tuple[int, bool, list[str]]:
    """(#probes inside cond, nonzero residual seen, [points where nonzero])."""
    inside, nonzero, where = 0, False, []
    for pt in probes:
        c = cond if cond is sp.true else cond.xreplace({k: sp.Float(sp.N(v, 40), 40) for k, v in pt.items()})
        if c is not sp.true:
            continue
        inside += 1
        rv, bv = num_at(r, pt), num_at(B, pt)
        if rv is None or bv is None:
            continue
        if abs(rv) > _NONZERO_REL * (abs(rv + bv) + abs(bv) + 1e-300):
            nonzero = True
            where.append(", ".join(f"{k}={v}" for k, v in pt.items()))
    return inside, nonzero, where


def _stepwise_job(J: sp.Matrix, T: tuple, inputs: tuple, wp: sp.Expr, p_in: sp.Expr, sphere: bool,
                  sub: dict) -> tuple[str, Any, Any, str]:
    """Simplify stepwise: J entrywise, then det(JᵀJ), then w·pdf∘T, then the residual and ratio.

    For a map onto the unit sphere (|T| = 1 proved first) ∂₁T × ∂₂T ∥ T, so
    det(JᵀJ) = det[T, ∂₁T, ∂₂T]²; writing T = h·v (h the factor common to all entries)
    multilinearity gives det[T, ∂T] = h³ det[v, ∂v].  ``Max(0, c·y)`` terms are written
    ``c·Max(0, y)`` (:func:`.core.pull_max_factors`) and a param's tan as sin/cos, so a pdf and
    an input density that clamp the same quantity at different positive scales cancel.
    Returns (verdict, residual, ratio, how); the ratio is None for a residual with |.|, sign,
    Max or Min left in it.
    """
    g, how = None, "gram matrix"
    Tm = sp.Matrix(T)
    if sphere and is_zero(canon(sum(x ** 2 for x in Tm.xreplace(sub)) - 1)):
        h = common_factor(Tm)
        v = Tm / h if h != 1 else Tm
        v = v.applyfunc(lambda e: sp.Mul(*sp.Mul.make_args(e)))
        Jv = jacobian(v, sp.Matrix(inputs))
        M = sp.Matrix.hstack(v, Jv).xreplace(sub).applyfunc(canon)
        g = (canon(h.xreplace(sub)) ** 3 * canon(det_explicit(M))) ** 2
        how = "|T| = 1 proved; det(JᵀJ) = det[T, J]²"
    if g is None:
        Jc = J.xreplace(sub).applyfunc(canon)
        if Jc.shape[0] == Jc.shape[1]:
            g = canon(det_explicit(Jc)) ** 2
            how = "det J"
        else:
            g = canon(det_explicit((Jc.T * Jc).applyfunc(canon)))
    ins = tuple(s for u in inputs for s in sorted(sp.sympify(sub.get(u, u)).free_symbols, key=str))
    f = drop_real_max(canon(pull_max_factors(tan_as_ratio(wp.xreplace(sub), ins))))
    pin = pull_max_factors(p_in.xreplace(sub))
    res = canon(g * f ** 2 - pin ** 2)
    if is_zero(res):
        return ("zero", res, sp.Integer(1), how)
    if branches.applies(res):   # left for resolution (:func:`_prove_branch`); its ratio would
        return ("nonzero", res, None, how)      # need the same, so the plan's ratio search runs
    return ("nonzero", res, canon(g * f ** 2 / pin ** 2), how)


def _resolved(r: sp.Expr, cond: sp.Basic, ctx: Context, run: Runner, tag: str,
              out: dict[str, Any]) -> Optional[dict[str, Any]]:
    """The branch record if :mod:`.branches` proves ``r ≡ 0`` on the cell, else None."""
    st, val = run.run(f"{tag}resolve |.|, sign, Max, Min (interval arithmetic)", 1.0, branches.resolved_job,
                      r, cond, ctx)
    if st != "ok" or val is None:
        return None
    run.note("zero after resolution")
    out.update(status=Status.PROVED, strategy=_step_label(val), step=val,
               assumptions=ctx.variant_assumptions(val["variant"]) + _sign_assumptions(r))
    return out


def _prove_branch(r: sp.Expr, B: sp.Expr, cond: sp.Basic, power: int, ctx: Context,
                  run: Runner, plan: tuple, tag: str, stepwise: Optional[tuple] = None,
                  stepwise_first: bool = False) -> dict[str, Any]:
    """Prove branch residual ``r`` (= A − B) ≡ 0; else diagnose a constant ratio.

    ``stepwise`` = (J, T, w·pdf∘T, p_in, sphere) enables the stepwise strategy;
    ``stepwise_first`` tries it before resolving the |.|, Max, Min of ``r`` (a stage's map).
    """
    out: dict[str, Any] = {"condition": "True" if cond is sp.true else sstr(cond),
                           "status": Status.UNKNOWN, "strategy": None}
    reachable: Optional[bool] = True if cond is sp.true else None
    if cond is not sp.true:
        st, val = run.run(f"{tag}decide condition", 1.0, decide_rel, cond, ctx.interval)
        if st == "ok" and val is False:
            out.update(status=Status.PROVED, strategy="vacuous: condition false on the input box",
                       step={"kind": "vacuous"})
            return out
        reachable = True if (st == "ok" and val is True) else None
        if reachable is None:
            st, val = run.run(f"{tag}decide condition (interval arithmetic)", 1.0, branches.vacuous_job, cond, ctx)
            if st == "ok" and val is not None:
                out.update(status=Status.PROVED, strategy=f"vacuous: condition false (interval arithmetic, {val} boxes)",
                           step={"kind": "vacuous_interval"})
                return out
    # |.|, Max, Min defeat the plan's strategies: resolve them first (after the stepwise strategy,
    # which handles Max and resolves what it leaves, when it applies); sign(a) (whose even
    # powers the plan reduces) only after the plan
    early = r.has(sp.Abs, sp.Max, sp.Min)
    if early and not (stepwise and stepwise_first):
        done = _resolved(r, cond, ctx, run, tag, out)
        if done is not None:
            return done
    null_sets = _sign_assumptions(r)
    best: Optional[sp.Expr] = None
    best_ops = 0
    ratios: list[tuple[str, str, sp.Expr]] = []

    def proved(label: str, variant: str, **step: str) -> dict[str, Any]:
        out.update(status=Status.PROVED, strategy=label, assumptions=ctx.variant_assumptions(variant) + null_sets,
                   step=dict(step, variant=variant))
        return out

    def try_stepwise(variant: str) -> Optional[dict[str, Any]]:
        nonlocal best, best_ops
        label = f"{tag}{variant}+stepwise"
        st, val = run.run(label, 3.0, _stepwise_job, *stepwise, variant_sub(variant, ctx.interval, ctx.inputs))
        if st != "ok":
            return None
        verdict, res, ratio, how = val
        if verdict == "zero":
            run.note(f"zero ({how})")
            return proved(f"{label} ({how})", variant, kind="stepwise", how=how)
        run.note("nonzero: " + sstr(res)[:120])
        if branches.applies(res):    # what is left may be |cos th| or a Max decided on the box
            st, got = run.run(f"{label}, then resolve |.|, sign, Max, Min (interval arithmetic)", 1.5,
                              branches.resolved_job, res, cond, ctx)
            if st == "ok" and got is not None:
                run.note("zero after resolution")
                return proved(f"{label} ({how}), then {_step_label(got)}", variant, kind="stepwise_resolved",
                              how=how, resolved=got)
        size = sp.count_ops(res)
        if best is None or size < best_ops:
            best, best_ops = res, size
        if ratio is not None:
            ratios.append((label, variant, ratio, {"kind": "stepwise_ratio"}))
        return None

    first = ("raw",) if stepwise and stepwise_first else ()   # a stage: before the probe, too
    for variant in first:
        done = try_stepwise(variant)
        if done is not None:
            return done
    st, val = run.run(f"{tag}probe", 1.5, _probe_job, r, B, cond, ctx.probes)
    nonzero = False
    if st == "ok":
        inside, nonzero, where = val
        if inside:
            reachable = True
        if nonzero:
            run.note(f"nonzero at {len(where)} probe point(s)")
    for variant in (("raw", "interval") if stepwise else ()):
        if nonzero and variant != "raw":
            break
        if variant in first:
            continue
        done = try_stepwise(variant)
        if done is not None:
            return done
    if early and stepwise and stepwise_first:
        done = _resolved(r, cond, ctx, run, tag, out)
        if done is not None:
            return done
    if not nonzero:
        for variant, strat, cap in plan:
            label = f"{tag}{variant}+{strat}"
            st, got = run.run(label, cap, apply_strategy_gated, r, variant, strat, ctx.interval, ctx.inputs)
            if run.budget.remaining() < MIN_SLICE and st == "timeout":
                break
            if st != "ok":
                continue
            val, size = got
            if is_zero(val):
                run.note("zero")
                return proved(label, variant, kind="zero", strategy=strat)
            run.note("nonzero: " + sstr(val)[:120])
            if best is None or size < best_ops:
                best, best_ops = val, size
            if val.is_number:
                break
    if not nonzero and not early and branches.applies(r):
        done = _resolved(r, cond, ctx, run, tag, out)
        if done is not None:
            return done
    # diagnosis: is the (squared) ratio a constant?
    q = (r + B) / B
    candidates = [c for c in ratios if _free_of_inputs(c[2], ctx)]
    if not candidates:
        for variant, strat, cap in _RATIO_PLAN[:3] if stepwise else _RATIO_PLAN:
            label = f"{tag}ratio:{variant}+{strat}"
            st, got = run.run(label, cap, apply_strategy_gated, q, variant, strat, ctx.interval, ctx.inputs)
            if st != "ok":
                continue
            val = got[0]
            if _free_of_inputs(val, ctx):
                candidates.append((label, variant, val, {"kind": "ratio", "strategy": strat}))
                break
            run.note("not constant")
    for label, variant, val, step in candidates[:1]:
        if variant == "interval_all":
            val = _back(val, ctx)
        k = sp.sqrt(val) if power == 2 else val
        out["ratio"] = sstr(k)
        if val == 1:
            run.note("ratio == 1")
            return proved(label, variant, **step)
        kv = num_at(k, mid_params(ctx))
        if kv is not None and abs(kv - 1) > 1e-9 and reachable:
            run.note(f"constant ratio {sstr(k)}")
            out.update(status=Status.FAILED, strategy=label, ratio_value=float(kv.real),
                       named=name_constant(float(kv.real)) if k.is_number else None)
            if not k.is_number:
                out["ratio_at"] = {str(p): sstr(v) for p, v in mid_params(ctx).items()}
            return out
    if best is not None:
        out["residual"] = sstr(best)
    return out


def _prove_form(A: sp.Expr, B: sp.Expr, power: int, ctx: Context, run: Runner,
                plan: tuple, stepwise: Optional[tuple] = None, stepwise_first: bool = False) -> dict[str, Any]:
    form = "squared" if power == 2 else "direct"
    tag0 = "" if power == 2 else "direct:"
    r = A - B
    if r.has(sp.Piecewise):
        st, val = run.run(f"{tag0}piecewise_fold", 2.0, fold_job, r)
        branches = val if st == "ok" else [(r, sp.true)]
    else:
        branches = [(r, sp.true)]
    results = []
    for i, (rb, cond) in enumerate(branches):
        tag = tag0 + (f"branch{i}:" if len(branches) > 1 else "")
        results.append(_prove_branch(rb, B, cond, power, ctx, run, plan, tag,
                                     stepwise if len(branches) == 1 else None, stepwise_first))
    stats = [b["status"] for b in results]
    status = Status.PROVED if all(s == Status.PROVED for s in stats) else \
        (Status.FAILED if Status.FAILED in stats else Status.UNKNOWN)
    return {"form": form, "status": status, "branches": results}


def _forms(spec: Spec, deriv: Derivation, ctx: Context) -> dict[str, tuple]:
    """form -> (A, B, power, plan, stepwise): the residual A − B of each form and how it is searched."""
    b = ctx.base
    A = (deriv.gram_det * (deriv.weight * deriv.pdf_at_T) ** 2).xreplace(b)
    B = (deriv.p_in ** 2).xreplace(b)
    stepwise = None
    if not A.has(sp.Piecewise) and not B.has(sp.Piecewise):
        sphere = domains.of(spec).on_unit_sphere and spec.m == 3 and spec.n == 2 and spec.measure.kind == "surface"
        stepwise = (deriv.J.xreplace(b), tuple(t.xreplace(b) for t in spec.transform), ctx.inputs,
                    (deriv.weight * deriv.pdf_at_T).xreplace(b), deriv.p_in.xreplace(b), sphere)
    out = {"squared": (A, B, 2, _ZERO_PLAN, stepwise)}
    if spec.m == spec.n:
        out["direct"] = ((deriv.abs_det * deriv.weight * deriv.pdf_at_T).xreplace(b), deriv.p_in.xreplace(b),
                         1, _DIRECT_PLAN, None)
    return out


def prove_identity(spec: Spec, deriv: Derivation, budget: Budget, stepwise_first: bool = False) -> CheckResult:
    """Prove det(JᵀJ)(w·pdf)² − p_in² ≡ 0 (and, for m == n, |det J|·w·pdf − p_in ≡ 0).

    ``stepwise_first``: the stepwise strategy before the resolution of |.|, Max, Min (the
    search order for one stage of a staged spec, :mod:`.staged`)."""
    from . import staged
    t0 = time.monotonic()
    first: list = []
    if staged.applies(spec):   # the declared stages first, within staged.SHARE of the budget;
                               # the composed search below gets what they leave
        got, first = staged.prove(spec, Budget(budget.remaining() * staged.SHARE, budget.scale))
        if got is not None:
            return got
    ctx = make_context(spec)
    outer, side = budget, inverse_side.applies_any(spec)
    if side and not inverse_side.applies(spec):
        # on the sphere the chart route is tried first, within 60 % (forward Jacobians of sphere
        # maps are the slow ones; its x-residual step is capped at SPHERE_X_CAP, so a chart
        # residual that does not simplify leaves the forward search most of the budget)
        run0 = Runner(Budget(outer.remaining() * inverse_side.FORWARD_SHARE, outer.scale))
        run0.tried[:0] = first
        got = inverse_side.prove(spec, ctx, run0, run0.budget)
        if got is not None:
            return got
        first, side = run0.tried, False
    elif side:     # the forward search gets 60 %, the inverse side (:mod:`.inverse_side`) the rest
        budget = Budget(budget.remaining() * inverse_side.FORWARD_SHARE, budget.scale)
    run = Runner(budget)
    run.tried[:0] = first
    forms = _forms(spec, deriv, ctx)
    A, B, power, plan, stepwise = forms["squared"]
    res = _prove_form(A, B, power, ctx, run, plan, stepwise, stepwise_first)
    if res["status"] != Status.PROVED and "direct" in forms and budget.remaining() > MIN_SLICE:
        A, B, power, plan, stepwise = forms["direct"]
        direct = _prove_form(A, B, power, ctx, run, plan, stepwise, stepwise_first)
        if direct["status"] == Status.PROVED or (direct["status"] == Status.FAILED and res["status"] == Status.UNKNOWN):
            res = direct
    if side and res["status"] == Status.UNKNOWN:
        run2 = Runner(outer)
        run2.tried = run.tried
        got = inverse_side.prove(spec, ctx, run2, outer)
        if got is not None:
            return got
    return _identity_result(spec, ctx, run, res, time.monotonic() - t0)


def identity_steps(result: CheckResult) -> Optional[dict[str, Any]]:
    """The replayable record of a PROVED identity: its form and each branch's condition and step."""
    from . import staged
    ev = result.evidence or {}
    if ev.get("form") == inverse_side.FORM:
        return inverse_side.steps(result)
    if ev.get("form") == staged.FORM:
        return staged.steps(result)
    if result.status != Status.PROVED or any("step" not in br for br in ev.get("branches", [])):
        return None
    return {"form": ev["form"], "branches": [{"condition": br["condition"], "step": br["step"]}
                                             for br in ev["branches"]]}


def _replay_step(step: dict, rb: sp.Expr, B: sp.Expr, cond: sp.Basic, ctx: Context,
                 stepwise: Optional[tuple]) -> Optional[str]:
    """Re-execute one recorded step on branch residual ``rb``; None if it reproduces the proof, else why not."""
    kind, variant = step.get("kind"), step.get("variant")
    if kind in ("resolved", "vacuous_interval"):
        return branches.replay_step(step, rb, cond, ctx)
    if kind == "vacuous":
        return None if decide_rel(cond, ctx.interval) is False else "condition is not false on the box"
    if variant not in ("raw", "interval", "interval_all"):
        return f"unknown variant {variant!r}"
    if kind in ("stepwise", "stepwise_ratio", "stepwise_resolved"):
        if stepwise is None or variant == "interval_all":
            return "stepwise strategy does not apply to this residual"
        verdict, res, ratio, how = _stepwise_job(*stepwise, variant_sub(variant, ctx.interval, ctx.inputs))
        if kind in ("stepwise", "stepwise_resolved") and how != step.get("how"):
            return f"stepwise route {how!r} differs from the recorded one"
        if kind == "stepwise_resolved":
            if verdict == "zero":
                return None
            rec = step.get("resolved")
            return branches.replay_step(rec, res, cond, ctx) if isinstance(rec, dict) and \
                rec.get("kind") == "resolved" else "no recorded resolution of the stepwise residual"
        if kind == "stepwise":
            return None if verdict == "zero" else "stepwise residual is not 0"
        return None if ratio == 1 else f"stepwise ratio is {sstr(ratio)[:120]}, not 1"
    strat = step.get("strategy")
    if strat not in STRATEGIES:
        return f"unknown strategy {strat!r}"
    if kind == "zero":
        val = apply_strategy(rb, variant, strat, ctx.interval, ctx.inputs)
        return None if is_zero(val) else f"{variant}+{strat} gives {sstr(val)[:120]}, not 0"
    if kind == "ratio":
        val = apply_strategy((rb + B) / B, variant, strat, ctx.interval, ctx.inputs)
        if variant == "interval_all":
            val = _back(val, ctx)
        return None if val == 1 else f"ratio by {variant}+{strat} is {sstr(val)[:120]}, not 1"
    return f"unknown step kind {kind!r}"


def _replay_job(forms: dict[str, tuple], ctx: Context, record: dict[str, Any]) -> tuple[Optional[str], list]:
    """(None, branch results) if every recorded step reproduces its branch proof, else (reason, [])."""
    form = record.get("form")
    if form not in forms:
        return (f"form {form!r} does not apply to this spec", [])
    A, B, _, _, stepwise = forms[form]
    rec = record.get("branches") or []
    r = A - B
    branches = piecewise_branches(r)
    if len(branches) != len(rec) and len(rec) == 1 and rec[0].get("condition") == "True":
        branches = [(r, sp.true)]   # the search proved the unfolded residual
    if len(branches) != len(rec):
        return (f"{len(branches)} branches, the certificate records {len(rec)}", [])
    out = []
    for (rb, cond), br in zip(branches, rec):
        c = "True" if cond is sp.true else sstr(cond)
        if c != br.get("condition"):
            return (f"branch condition {c} differs from the recorded {br.get('condition')}", [])
        why = _replay_step(br.get("step") or {}, rb, B, cond, ctx, stepwise if len(branches) == 1 else None)
        if why is not None:
            return (f"branch {c}: {why}", [])
        step = br["step"]
        extra = [] if step.get("kind") in ("vacuous", "vacuous_interval") else \
            ctx.variant_assumptions(step["variant"]) + _sign_assumptions(rb)
        out.append({"condition": c, "status": Status.PROVED, "step": step, "assumptions": extra,
                    "strategy": _step_label(step)})
    return (None, out)


def _step_label(step: dict) -> str:
    if step.get("kind") == "vacuous":
        return "vacuous: condition false on the input box"
    if step.get("kind") == "vacuous_interval":
        return "vacuous: condition false (interval arithmetic)"
    if step.get("kind") == "resolved" and step.get("strategy") == "split":
        return "per sub-cell of |.|, sign, Max, Min (empty ones by interval arithmetic)"
    if step.get("kind") == "resolved":
        return f"{step['variant']}+{step['strategy']} after resolving |.|, sign, Max, Min (interval arithmetic)"
    if step.get("kind") == "stepwise_resolved":
        return f"{step['variant']}+stepwise, then {_step_label(step['resolved'])}"
    what = {"stepwise": "stepwise", "stepwise_ratio": "stepwise ratio"}.get(step["kind"], step.get("strategy"))
    return f"{step['variant']}+{what}" + (" (ratio)" if step["kind"] == "ratio" else "")


def replay_identity(spec: Spec, deriv: Derivation, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-execute a certificate's recorded steps (no search) under ``limit`` seconds of wall clock.

    PROVED only if every branch of the recomputed residual is proved by its recorded
    step; otherwise UNKNOWN with the reason (the certificate failed to replay).
    """
    from . import staged
    t0 = time.monotonic()
    if record.get("form") == staged.FORM:
        return staged.replay(spec, record, limit)
    ctx = make_context(spec)
    if record.get("form") == inverse_side.FORM:
        return inverse_side.replay(spec, ctx, record, limit)
    run, why, branches = replay("certificate replay", limit, _replay_job, _forms(spec, deriv, ctx), ctx, record)
    if why is not None:
        return replay_failure(CheckName.IDENTITY, why, {"tried": run.tried}, t0)
    res = _identity_result(spec, ctx, run, {"form": record["form"], "status": Status.PROVED, "branches": branches},
                           time.monotonic() - t0)
    res.method = REPLAY_METHOD
    return res


def _identity_result(spec: Spec, ctx: Context, run: Runner, res: dict[str, Any],
                     seconds: float) -> CheckResult:
    branches = res["branches"]
    assumptions = list(ctx.assumptions)
    for br in branches:
        for a in br.pop("assumptions", []) or []:
            if a not in assumptions:
                assumptions.append(a)
    status = res["status"]
    strategies = sorted({br["strategy"] for br in branches if br.get("strategy")})
    ev: dict[str, Any] = {
        "strategy": "; ".join(strategies) if strategies else None,
        "form": res["form"],
        "assumptions": assumptions,
        "branches": branches,
        "tried": run.tried,
    }
    if res["form"] == "squared":
        ev["requires"] = "sign check: pdf(T(u)) >= 0, w >= 0, p_in >= 0"
    form = "det(JᵀJ)·(w·pdf)² = p_in²" if res["form"] == "squared" else "|det J|·w·pdf = p_in"
    if status == Status.PROVED:
        ev["simplified_ratio"] = "1"
        nb = len(branches)
        msg = f"{form} proved identically" + (f" on each of {nb} branches" if nb > 1 else "")
    elif status == Status.FAILED:
        bad = next(br for br in branches if br["status"] == Status.FAILED)
        ev["simplified_ratio"] = bad.get("ratio")
        ev["ratio"] = bad.get("ratio_value")
        ev["named"] = bad.get("named")
        where = "" if bad["condition"] == "True" else f" on branch {bad['condition']}"
        msg = (f"|det J|·w·pdf/p_in simplifies to the constant {bad.get('ratio')}"
               + (f" (= {bad['named']})" if bad.get("named") else "") + f"{where}, not 1")
    else:
        res_str = [br.get("residual") for br in branches if br.get("residual")]
        if res_str:
            ev["simplified_residual"] = res_str[0]
        msg = "not proved within budget" + (f"; simplified residual {res_str[0][:200]}" if res_str else "")
    return CheckResult(check=CheckName.IDENTITY, status=status, method="symbolic (sympy)", message=msg,
                       evidence=ev, seconds=seconds)
