"""The identity proved on the inverse side, in x-coordinates (m = n, Lebesgue measure, box support).

Theorem used.  Let ``S = T⁻¹`` be the declared inverse.  If

(a) ``S(T(u)) = u`` on the open cube (the inverse check, :mod:`.inverse`, proved symbolically:
    a *premise* of this proof, ``evidence["premises"] = ["inverse"]``, which ``prove`` checks
    against the spec's own inverse check; unless it is PROVED the identity is not counted),
(b) ``T`` maps the cube into the support box: ``lo_i <= T_i(u) <= hi_i`` (interval arithmetic,
    :mod:`.interval`, on the closed cube and the param box), and
(c) ``pdf(x)² = det(J_S(x))² · p_in(S(x))²`` identically in x on the box (symbolic, with
    ``x_i > 0`` assumed where ``lo_i >= 0`` is proved by interval arithmetic),

then by the chain rule ``J_S(T(u)) · J_T(u) = I`` and, at ``x = T(u)``,
``det(J_T(u))² · pdf(T(u))² = p_in(u)²`` — the squared identity of :mod:`.identity`
(the sign check completes it).  Inverse Jacobians are often algebraic where forward
ones are not (``u1 = 1 - exp(-(x/lam)^k)`` versus ``x = lam (-log(1 - u1))^(1/k)``).
Piecewise residuals are proved per branch (vacuous branches by :mod:`.branches`).
Recorded in the certificate as the form ``inverse_side`` with the steps of (c); a replay
re-runs (b) and re-executes (c)'s recorded steps, and (a) is the inverse check's own (its
certificate replays with it).  A record written before (a) became a premise carries (a)'s
steps under ``inverse``; those are replayed as before.
"""
from __future__ import annotations

import time
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..derive import det_explicit, jacobian
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from . import branches
from .core import REPLAY_METHOD, Context, Runner, apply_strategy, is_zero, piecewise_branches, sstr
from .interval import initial_box, nonneg_boxes

FORM = "inverse_side"
FORWARD_SHARE = 0.6        # of the identity budget, for the forward search tried first
                           # (on the sphere: for the chart route tried first, :mod:`.identity`)
SPHERE_X_CAP = 1.0         # seconds (times the budget's scale) for the sphere chart's x-residual
_PLAN: tuple[tuple[str, str], ...] = (("raw", "cancel"), ("raw", "canon"), ("raw", "simplify"))


def applies(spec: Spec) -> bool:
    """The box form: m = n, Lebesgue measure, box support, a declared inverse."""
    return (spec.inverse is not None and spec.m == spec.n and spec.measure.kind == "lebesgue"
            and spec.support.domain == "box" and len(spec.support.box) == spec.m)


def applies_any(spec: Spec) -> bool:
    """The box form or the sphere form (:mod:`.inverse_sphere`)."""
    from . import inverse_sphere
    return applies(spec) or inverse_sphere.applies(spec)


def bounds_job(spec: Spec, ctx: Context, strict: bool = False) -> tuple[Optional[str], list[sp.Symbol]]:
    """(None, outputs proved >= 0) if lo_i <= T_i(u) <= hi_i on the whole box (``<`` both sides
    if ``strict``: T maps into the open box), else (why, [])."""
    box = initial_box(ctx.inputs, ctx.ranges)
    tmap = dict(zip(spec.outputs, (t.xreplace(ctx.base) for t in spec.transform)))
    pbox = {p: v for p, v in box.items() if p in ctx.params}
    nonneg: list[sp.Symbol] = []
    for o, lo, hi in spec.support.box:
        t = tmap[o]
        for bound, diff in ((lo, lambda b: t - b), (hi, lambda b: b - t)):
            b = sp.sympify(bound).xreplace(ctx.base)
            if b in (sp.oo, -sp.oo):
                continue
            if nonneg_boxes(diff(b), sp.true, box, strict=strict) is None:
                side = f"({sstr(lo)}, {sstr(hi)})" if strict else f"[{sstr(lo)}, {sstr(hi)}]"
                return (f"T maps into {o} in {side} not proved", [])
        lo_e = sp.sympify(lo).xreplace(ctx.base)
        if lo_e not in (sp.oo, -sp.oo) and nonneg_boxes(lo_e, sp.true, pbox) is not None:
            nonneg.append(o)
    return (None, nonneg)


def _x_residual(spec: Spec, ctx: Context, positive: list[sp.Symbol]) -> sp.Expr:
    """pdf(x)² − det(J_S(x))²·p_in(S(x))², with x_i > 0 symbols where lo_i >= 0."""
    xs = {o: (sp.Symbol(o.name, positive=True) if o in positive else o) for o in spec.outputs}
    S = sp.Matrix([e.xreplace(ctx.base).xreplace(xs) for e in spec.inverse])
    X = sp.Matrix([xs[o] for o in spec.outputs])
    d = det_explicit(jacobian(S, X))
    pin = spec.input_pdf.xreplace(ctx.base).xreplace(dict(zip(spec.inputs, S)))
    pdf = spec.pdf.xreplace(ctx.base).xreplace(xs)
    return pdf ** 2 - d ** 2 * pin ** 2


def _x_box_ctx(spec: Spec, ctx: Context, positive: list[sp.Symbol]) -> Context:
    """A context whose 'inputs' are the x coordinates on their (finite or not) box."""
    from dataclasses import replace
    ranges = dict(ctx.ranges)
    xs = []
    for o, lo, hi in spec.support.box:
        s = sp.Symbol(o.name, positive=True) if o in positive else o
        ranges[s] = (sp.sympify(lo).xreplace(ctx.base), sp.sympify(hi).xreplace(ctx.base))
        xs.append(s)
    return replace(ctx, inputs=(), params=tuple(ctx.params) + tuple(xs), ranges=ranges)


def _branch_job(r: sp.Expr, cond: sp.Basic, xctx: Context) -> Optional[list]:
    """The step proving one branch of the x-residual: ['vacuous'] or [strategy]."""
    if cond is not sp.true and branches.vacuous_job(cond, xctx) is not None:
        return ["vacuous"]
    for variant, strat in _PLAN:
        try:
            if is_zero(apply_strategy(r, variant, strat, {}, ())):
                return [strat]
        except Exception:
            continue
    return None


def _x_job(spec: Spec, ctx: Context) -> tuple[Optional[str], Any]:
    """(None, (positive outputs, per-branch steps)) if (b) and (c) hold, else (why, None)."""
    why, positive = bounds_job(spec, ctx)
    if why is not None:
        return (why, None)
    r = _x_residual(spec, ctx, positive)
    xctx = _x_box_ctx(spec, ctx, positive)
    steps = []
    for rb, cond in piecewise_branches(r):
        st = _branch_job(rb, cond, xctx)
        if st is None:
            return (f"x-residual not 0 on branch {sstr(cond)[:120]}", None)
        steps.append(st)
    return (None, ([o.name for o in positive], steps))


def _replay_x_job(spec: Spec, ctx: Context, rec: dict) -> Optional[str]:
    why, positive = bounds_job(spec, ctx)
    if why is not None:
        return why
    if sorted(o.name for o in positive) != sorted(rec.get("positive", [])):
        return "positivity of the coordinates differs from the certificate"
    return replay_branches(_x_residual(spec, ctx, positive), _x_box_ctx(spec, ctx, positive), rec.get("steps") or [])


def replay_branches(r: sp.Expr, xctx: Context, steps: list) -> Optional[str]:
    """None if each branch of the x-residual ``r`` is proved by its recorded step, else why not."""
    brs = piecewise_branches(r)
    if len(brs) != len(steps):
        return f"{len(brs)} branches, the certificate records {len(steps)}"
    for (rb, cond), st in zip(brs, steps):
        if st == ["vacuous"]:
            if branches.vacuous_job(cond, xctx) is None:
                return f"branch {sstr(cond)[:120]} is not shown empty"
        elif len(st) != 1 or not any(st[0] == s for _, s in _PLAN) \
                or not is_zero(apply_strategy(rb, "raw", st[0], {}, ())):
            return f"branch {sstr(cond)[:120]}: {st} does not give 0"
    return None


PREMISES = ["inverse"]
"""Checks an inverse-side proof needs PROVED (``evidence["premises"]``, checked by ``prove``)."""


def inverse_clause(rec: dict[str, Any]) -> str:
    """How (a) is established: proved here (an older record) or the inverse check's premise."""
    return "T⁻¹∘T = id proved" if "inverse" in rec else "T⁻¹∘T = id by the inverse check (premise)"


def premises(rec: dict[str, Any]) -> dict[str, Any]:
    """The ``premises`` evidence of a result built from ``rec`` (none for an older record)."""
    return {} if "inverse" in rec else {"premises": list(PREMISES)}


def proved(run: Runner, t0: float, method: str, strategy: str, where: str, assumptions: list[str],
           rec: dict[str, Any]) -> CheckResult:
    """The PROVED identity of an inverse-side proof (box or sphere chart) recorded as ``rec``:
    the squared form, so the sign check completes it, and its premises."""
    ev = {"strategy": f"{strategy}, {inverse_clause(rec)}", "form": FORM, "assumptions": assumptions,
          "branches": [], "tried": run.tried, "requires": "sign check: pdf(T(u)) >= 0, w >= 0, p_in >= 0",
          "simplified_ratio": "1", **premises(rec), "inverse_side": rec}
    return CheckResult(check=CheckName.IDENTITY, status=Status.PROVED, method=method,
                       message=f"det(JᵀJ)·(w·pdf)² = p_in² proved on the inverse side ({where})",
                       evidence=ev, seconds=time.monotonic() - t0)


def _result(spec: Spec, ctx: Context, run: Runner, positive: list[str], t0: float, method: str,
            rec: dict[str, Any]) -> CheckResult:
    assumptions = list(ctx.assumptions) + [f"{o} > 0 (support bound >= 0)" for o in positive]
    return proved(run, t0, method, "inverse side: pdf(x)² = det(J_T⁻¹(x))²·p_in(T⁻¹(x))² in x-coordinates, "
                  "T(cube) ⊂ box by interval arithmetic", "x-coordinates", assumptions, rec)


def prove(spec: Spec, ctx: Context, run: Runner, budget: Budget) -> Optional[CheckResult]:
    """The identity on the inverse side within ``run``'s budget, or None if not proved; a
    result needs the inverse check PROVED (``premises``)."""
    from . import inverse_sphere
    sphere = not applies(spec)
    if sphere and not inverse_sphere.applies(spec):
        return None
    t0 = time.monotonic()
    if sphere:
        st, val = run.run("inverse side on the sphere chart: |T| = 1, x-residual", SPHERE_X_CAP,
                          inverse_sphere.x_job, spec, ctx)
    else:
        st, val = run.run("inverse side: T(cube) ⊂ box, x-residual", 3.0, _x_job, spec, ctx)
    if st != "ok" or val[0] is not None:
        if st == "ok":
            run.note(f"not proved: {val[0]}")
        return None
    run.note("x-residual 0 on every branch; T⁻¹∘T = id is the inverse check's (premise)")
    if sphere:
        return inverse_sphere.result(spec, ctx, run, t0, "symbolic (sympy)", dict(val[1]))
    positive, steps = val[1]
    return _result(spec, ctx, run, positive, t0, "symbolic (sympy)", {"positive": positive, "steps": steps})


def steps(result: CheckResult) -> Optional[dict[str, Any]]:
    """The certificate record of an identity proved on the inverse side (None otherwise)."""
    ev = result.evidence or {}
    if result.status != Status.PROVED or ev.get("form") != FORM:
        return None
    return {"form": FORM, "inverse_side": ev["inverse_side"]}


def replay(spec: Spec, ctx: Context, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-execute a recorded inverse-side proof: (b) and (c) re-run, (a) replayed from its steps."""
    from .core import replay as run_replay, replay_failure
    from .inverse import replay_inverse
    from . import inverse_sphere
    t0 = time.monotonic()
    rec = record.get("inverse_side") or {}
    sphere = "chart" in rec
    if sphere and not inverse_sphere.applies(spec) or not sphere and not applies(spec):
        return replay_failure(CheckName.IDENTITY, "the inverse-side form recorded does not apply to this spec",
                              {"tried": []}, t0)
    job = inverse_sphere.replay_x_job if sphere else _replay_x_job
    run, why, _ = run_replay("certificate replay (inverse side)", limit, lambda: (job(spec, ctx, rec), None))
    if why is None and "inverse" in rec:   # an older record: (a) proved with it
        inv = replay_inverse(spec, rec.get("inverse") or {}, limit)
        run.tried.append({"strategy": "replay T⁻¹∘T = id", "outcome": inv.status})
        if inv.status != Status.PROVED:
            why = f"T⁻¹∘T = id: {inv.message}"
    if why is not None:
        return replay_failure(CheckName.IDENTITY, why, {"tried": run.tried}, t0)
    if sphere:
        return inverse_sphere.result(spec, ctx, run, t0, REPLAY_METHOD, rec)
    return _result(spec, ctx, run, list(rec.get("positive", [])), t0, REPLAY_METHOD, rec)

