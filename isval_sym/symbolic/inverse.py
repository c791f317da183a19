"""Symbolic proof of the inverse: T⁻¹(T(u)) − u ≡ 0 on (0,1)^n.

Rules: each ``atan2(Y, X)`` in the composition is recognised as
``atan2(c·sin φ, c·cos φ)`` with ``c > 0`` proved and φ = α + β·u linear in one
input; (0,1) is split into cells where φ crosses an odd multiple of π, and on
each cell ``atan2 = φ − 2πk``.  Piecewise branches are resolved per cell when
their conditions are decided on it (else proved branch by branch), using the
interval substitution of :mod:`.core` mapped onto the cell.  PROVED only when
a sound strategy returns the literal 0 for every residual on every cell; a
residual nonzero at an exact probe point at 30 and 50 digits is FAILED there.
"""
from __future__ import annotations

import itertools
import math
import time
from typing import Any, Optional

import sympy as sp

from ..budget import Budget
from ..derive import output_substitution
from ..model import CheckResult, Spec
from ..results import CheckName, Status
from . import ae_rewrite, branches as inverse_trig
from flint import arb

from .interval import Box, compile_expr, decide_boxes, initial_box, nonneg_boxes
from .core import (OPS_LIMITS, REPLAY_METHOD, STRATEGIES, Context, Runner, Undecided, apply_strategy, common_factor,
                   decide_rel, factor_sums, is_zero, make_context, num_at, ops, piecewise_branches,
                   proved_positive, replay, replay_failure, resolve_piecewise, sstr)


VACUOUS = "vacuous_interval"
VACUOUS_BOXES = 2000


def _linear_angle(phi: sp.Expr, inputs: tuple[sp.Symbol, ...]) -> Optional[tuple[sp.Symbol, sp.Expr, sp.Expr]]:
    """phi = alpha + beta*u for one input u and real numbers alpha, beta != 0."""
    fs = phi.free_symbols
    if len(fs) != 1 or next(iter(fs)) not in inputs:
        return None
    u = next(iter(fs))
    try:
        poly = sp.Poly(sp.expand(phi), u)
    except sp.PolynomialError:
        return None
    if poly.degree() != 1:
        return None
    beta, alpha = poly.all_coeffs()
    if not (beta.is_number and alpha.is_number and beta.is_real and alpha.is_real and beta != 0):
        return None
    return u, alpha, beta


def _atan2_angle(at: sp.Expr, inputs: tuple[sp.Symbol, ...], sub: dict,
                 box: Optional[Box] = None) -> Optional[tuple]:
    """If atan2(Y, X) = atan2(c sin phi, c cos phi) with c > 0 proved and phi linear in one input."""
    Y, X = at.args
    cands = {c.args[0] for c in X.atoms(sp.cos)} | {s.args[0] for s in Y.atoms(sp.sin)}
    for phi in sorted(cands, key=sstr):
        lin = _linear_angle(phi, inputs)
        if lin is None:
            continue
        Z = X * sp.sin(phi) - Y * sp.cos(phi)
        if not _vanishes(Z, box):
            continue
        h = common_factor(sp.Matrix([X, Y]))
        rest = sp.trigsimp(sp.cancel((X * sp.cos(phi) + Y * sp.sin(phi)) / h))
        if box is not None and rest.has(sp.Abs, sp.sign):
            rest = sp.trigsimp(inverse_trig.resolve_on_box(rest, box))
        sub_in = {k: v for k, v in sub.items() if k in inputs}
        # cheapest first (the disjunction, not the order, decides)
        if all(proved_positive(f, sub) or (box is not None and _positive_ae(f, box))
               or proved_positive(factor_sums(f.xreplace(sub_in)))
               or proved_positive(factor_sums(f.xreplace(sub)))
               for f in (h, rest)):
            return (phi,) + lin
    return None


def _vanishes(z: sp.Expr, box: Optional[Box]) -> bool:
    """``z ≡ 0``: by ``cancel``, by ``trigsimp``, or (on a box) by that ``trigsimp`` form after
    ``_zero_on_box`` resolves its |.| and sign (``trigsimp`` computed once for both)."""
    if is_zero(sp.cancel(sp.together(z))):
        return True
    t = sp.trigsimp(z)
    return is_zero(t) or (box is not None and _zero_on_box(t, box))


def _zero_on_box(z: sp.Expr, box: Box) -> bool:
    """``z ≡ 0`` on the box after its |.| and sign are resolved where interval arithmetic decides
    their argument's sign on the whole box (``sqrt(1 - cos²t) = |sin t| = sin t`` for t in [0, π/2])."""
    if not z.has(sp.Abs, sp.sign):
        return False
    r = inverse_trig.resolve_on_box(z, box)
    return r != z and (is_zero(sp.cancel(r)) or is_zero(sp.trigsimp(r)))


def _positive_ae(f: sp.Expr, box: Box, depth: int = 0) -> bool:
    """f > 0 almost everywhere on the box: f >= 0 by interval arithmetic, f analytic (no |.|,
    sign, Min, Max, Piecewise, ...) and > 0 at the box's centre, so not identically 0 and its
    zero set is null (``sqrt(1 - c2)`` vanishes only at u1 = 0)."""
    from .interval import _NONANALYTIC, _centre_sign
    if depth == 0 and f.has(sp.Abs, sp.sign, sp.Max, sp.Min):
        f = inverse_trig.resolve_on_box(f, box)   # |a|, sign(a) of an a whose sign is proved on the box
    if isinstance(f, sp.Pow) and f.exp.is_Rational and f.exp > 0:
        return _positive_ae(f.base, box, depth) or (   # w**p > 0 where w > 0
            f.exp.is_integer and f.exp.is_even and _positive_ae(-f.base, box, depth))   # or w**(2k) where w < 0
    if isinstance(f, sp.Add) and depth == 0:
        # 1 - c**2 = -(c - 1)*(c + 1): each factor's sign alone (function terms kept whole)
        fns = sorted(f.atoms(sp.Function), key=sstr)
        rep = {fn: sp.Dummy(f"f{i}") for i, fn in enumerate(fns)}
        g = sp.factor(f.xreplace(rep)).xreplace({d: fn for fn, d in rep.items()})
        if isinstance(g, sp.Mul):
            neg = 0
            for a in g.args:
                if a.is_number:
                    if not (a.is_real and a != 0):
                        return False
                    neg += int(bool(a < 0))
                elif _positive_ae(a, box, 1):
                    continue
                elif _positive_ae(-a, box, 1):
                    neg += 1
                else:
                    return False
            return neg % 2 == 0
    if f.has(*_NONANALYTIC) or not f.free_symbols <= set(box):
        return False
    used = {k: v for k, v in box.items() if k in f.free_symbols}
    try:
        if _centre_sign(compile_expr(f), used) <= 0:
            return False
    except Exception:
        return False
    return nonneg_boxes(f, sp.true, box, 500) is not None


def _inverse_setup(spec_inverse: tuple, out_sub: dict, base: dict, inputs: tuple,
                   sub: dict, box: Optional[Box] = None) -> tuple[list[sp.Expr], list[tuple[sp.Expr, Optional[tuple]]]]:
    """Composed residuals T⁻¹(T(u))_k − u_k and the analysis of each atan2 in them (with ``box``,
    the radius may be shown > 0 almost everywhere by interval arithmetic)."""
    # T's own params are renamed by ``base`` too (T(u) is written in the spec's symbols)
    res = [(e.xreplace(out_sub).xreplace(base) - u) for e, u in zip(spec_inverse, inputs)]
    atans = sorted(set().union(*[r.atoms(sp.atan2) for r in res]), key=sstr)
    return res, [(a, _atan2_angle(a, inputs, sub, box)) for a in atans]


def _linear_cuts(res: list[sp.Expr], ctx: Context) -> dict[sp.Symbol, list[sp.Expr]]:
    """Per input u, the points of (0, 1) where a branch condition of the residuals that is
    linear in u alone (``u < 5/6``, ``u < c``) changes: rational numbers, or expressions in
    the params proved strictly inside (0, 1) over the whole param box by interval arithmetic.
    Param-dependent points are kept only when their order with every other point of the same
    input is proved likewise; the points come back sorted."""
    atoms: set = set()
    for r in res:
        for _, c in piecewise_branches(r) if r.has(sp.Piecewise) else []:
            atoms |= {a for a in c.atoms(sp.core.relational.Relational)}
    pbox = {p: v for p, v in initial_box((), ctx.ranges).items()}
    found: dict[sp.Symbol, set] = {}
    for a in sorted(atoms, key=sstr):
        d = sp.expand(a.lhs - a.rhs)
        us = d.free_symbols & set(ctx.inputs)
        if len(us) != 1:
            continue
        u = next(iter(us))
        try:
            poly = sp.Poly(d, u)
        except sp.PolynomialError:
            continue
        if poly.degree() != 1 or poly.all_coeffs()[0].free_symbols & set(ctx.inputs):
            continue
        c1, c0 = poly.all_coeffs()
        root = sp.cancel(-c0 / c1)
        if root.free_symbols - set(ctx.params):
            continue
        if root.is_number:
            if root.is_rational and 0 < root < 1:
                found.setdefault(u, set()).add(root)
            continue
        if (nonneg_boxes(root, sp.true, pbox, strict=True) is not None
                and nonneg_boxes(1 - root, sp.true, pbox, strict=True) is not None
                and (c1.is_number or nonneg_boxes(c1, sp.true, pbox, strict=True) is not None
                     or nonneg_boxes(-c1, sp.true, pbox, strict=True) is not None)):
            found.setdefault(u, set()).add(root)
    out: dict[sp.Symbol, list[sp.Expr]] = {}
    for u, pts in found.items():
        nums = sorted((p for p in pts if p.is_number), key=float)
        syms = sorted((p for p in pts if not p.is_number), key=sstr)
        kept = list(nums)
        for p in syms:
            if all(nonneg_boxes(p - q, sp.true, pbox, strict=True) is not None
                   or nonneg_boxes(q - p, sp.true, pbox, strict=True) is not None for q in kept):
                kept.append(p)
        mids = {}
        for p in kept:
            lo, hi = compile_expr(p)(pbox)
            mids[p] = float((arb(lo) + arb(hi)) / 2)
        out[u] = sorted(kept, key=lambda p: mids[p])
    return out


def _cells(angles: list[tuple], inputs: tuple,
           linear: Optional[dict[sp.Symbol, list[sp.Expr]]] = None) -> list[dict[sp.Symbol, tuple[sp.Expr, sp.Expr]]]:
    """Split (0,1) for each angle input where alpha + beta*u crosses an odd multiple of pi,
    and at the ``linear`` branch points (:func:`_linear_cuts`, only with numeric angle cuts absent
    on that input)."""
    cuts: dict[sp.Symbol, set] = {}
    for _, (phi, u, alpha, beta) in angles:
        lo, hi = sorted([float(alpha), float(alpha + beta)])
        for m in range(math.floor((lo - math.pi) / (2 * math.pi)) - 1, math.ceil((hi + math.pi) / (2 * math.pi)) + 1):
            c = sp.nsimplify(((2 * m + 1) * sp.pi - alpha) / beta)
            if 0 < float(c) < 1:
                cuts.setdefault(u, set()).add(c)
    axes = []
    for u in inputs:
        if linear and u in linear and u not in cuts:
            pts = [sp.Integer(0)] + list(linear[u]) + [sp.Integer(1)]
            axes.append([(u, (a, b)) for a, b in zip(pts, pts[1:])])
            continue
        pts = [sp.Integer(0)] + sorted(cuts.get(u, set()), key=float) + [sp.Integer(1)]
        axes.append([(u, (a, b)) for a, b in zip(pts, pts[1:])])
    return [dict(c) for c in itertools.product(*axes)]


def _cell_sub(cell: dict, ctx: Context) -> dict[sp.Symbol, sp.Expr]:
    sub = dict(ctx.interval)
    psub = {p: ctx.interval[p] for p in ctx.params if p in ctx.interval}
    for u, (a, b) in cell.items():
        t = ctx.fresh[u]
        a, b = sp.sympify(a).xreplace(psub), sp.sympify(b).xreplace(psub)   # param-dependent ends
        sub[u] = a + (b - a) * t / (1 + t)
    return sub


def _cell_box(cell: dict, ctx: Context) -> tuple[dict, Box]:
    """The cell as an affine chart and a box: ``u = a + (b - a)·τ_u`` with τ_u ∈ [0, 1] (exact in
    sympy, so non-dyadic or param-dependent ends such as 5/6 or c lose nothing) and the params on
    their ranges.  Interval decisions on the cell are made on ``cond(chart)`` over the box."""
    box = initial_box(ctx.inputs, ctx.ranges)
    aff: dict = {}
    for u, (a, b) in cell.items():
        if (a, b) == (0, 1):
            continue
        tau = sp.Symbol(f"tau_{u.name}", positive=True)
        aff[u] = sp.sympify(a) + (sp.sympify(b) - sp.sympify(a)) * tau
        del box[u]
        box[tau] = initial_box((tau,), {})[tau]
    return aff, box


def _factor_radicands(c: sp.Basic) -> sp.Basic:
    """Each power of a sum with a non-integer exponent gets its base factored (an identity), so
    interval arithmetic sees ``sqrt((c - 1)**2*(1 - τ))`` instead of a product whose enclosure
    dips below 0."""
    return c.replace(lambda x: isinstance(x, sp.Pow) and not x.exp.is_integer and isinstance(x.base, (sp.Add, sp.Mul)),
                     lambda x: sp.Pow(sp.factor(x.base), x.exp))


def _on_box(c: sp.Basic, cbox: tuple[dict, Box]) -> Optional[bool]:
    """Truth value of ``c`` on the whole cell by interval arithmetic (almost everywhere: see
    :mod:`.interval`), or None."""
    aff, box = cbox
    c = inverse_trig.resolve_on_box(_factor_radicands(c.xreplace(aff)), box)
    if not c.free_symbols <= set(box):
        return None
    got = decide_boxes(c, box, VACUOUS_BOXES)
    return None if got is None else got[0]


def _vacuous(c: sp.Basic, cbox: tuple[dict, Box]) -> bool:
    """The piece condition ``c`` is false on the whole cell, by interval arithmetic."""
    return c is not sp.true and _on_box(c, cbox) is False


def _no_ite(e: sp.Basic) -> sp.Basic:
    """ITE(a, b, c) written as (a & b) | (~a & c), which the decisions below understand."""
    return e.replace(lambda x: isinstance(x, sp.ITE),
                     lambda x: sp.Or(sp.And(x.args[0], x.args[1]), sp.And(sp.Not(x.args[0]), x.args[2])))


def _decide_on_cell(c: sp.Basic, csub: dict, box: Optional[tuple[dict, Box]]) -> Optional[bool]:
    """With a cell ``box``, interval arithmetic on the cell's chart; else (or if undecided)
    ``decide_rel`` on the cell substitution."""
    if box is not None:
        d = _on_box(c, box)
        if d is not None:
            return d
    return decide_rel(c, csub)


def _resolve_on_cell(e: sp.Expr, csub: dict, box: tuple[dict, Box]) -> sp.Expr:
    """Each Piecewise (innermost first) replaced by the branch that provably applies on the cell."""
    return resolve_piecewise(e, csub, lambda cond: _decide_on_cell(cond, csub, box))


def _cell_pieces(r: sp.Expr, repl: dict, csub: dict, box: Optional[tuple[dict, Box]] = None) -> list[tuple[sp.Expr, sp.Basic]]:
    """The residual on one cell: its Piecewise resolved where decided, else its reachable branches.
    With the cell ``box`` (certificates with ``linear_cuts``), ITE conditions are expanded and
    conditions sympy leaves undecided are decided by interval arithmetic on the box."""
    e = r.xreplace(repl)
    if box is not None:
        e = _no_ite(e)
        try:
            return [(_resolve_on_cell(e, csub, box), sp.true)]
        except Undecided:
            return [(b, c) for b, c in piecewise_branches(e) if _decide_on_cell(c, csub, box) is not False]
    try:
        return [(resolve_piecewise(e, csub), sp.true)]
    except Undecided:
        return [(b, c) for b, c in piecewise_branches(e) if decide_rel(c, csub) is not False]


def _inverse_cell_job(r: sp.Expr, repl: dict, csub: dict, strategies: tuple[str, ...],
                      box: Optional[tuple[dict, Box]] = None, v2: bool = False) -> tuple[str, Any]:
    """('zero', [[strategy, variant] per piece]) | ('nonzero', residual) for one residual on one cell.
    A piece whose condition interval arithmetic shows false on the cell's box is ``["vacuous_interval"]``;
    ``v2``: the pieces of :func:`_cell_pieces` with the box."""
    pieces = _cell_pieces(r, repl, csub, box if v2 else None)
    last = ""
    steps = []
    for b, c in pieces:
        if box is not None and _vacuous(c, box):
            steps.append([VACUOUS])
            continue
        ok = False
        for strat in strategies:
            if ops(b) > OPS_LIMITS.get(strat, ops(b)):
                last = f"(not tried: count_ops > {OPS_LIMITS[strat]} for {strat})"
                continue   # deterministic size limit
            for variant in ("raw", "interval") + ((AE,) if v2 and box is not None else ()):
                v = _apply(b, variant, strat, csub, box)
                if is_zero(v):
                    ok = True
                    steps.append([strat, variant])
                    break
                last = sstr(v)
            if ok:
                break
        if not ok:
            return ("nonzero", (last if c is sp.true else f"{last} on {sstr(c)}")[:300])
    return ("zero", steps)


def _replay_cell_job(r: sp.Expr, repl: dict, csub: dict, steps: list, box: Optional[tuple[dict, Box]] = None,
                     v2: bool = False) -> Optional[str]:
    """None if each piece of the residual on the cell is 0 by its recorded [strategy, variant]
    (or shown empty by interval arithmetic, ``["vacuous_interval"]``), else why not."""
    pieces = _cell_pieces(r, repl, csub, box if v2 else None)
    if len(pieces) != len(steps):
        return f"{len(pieces)} pieces, the certificate records {len(steps)}"
    for (b, c), step in zip(pieces, steps):
        if list(step) == [VACUOUS]:
            if box is None or not _vacuous(c, box):
                return f"piece on {sstr(c)[:120]} is not shown empty by interval arithmetic"
            continue
        strat, variant = (list(step) + [None, None])[:2]
        if strat not in STRATEGIES or variant not in ("raw", "interval", AE) or \
                (variant == AE and (box is None or not v2)):
            return f"unknown step {step!r}"
        if not is_zero(_apply(b, variant, strat, csub, box)):
            return f"{variant}+{strat} does not give 0"
    return None


AE = "interval_rewrite"


def _apply(b: sp.Expr, variant: str, strat: str, csub: dict, box: Optional[tuple[dict, Box]]) -> sp.Expr:
    """A strategy on one piece; the variant ``interval_rewrite`` first moves the piece to the
    cell's chart and applies the rewrites of :mod:`.ae_rewrite` proved there."""
    if variant != AE:
        return apply_strategy(b, variant, strat, csub)
    assert box is not None
    aff, cb = box
    return apply_strategy(ae_rewrite.rewrite(b.xreplace(aff), cb), "raw", strat, {})


def _inverse_probe_job(res: list[sp.Expr], probes: list[dict], names: list[str]) -> Optional[dict]:
    for pt in probes:
        for r, name in zip(res, names):
            v = num_at(r, pt, 30)
            if v is None or abs(v) <= 1e-9:
                continue
            v2 = num_at(r, pt, 50)
            if v2 is not None and abs(v2) > 1e-9:
                return {"point": ", ".join(f"{k}={x}" for k, x in pt.items()), "input": name,
                        "residual": f"{abs(v2):.6g}"}
    return None


def prove_inverse(spec: Spec, budget: Budget) -> Optional[CheckResult]:
    """Prove T⁻¹(T(u)) − u ≡ 0 on (0,1)^n (per cell of the atan2 branch cuts, per branch)."""
    if spec.inverse is None:
        return None
    t0 = time.monotonic()
    ctx = make_context(spec)
    run = Runner(budget)
    ev: dict[str, Any] = {"assumptions": ctx.assumptions + ctx.interval_assumptions, "tried": run.tried}

    def result(status: str, msg: str, where: Optional[dict] = None, **extra: Any) -> CheckResult:
        ev.update(extra)
        return CheckResult(check=CheckName.INVERSE, status=status, method="symbolic (sympy)", message=msg,
                           evidence=ev, where=where, seconds=time.monotonic() - t0)

    st, val = run.run("compose", 3.0, _inverse_setup, spec.inverse, output_substitution(spec),
                      ctx.base, ctx.inputs, ctx.interval, initial_box(ctx.inputs, ctx.ranges))
    if st != "ok":
        return result(Status.UNKNOWN, f"could not compose T⁻¹∘T ({st})")
    res, atans = val
    st, val = run.run("atan(tan t) = t - k pi (interval arithmetic)", 2.0, inverse_trig.reduce_inverse_trig, res, ctx)
    res = val if st == "ok" else res
    names = [str(u) for u in ctx.inputs]
    st, bad = run.run("probe", 2.0, _inverse_probe_job, res, ctx.probes, names)
    if st == "ok" and bad:
        run.note("nonzero")
        return result(Status.FAILED, f"T⁻¹(T(u)) != u for {bad['input']} at {bad['point']} "
                      f"(|residual| {bad['residual']}, 50-digit evaluation)", where=bad,
                      strategy="exact-point evaluation")
    units, unhandled, n_cells = _units(res, atans, names, ctx, linear=True)
    branches = []
    status = Status.PROVED
    for label, bcond, name, r, repl, bsub, box in units:
        st, val = run.run(label, 3.0, _inverse_cell_job, r, repl, bsub, ("cancel", "canon", "trigsimp", "simplify"),
                          box, True)
        if st == "ok" and val[0] == "zero":
            run.note("zero")
            branches.append({"condition": bcond, "input": name, "status": Status.PROVED,
                             "strategy": "resolved" if len(val[1]) == 1 else "branches", "steps": val[1]})
        else:
            status = Status.UNKNOWN
            branches.append({"condition": bcond, "input": name, "status": Status.UNKNOWN,
                             "strategy": None, "residual": val[1] if st == "ok" else st})
    extra = {"branches": branches, "strategy": _STRATEGY, "unhandled_atan2": unhandled, "linear_cuts": True}
    if status == Status.PROVED:
        return result(Status.PROVED, f"T⁻¹(T(u)) = u proved on {n_cells} cell(s)", **extra)
    return result(Status.UNKNOWN, "T⁻¹(T(u)) = u not proved symbolically within budget", **extra)


_STRATEGY = ("per-cell resolution of branches; atan2(c sin phi, c cos phi) "
             "= phi - 2 pi k with c > 0 proved and phi in (-pi, pi) + 2 pi k on the cell")


def _units(res: list[sp.Expr], atans: list, names: list[str], ctx: Context,
           linear: bool = False) -> tuple[list[tuple], list[str], int]:
    """The (label, condition, input, residual, atan2 replacement, cell substitution, cell box)
    proof units, the unhandled atan2 terms and the number of cells.  ``linear``: cells are also
    cut at the branch points of conditions linear in one input (:func:`_linear_cuts`; recorded
    as ``linear_cuts`` in the certificate)."""
    angles = [(a, info) for a, info in atans if info is not None]
    unhandled = [sstr(a) for a, info in atans if info is None]
    cells = _cells(angles, ctx.inputs, _linear_cuts(res, ctx) if linear else None)
    units = []
    for cell in cells:
        csub = _cell_sub(cell, ctx)
        cbox = _cell_box(cell, ctx)
        repl = {}
        for a, (phi, u, alpha, beta) in angles:
            lo, hi = cell[u]
            mid = float(alpha + beta * (lo + hi) / 2)
            repl[a] = phi - 2 * sp.pi * round(mid / (2 * math.pi))
        cond = " & ".join(f"{lo} < {u} < {hi}" for u, (lo, hi) in sorted(cell.items(), key=lambda kv: str(kv[0]))
                          if (lo, hi) != (0, 1)) or "True"
        for r, name in zip(res, names):
            if cell is not cells[0] and not r.has(sp.Piecewise) and not (r.atoms(sp.atan2) & set(repl)):
                continue  # cell-independent: proved (or not) once, on the first cell, for the whole box
            if cell is cells[0] and not r.has(sp.Piecewise) and not (r.atoms(sp.atan2) & set(repl)):
                units.append((f"{name} on the whole box", "True", name, r, repl, dict(ctx.interval),
                              ({}, initial_box(ctx.inputs, ctx.ranges))))
            else:
                units.append((f"{name} on {cond}", cond, name, r, repl, csub, cbox))
    return units, unhandled, len(cells)


def inverse_steps(result: Optional[CheckResult]) -> Optional[dict[str, Any]]:
    """The replayable record of a PROVED inverse: per proof unit (cell, input), the step of each piece."""
    if result is None or result.status != Status.PROVED:
        return None
    out: dict[str, Any] = {"units": [{"condition": b["condition"], "input": b["input"], "steps": b["steps"]}
                                     for b in result.evidence["branches"]]}
    if result.evidence.get("linear_cuts"):
        out["linear_cuts"] = True
    return out


def _replay_job(spec_inverse: tuple, out_sub: dict, ctx: Context, record: dict[str, Any]) -> tuple[Optional[str], None]:
    """None if every recomputed proof unit is proved by its recorded steps, else why not."""
    v2 = bool(record.get("linear_cuts"))
    res, atans = _inverse_setup(spec_inverse, out_sub, ctx.base, ctx.inputs, ctx.interval,
                                initial_box(ctx.inputs, ctx.ranges) if v2 else None)
    res = inverse_trig.reduce_inverse_trig(res, ctx)
    units, _, _ = _units(res, atans, [str(u) for u in ctx.inputs], ctx, linear=v2)
    rec = record.get("units") or []
    if len(units) != len(rec):
        return (f"{len(units)} proof units (cell, input), the certificate records {len(rec)}", None)
    for (label, bcond, name, r, repl, bsub, box), ru in zip(units, rec):
        if (bcond, name) != (ru.get("condition"), ru.get("input")):
            return (f"unit {label} differs from the recorded {ru.get('input')} on {ru.get('condition')}", None)
        why = _replay_cell_job(r, repl, bsub, list(ru.get("steps") or []), box, v2)
        if why is not None:
            return (f"{label}: {why}", None)
    return (None, None)


def replay_inverse(spec: Spec, record: dict[str, Any], limit: float) -> CheckResult:
    """Re-execute a certificate's per-cell steps (no search) under ``limit`` seconds."""
    t0 = time.monotonic()
    ctx = make_context(spec)
    run, why, _ = replay("certificate replay", limit, _replay_job, spec.inverse, output_substitution(spec), ctx,
                         record)
    ev: dict[str, Any] = {"assumptions": ctx.assumptions + ctx.interval_assumptions, "tried": run.tried}
    if why is not None:
        return replay_failure(CheckName.INVERSE, why, ev, t0)
    ev.update(strategy=_STRATEGY, branches=[dict(u, status=Status.PROVED) for u in record["units"]],
              linear_cuts=bool(record.get("linear_cuts")))   # kept when a replayed certificate is rewritten
    return CheckResult(check=CheckName.INVERSE, status=Status.PROVED, method=REPLAY_METHOD,
                       message=f"T⁻¹(T(u)) = u proved on {len(record['units'])} proof unit(s)", evidence=ev,
                       seconds=time.monotonic() - t0)
