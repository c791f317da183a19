"""The identity proved stage by stage, for a spec that declares ``stages:``.

Theorem used.  Let ``T = T_K ∘ … ∘ T_1`` (by construction: each stage map is the let chain cut
at the previous stage's coordinates, :mod:`isval_sym.spec`), ``y_0 = u``, ``y_k = T_k(y_{k-1})``,
``p_0 = p_in``, ``p_K = w·pdf``.  Each intermediate ``y_k`` is flat (a box, ``J_k`` square)
or on the unit sphere (two inputs, a density per solid angle).  Write ``a_k(y)`` for stage
k's factor: ``|det J_k|`` from a box into a box, ``sqrt(det(J_kᵀJ_k))`` from a box onto the
sphere (or into R^m for the last map), the area factor of ``T_k`` on the sphere from the sphere.
If for every stage ``k`` (the single-map spec of :func:`isval_sym.stages.stage_spec`)

(a) ``T_k`` maps the box of ``y_{k-1}`` (the cube for ``k = 1``) into the open box of ``y_k``
    (``k < K``; interval arithmetic, :func:`.inverse_side.bounds_job`, strict, wherever the
    map is real), or, for ``y_k`` on the sphere, ``|T_k|² ≡ 1`` wherever real (symbolic), and
(b) ``a_k(y)²·p_k(T_k(y))² = p_{k-1}(y)²`` identically on the open box of ``y_{k-1}``, or on
    the sphere minus the closed null set ``N_k`` that the chart of :mod:`isval_sym.stages`
    leaves out (the ordinary identity search of :mod:`.identity` on the stage's spec),

then by (a) every ``y_{k-1}`` reached from the cube lies where (b) holds (off ``N_k``), the
chain rule gives ``a_T = Π_k a_k`` (area factors of maps between 2-manifolds multiply), and by
induction on k ``Π_{j<=k} a_j²·p_k(y_k)² = p_in(u)²``: at ``k = K`` the squared identity of
:mod:`.identity` (the sign check completes it).  The seams: where ``p_in(u) > 0`` the
induction makes ``Π_{j<k} a_j(u) ≠ 0``, so ``u -> y_{k-1}`` is a local diffeomorphism
there and the ``u`` it sends into the null set ``N_k`` form a null set: on a spec with a
stage on the sphere the identity is proved for almost every ``u`` with input mass, and the
assumptions say so.  No division is needed, so a stage density that vanishes does not break
the chain.  Each stage's proof is small where the composed Jacobian is not.  A stage that is
not proved leaves the ordinary search; a stage's disproof on its box is not a failure of the
sampler (a stage density need only be right on the image), so this route only ever proves.

Recorded as the form ``staged`` with each stage's own identity record; a replay re-runs (a)
and replays (b) stage by stage.
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..derive import derive
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from .. import stages
from .core import (REPLAY_METHOD, Runner, Undecided, canon, is_zero, make_context, replay as run_replay,
                   replay_failure, resolve_piecewise, sstr)
from .interval import decide_boxes, initial_box
from .inverse_side import bounds_job

FORM = "staged"
SHARE = 1.0          # of the identity budget, for the stages; the composed search gets what they leave
DERIVE_CAP = 2.0     # seconds (times the budget's scale) to derive one stage's Jacobian
BOX_CAP = 2.0        # seconds (times the budget's scale) for one stage's interval containment


def applies(spec: Spec) -> bool:
    return bool(spec.stages)


def real_part(e: sp.Expr) -> sp.Expr:
    """``e`` with each even root's argument clamped at 0 (``sqrt(a) -> sqrt(Max(0, a))``): the
    same value wherever ``e`` is real, so bounds proved for it hold at every real point of the
    map (interval arithmetic cannot otherwise bound ``sqrt(1 - p²)`` where its enclosure of
    ``1 - p²`` dips below 0 by round-off)."""
    def clamp(x: sp.Pow) -> sp.Expr:
        return sp.Pow(sp.Max(0, x.base), x.exp)
    return e.replace(lambda x: isinstance(x, sp.Pow) and x.exp.is_Rational and x.exp.q % 2 == 0, clamp)


def _into_box(sub: Spec) -> tuple[Optional[str], None]:
    """(a) for one stage's spec: (None, None) if its map sends the cube into its box wherever
    the map is real (:func:`real_part`), else (why, None)."""
    clamped = tuple(real_part(t) for t in sub.transform)
    why, _ = bounds_job(replace(sub, transform=clamped, transform_raw=clamped), make_context(sub), strict=True)
    return (why, None)


def settle(sub: Spec) -> tuple[Spec, list[str]]:
    """``sub`` with each Piecewise (a ``where``) of its map whose condition interval arithmetic
    decides on the whole input box, params on their ranges, replaced by the branch that applies
    there (the same map on the box: a listing's guard such as ``lensq > 0`` that the declared
    ranges settle), and the conditions decided; ``sub`` unchanged if one is undecided."""
    if not any(t.has(sp.Piecewise) for t in sub.transform):
        return sub, []
    ctx = make_context(sub)
    box = initial_box(ctx.inputs, ctx.ranges)
    facts: list[str] = []

    def decide(cond: sp.Basic) -> Optional[bool]:
        if cond is sp.true or cond is sp.false:
            return bool(cond)
        got = decide_boxes(cond.xreplace(ctx.base), box)
        if got is not None and sstr(cond) not in facts:
            facts.append(f"{sstr(cond)} is {got[0]}")
        return None if got is None else got[0]
    try:
        tr = tuple(resolve_piecewise(t, {}, decide) for t in sub.transform)
    except Undecided:
        return sub, []
    return replace(sub, transform=tr, transform_raw=tr), facts


def _onto_sphere(sub: Spec) -> tuple[Optional[str], None]:
    """(a) for a stage onto the sphere: (None, None) if ``|T_k|² - 1`` is 0 (:func:`.core.canon`,
    valid wherever the map is real), else (why, None)."""
    left = canon(sum(t ** 2 for t in sub.transform) - 1)
    return (None, None) if is_zero(left) else (f"|T|² - 1 is {sstr(left)[:120]}, not 0", None)


def _containment(spec: Spec, k: int) -> tuple[str, Any]:
    """The label and job of stage ``k``'s (a)."""
    if spec.stages[k].on_sphere:
        return "maps onto the unit sphere (|T|² = 1)", _onto_sphere
    return "maps into its box (interval arithmetic)", _into_box


def prove(spec: Spec, budget: Budget) -> tuple[Optional[CheckResult], list[dict[str, Any]]]:
    """The staged proof within ``budget`` (each stage an equal share of what is left):
    (PROVED result, tried) or (None, tried) with the stage that stopped it named."""
    from .identity import identity_steps, prove_identity
    t0 = time.monotonic()
    n = stages.count(spec)
    tried: list[dict[str, Any]] = []
    done: list[dict[str, Any]] = []
    assumptions: list[str] = []
    for k in range(n):
        label = stages.describe(spec, k)
        sub, facts = settle(stages.stage_spec(spec, k))
        run = Runner(Budget(budget.remaining() / (n - k), budget.scale))
        if k < n - 1:
            what, job = _containment(spec, k)
            st, val = run.run(f"{label}: {what}", BOX_CAP * budget.scale, job, sub)
            if st != "ok" or val[0] is not None:
                if st == "ok":
                    run.note(f"not proved: {val[0]}")
                return None, tried + run.tried
        st, deriv = run.run(f"{label}: Jacobian", DERIVE_CAP * budget.scale, derive, sub)
        tried += run.tried
        if st != "ok":
            return None, tried
        # a stage's map is one elementary step: the stepwise strategy (its own Gram determinant)
        # before resolving the clamps of the residual
        res = prove_identity(sub, deriv, Budget(budget.remaining() / (n - k), budget.scale), stepwise_first=True)
        tried += [dict(t, strategy=f"{label}: {t.get('strategy')}") for t in res.evidence.get("tried", [])]
        record = identity_steps(res)
        if res.status != Status.PROVED or record is None or res.evidence.get("premises"):
            tried.append({"strategy": f"{label}: identity", "seconds": 0.0,
                          "outcome": f"not proved ({res.status}): {res.message[:200]}"})
            return None, tried
        done.append({"stage": label, "strategy": res.evidence.get("strategy"), "record": record})
        assumptions += [a for a in _stage_assumptions(spec, k, sub, res, facts) if a not in assumptions]
    return _result(spec, done, assumptions, tried, "symbolic (sympy)", t0), tried


def _stage_assumptions(spec: Spec, k: int, sub: Spec, res: CheckResult, facts: list[str]) -> list[str]:
    """A stage's assumptions beyond the spec's own, each named by its stage: the box its
    identity holds on (in the previous stage's coordinates), the guards :func:`settle`
    decided and what its proof added."""
    own = set(spec.assumptions()) | set(sub.assumptions())
    label = f"stage {k + 1}"
    out = [f"{label}: where({f}) on the box (interval arithmetic)" for f in facts]
    if k > 0:
        prev = spec.stages[k - 1]
        if prev.on_sphere:
            out.append(f"{label}: identity on the unit sphere ({', '.join(map(str, prev.coords))}) except "
                       f"{stages.seam(spec, k)}, a null set; so for almost every u with p_in(u) > 0")
        else:
            box = ", ".join(f"{lo} < {c} < {hi}" for c, (lo, hi) in zip(prev.coords, prev.box))
            out.append(f"{label}: identity on {box}")
    out += [f"{label}: {a}" for a in res.evidence.get("assumptions", []) if a not in own]
    if k < len(spec.stages):
        st = spec.stages[k]
        if st.on_sphere:
            out.append(f"{label} maps onto the unit sphere (|({', '.join(map(str, st.coords))})|² = 1, symbolic)")
        else:
            box = ", ".join(f"{lo} < {c} < {hi}" for c, (lo, hi) in zip(st.coords, st.box))
            out.append(f"{label} maps into {box} (interval arithmetic, strictly inside)")
    return out


def _result(spec: Spec, done: list[dict[str, Any]], assumptions: list[str], tried: list[dict[str, Any]],
            method: str, t0: float) -> CheckResult:
    n = len(done)
    ev = {"strategy": "staged: " + "; ".join(f"{d['stage']}: {d['strategy']}" for d in done),
          "form": FORM, "assumptions": list(spec.assumptions()) + assumptions, "branches": [], "tried": tried,
          "requires": "sign check: pdf(T(u)) >= 0, w >= 0, p_in >= 0", "simplified_ratio": "1",
          "stages": [{"stage": d["stage"], "strategy": d["strategy"]} for d in done],
          FORM: [d["record"] for d in done]}
    boxes = "; ".join(a for a in assumptions if " maps into " in a or " maps onto " in a)
    where = "the box or sphere" if any(st.on_sphere for st in spec.stages) else "the box"
    tail = "".join(f"; {a}" for a in assumptions if " identity on the unit sphere " in a)
    return CheckResult(check=CheckName.IDENTITY, status=Status.PROVED, method=method,
                       message=(f"det(JᵀJ)·(w·pdf)² = p_in² proved by composing {n} stages, each stage's identity "
                                f"on {where} of its input coordinates ({boxes}){tail}"),
                       evidence=ev, seconds=time.monotonic() - t0)


def steps(result: CheckResult) -> Optional[dict[str, Any]]:
    """The certificate record of a staged identity (None otherwise)."""
    ev = result.evidence or {}
    if result.status != Status.PROVED or ev.get("form") != FORM:
        return None
    return {"form": FORM, FORM: ev[FORM]}


def replay(spec: Spec, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-run (a) and replay each stage's recorded identity steps (b); PROVED only if all reproduce."""
    from .identity import replay_identity
    t0 = time.monotonic()
    recs = record.get(FORM) or []
    n = stages.count(spec)
    if len(recs) != n:
        return replay_failure(CheckName.IDENTITY, f"{len(recs)} stages recorded, the spec declares {n}",
                              {"tried": []}, t0)
    tried: list[dict[str, Any]] = []
    done: list[dict[str, Any]] = []
    assumptions: list[str] = []
    for k, rec in enumerate(recs):
        label = stages.describe(spec, k)
        sub, facts = settle(stages.stage_spec(spec, k))
        if k < n - 1:
            what, job = _containment(spec, k)
            run, why, _ = run_replay(f"{label}: {what}", limit, job, sub)
            tried += run.tried
            if why is not None:
                return replay_failure(CheckName.IDENTITY, f"{label}: {why}", {"tried": tried}, t0)
        res = replay_identity(sub, derive(sub), rec if isinstance(rec, dict) else {}, limit)
        tried += [dict(t, strategy=f"{label}: {t.get('strategy')}") for t in res.evidence.get("tried", [])]
        if res.status != Status.PROVED:
            return replay_failure(CheckName.IDENTITY, f"{label}: {res.message}", {"tried": tried}, t0)
        done.append({"stage": label, "strategy": res.evidence.get("strategy"), "record": rec})
        assumptions += [a for a in _stage_assumptions(spec, k, sub, res, facts) if a not in assumptions]
    return _result(spec, done, assumptions, tried, REPLAY_METHOD, t0)
