"""Run every check on one spec and combine them into a verdict.

The sampler holds only if all of these hold:

1. the local identity ``sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u)`` (symbolic proof,
   else QMC numerics at float64 with mpmath re-evaluation; numerics also run as
   a confirmation of a proof),
2. the sign check ``pdf(T(u)) >= 0`` (needed by the squared form of the proof),
3. normalisation ``∫_support pdf dμ = 1`` (symbolic within budget, else RQMC),
4. injectivity: a proved inverse ``T⁻¹(T(u)) = u``, or else the global
   coverage check (cell indicators and moments, sample side vs pdf side).

Each is a ``pipeline.Check``; the verdict is ``pipeline.combine`` (shared with
``check-impl``): identity, sign and normalisation are REQUIRED, the inverse and coverage
are INJECTIVITY alternatives, χ² is INFO.  So: FAILED if any check fails; PROVED if the
identity, sign, normalisation and inverse are all proved symbolically; VERIFIED otherwise.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

from . import certificate, chi2, coverage, deadline, image_normalisation, numeric, qmc, symbolic
from . import inverse as inverse_check
from .budget import WALL_FACTOR, Budget
from .derive import Derivation, derive
from .errors import SpecError
from .model import Spec
from .pipeline import Check, Role, combine, roles_of, run_checks
from .results import CheckName, CheckResult, Localisation, SpecReport, Status


SLICES = {CheckName.IDENTITY: 0.39, CheckName.SIGN: 0.13, CheckName.NORMALISATION: 0.25,
          CheckName.INVERSE: 0.23}
"""Fractions of ``--timeout`` per symbolic step, in CPU seconds (``budget.Budget``), which do
not depend on the machine's load (reproducible verdicts).  They sum to 1; the steps run in
the order identity, sign, inverse, normalisation, and what a step leaves unused passes to the
next (``ProveContext.carry``), so the whole search uses at most ``--timeout`` CPU seconds and
a late step is not starved when the early ones finish quickly.  Each step's wall backstop is
``budget.WALL_FACTOR`` x its CPU seconds x the contention."""

NUMERIC_FACTOR = 2.0
NUMERIC_FLOOR = 2.0
"""The numeric checks of one spec (lambdify and printing included) get
max(NUMERIC_FLOOR, NUMERIC_FACTOR x ``--timeout``) seconds of CPU time in all, in fixed
slices (``NUMERIC_SLICES``); the floor keeps ``--timeout 0`` (no symbolic search) a numeric
run (``ProveOptions.numeric_floor``)."""
NUMERIC_SLICES = {CheckName.IDENTITY: 0.35, CheckName.SIGN: 0.10, CheckName.NORMALISATION: 0.25,
                  CheckName.INVERSE: 0.10, CheckName.COVERAGE: 0.20}
"""A numeric slice's wall-clock backstop is ``budget.WALL_FACTOR`` x its CPU seconds x the machine's
contention when the slice starts (``deadline.contention``, 1 on an idle machine, at most
``deadline.MAX_STRETCH``), so a slice slowed by other jobs still ends by its CPU limit."""
LOAD_SHARE = 1.0
"""Loading and deriving a spec run in a child limited to LOAD_SHARE x ``--timeout`` (``loading``)."""
REPLAY_FACTOR = 2.0
REPLAY_FLOOR = certificate.REPLAY_CPU_S
"""A spec's certificate replays (all its recorded checks, one child) get
max(REPLAY_FLOOR, REPLAY_FACTOR x ``--timeout``) CPU seconds, with a wall backstop of
``budget.WALL_FACTOR`` x that (``replay_cpu``, ``certificate.replay_wall``)."""


def replay_cpu(timeout: float) -> float:
    """CPU seconds of one spec's certificate replay child at ``--timeout``."""
    return max(float(REPLAY_FLOOR), REPLAY_FACTOR * timeout)


def numeric_cpu(timeout: float, floor: float = NUMERIC_FLOOR) -> float:
    """CPU seconds of all numeric checks of one spec at ``--timeout``."""
    return max(float(floor), NUMERIC_FACTOR * timeout)


def total_bound(timeout: float, floor: float = NUMERIC_FLOOR, stretch: float = 1.0) -> dict[str, float]:
    """The stated wall-clock bound of ``prove`` on one spec at ``--timeout`` (seconds), on a
    machine whose contention (``deadline.contention``) is ``stretch`` (1 idle; at most
    ``deadline.MAX_STRETCH``), which multiplies the loading limit and the two backstops:

    ``total = load + symbolic + replay_wall + numeric_wall`` where ``load`` is the wall backstop
    of the loading child (``loading.load_and_derive``: its CPU limit x ``budget.WALL_FACTOR``),
    ``symbolic`` the wall backstop of the search slices (their primary limit is ``--timeout``
    CPU seconds in all, ``SLICES``; backstop ``budget.WALL_FACTOR`` x that),
    ``replay_wall`` the wall backstop of the certificate replay child (its primary limit is
    ``replay_cpu`` CPU seconds, load-independent) and ``numeric_wall`` the wall backstops of the
    numeric slices (primary limit ``numeric_cpu`` CPU seconds).  The replay and the search both
    appear, since a certificate that fails to replay under ``--write-proofs`` is searched again.
    Process start-up is outside it.

    ``hard_total`` covers a machine whose contention rises after it was measured: work still
    using CPU at its wall backstop is given up to ``deadline.EXTEND_FACTOR`` x that (a child in
    ``budget.run_limited``, a numeric slice in ``deadline.run``), so every part may stretch
    that much."""
    from .loading import LOAD_FLOOR_S
    numeric = WALL_FACTOR * numeric_cpu(timeout, floor) * stretch
    search = WALL_FACTOR * timeout * stretch
    load = WALL_FACTOR * max(LOAD_SHARE * timeout, LOAD_FLOOR_S) * stretch
    replay = certificate.replay_wall(replay_cpu(timeout)) * stretch
    total = load + search + replay + numeric
    return {"load": load, "symbolic": search, "symbolic_cpu": float(timeout), "replay_cpu": replay_cpu(timeout),
            "replay_wall": replay, "numeric_wall": numeric, "numeric_cpu": numeric_cpu(timeout, floor),
            "total": total, "hard_total": deadline.EXTEND_FACTOR * total}


@dataclass(frozen=True)
class ProveOptions:
    """Knobs of ``isval prove`` (defaults are the CLI's)."""

    timeout: float = 8.0          # per-spec budget, CPU seconds: symbolic slices, numeric slices; total_bound()
    points: int = 4096            # QMC points for the identity check
    normalisation_points: int = 2 ** 13   # RQMC points per replicate for normalisation
    coverage_points: int = 2 ** 12        # jittered u points per param vector for coverage
    inverse_points: int = 4096            # QMC points for the numeric inverse round trip
    mass_points: int = 2 ** 12            # coverage points localising a failed normalisation
    seed: int = 0
    explain: bool = False
    chi2: bool = False
    chi2_samples: int = 2 ** 16
    proofs: str = "use"           # proof certificates: "use" (replay), "write" (also write), "off"
    numeric_floor: float = NUMERIC_FLOOR   # least CPU seconds of all numeric checks (numeric_cpu)


@dataclass
class ProveContext:
    """What every check of ``prove`` reads: the spec, its derivation, the options and the
    results so far (the injectivity step reads the inverse's)."""

    spec: Spec
    deriv: Derivation
    opts: ProveOptions
    prover: certificate.Session   # the symbolic provers: a matching certificate replayed, else the search
    seen: dict[str, CheckResult] = field(default_factory=dict)   # results so far, by check name
    spent: dict[str, float] = field(default_factory=dict)        # numeric CPU seconds used, by step
    carry: float = 0.0     # symbolic CPU seconds the earlier steps left unused (SLICES)

    def __post_init__(self) -> None:
        qmc.load()     # the Sobol generator's import, before any numeric slice starts
        from .loading import warm
        warm()         # what every strategy child would import: the same cost in each, whatever ran before

    def budget(self, step: CheckName) -> Budget:
        """This step's slice of ``--timeout`` plus what the earlier steps left (``carry``); a
        larger ``--timeout`` also scales each strategy's own cap."""
        return Budget(SLICES[step] * self.opts.timeout + self.carry, scale=max(1.0, self.opts.timeout / 8.0))

    def symbolic(self, step: CheckName, prove: Callable[[Budget], Optional[CheckResult]]) -> Optional[CheckResult]:
        """``prove(budget)`` for one symbolic step; what it leaves unused carries to the next.
        The certificate's replays run first, outside every step's budget."""
        self.prover.prepare(self.deriv)
        b = self.budget(step)
        res = prove(b)
        self.carry = b.remaining()
        return res


    def numeric_slice(self, step: CheckName) -> float:
        """CPU seconds left of this step's numeric slice."""
        total = NUMERIC_SLICES[step] * numeric_cpu(self.opts.timeout, self.opts.numeric_floor)
        return max(0.0, total - self.spent.get(step, 0.0))

    def bounded(self, step: CheckName, check: CheckName, what: str, fn: Callable[[], CheckResult],
                progress: Optional[list] = None) -> CheckResult:
        """``fn()`` within what is left of ``step``'s numeric slice (``deadline``); when the slice
        runs out, an UNKNOWN ``check`` naming the budget and what was done.  ``progress`` is the
        [done, total] list the check's progress callback fills."""
        cpu = self.numeric_slice(step)
        res, use = deadline.run(fn, cpu, WALL_FACTOR * cpu, deadline.contention())
        self.spent[step] = self.spent.get(step, 0.0) + use.cpu
        budget = dict(use.to_json(), step=str(step), timeout=self.opts.timeout,
                      slice=f"{NUMERIC_SLICES[step]:g} x max({self.opts.numeric_floor:g}, {NUMERIC_FACTOR:g} x "
                            f"--timeout) CPU s, wall backstop {WALL_FACTOR:g}x x contention")
        if res is not None:
            res.evidence["budget"] = budget
            return res
        done = ""
        if progress:
            done = f"; done: {progress[0]} of {progress[1]} evaluations"
        return CheckResult(check=check, status=Status.UNKNOWN, method="qmc",
                           message=(f"{what} did not finish within its numeric budget ({use.ended_by}: "
                                    f"{cpu:.3g} s CPU, {use.wall_limit * use.stretch:.3g} s wall, of --timeout "
                                    f"{self.opts.timeout:g}){done}"),
                           evidence={"budget": budget, "points": progress[1] if progress else 0,
                                     "precision": "float64", "done": progress[0] if progress else 0},
                           seconds=use.wall)


def _timed(fn: Callable[[], Optional[CheckResult]]) -> Optional[CheckResult]:
    t0 = time.perf_counter()
    res = fn()
    if res is not None and not res.seconds:
        res.seconds = time.perf_counter() - t0
    return res


def squared_form_with_numeric_sign(sym: CheckResult, num: CheckResult) -> CheckResult:
    """The identity when det(JᵀJ)·(w·pdf)² = p_in² is proved but pdf >= 0 holds only
    numerically: a numeric verdict, so it names the numeric evidence (points, generator,
    seed, tolerance, precision) beside the symbolic strategy."""
    evidence = dict(sym.evidence)
    evidence.update({k: v for k, v in num.evidence.items()
                     if k in ("points", "generator", "seed", "tolerance", "float_tolerance", "precision")})
    evidence["numeric_confirmation"] = {"status": num.status, **num.evidence}
    return CheckResult(check=CheckName.IDENTITY,
                       status=Status.VERIFIED if num.status == Status.VERIFIED else Status.UNKNOWN,
                       method=f"{sym.method}, squared form + {num.method} (sign)",
                       message=("squared identity det(JᵀJ)·(w·pdf)² = p_in² proved symbolically; "
                                "the sign pdf(T(u)) >= 0 holds numerically only"),
                       evidence=evidence, where=sym.where, seconds=sym.seconds + num.seconds)


def identity_and_sign(ctx: ProveContext) -> list[CheckResult]:
    """Symbolic identity + sign (each in its own budget slice), confirmed (or decided) by QMC."""
    spec, deriv, opts = ctx.spec, ctx.deriv, ctx.opts
    sym = _timed(lambda: ctx.symbolic(CheckName.IDENTITY, lambda b: ctx.prover.prove_identity(spec, deriv, b)))
    sign = _timed(lambda: ctx.symbolic(CheckName.SIGN, lambda b: ctx.prover.prove_sign(spec, deriv, b)))
    seen = [0, 0]

    def rec(done: int, total: int) -> None:
        seen[:] = [done, total]
    num = _timed(lambda: ctx.bounded(
        CheckName.IDENTITY, CheckName.IDENTITY, "the numeric identity check",
        lambda: numeric.check_identity(spec, deriv, points=opts.points, seed=opts.seed, progress=rec), seen))
    assert sym is not None and sign is not None and num is not None
    if num.status == Status.FAILED:
        if sym.status == Status.PROVED and (sign.status == Status.PROVED or sym.evidence.get("form") == "direct"):
            num.message = ("numerics contradict the symbolic proof (reported as FAILED; "
                           "please report this spec): " + num.message)
        elif sym.status == Status.PROVED:
            num.message = ("the squared identity det(JᵀJ)·(w·pdf)² = p_in² is proved, so the ratio is ±1: "
                           + num.message)
        num.evidence["symbolic"] = {"status": sym.status, "strategy": sym.evidence.get("strategy")}
        return [num, sign if sign.status in (Status.PROVED, Status.FAILED) else _qmc_sign(ctx, sign)]
    if sym.status == Status.PROVED:
        if sign.status == Status.PROVED or sym.evidence.get("form") == "direct":
            sym.evidence["numeric_confirmation"] = {"status": num.status, **num.evidence}
            sym.seconds += num.seconds
            return [sym, sign]
        return [squared_form_with_numeric_sign(sym, num), _numeric_sign(num)]
    if sym.status == Status.FAILED:
        # a symbolic disproof stands; numerics found no failing point (e.g. sets of measure zero)
        sym.evidence["numeric"] = {"status": num.status, **num.evidence}
        return [sym, sign if sign.status in (Status.PROVED, Status.FAILED) else _qmc_sign(ctx, sign)]
    num.evidence["symbolic"] = {"status": sym.status, "tried": sym.evidence.get("tried", [])}
    num.message = (num.message + " " if num.message else "") + "(symbolic simplification did not finish within budget)"
    return [num, sign if sign.status != Status.UNKNOWN else _numeric_sign(num)]


def _qmc_sign(ctx: ProveContext, sym: CheckResult) -> CheckResult:
    """pdf(T(u)) >= 0 decided at the identity's QMC points when the symbolic sign check did not
    finish, and the identity ratio can't vouch for it (it failed): a negative pdf is then a sign
    failure where it is negative, not only an identity failure."""
    res = ctx.bounded(CheckName.SIGN, CheckName.SIGN, "the numeric sign check",
                      lambda: numeric.check_sign(ctx.spec, ctx.deriv, points=ctx.opts.points, seed=ctx.opts.seed))
    res.evidence["symbolic"] = {"status": sym.status, "message": sym.message}
    return res


def _numeric_sign(num: CheckResult) -> CheckResult:
    """The sign of pdf(T(u)) is covered by the numeric ratio check (a negative pdf fails it)."""
    return CheckResult(check=CheckName.SIGN, status=Status.VERIFIED if num.status == Status.VERIFIED else num.status,
                       method="qmc (via identity ratio)",
                       message="pdf(T(u)) >= 0 at every identity point",
                       evidence={k: num.evidence[k] for k in ("points", "generator", "seed") if k in num.evidence})


def normalisation(ctx: ProveContext) -> CheckResult:
    """Symbolic integral within budget; else, when the identity, the sign and the inverse hold,
    the change of variables (1 over T's image) plus the stray mass (``image_normalisation``);
    else RQMC over the support.  A failure is localised over the support."""
    spec, opts = ctx.spec, ctx.opts
    sym = _timed(lambda: ctx.symbolic(CheckName.NORMALISATION, lambda b: ctx.prover.prove_normalisation(spec, b)))
    assert sym is not None
    if sym.status == Status.PROVED and not _premises_proved(ctx, sym):
        sym.status = Status.UNKNOWN   # a conditional proof whose premises do not all hold symbolically
        sym.message = ("not counted: " + sym.message + "; premises not all PROVED: "
                       + ", ".join(f"{n} {ctx.seen[CheckName(n)].status if CheckName(n) in ctx.seen else 'missing'}"
                                   for n in sym.evidence.get("requires", [])))
    if sym.status == Status.PROVED:
        return sym
    premises = _image_premises(ctx)
    if sym.status != Status.FAILED and premises is not None:
        res = _by_image(ctx, sym, premises)
        if res is not None:
            return res
    num = _timed(lambda: ctx.bounded(
        CheckName.NORMALISATION, CheckName.NORMALISATION, "the RQMC normalisation check",
        lambda: numeric.check_normalisation(spec, points=opts.normalisation_points, seed=opts.seed)))
    assert num is not None
    if sym.status == Status.FAILED:
        # the symbolic value decides; the RQMC estimate is shown beside it as a cross-check
        sym.evidence["numeric_cross_check"] = {"status": num.status, "message": num.message,
                                               **{k: num.evidence[k] for k in ("points", "replicates", "seed")
                                                  if k in num.evidence}}
        sym.seconds += num.seconds
        res = sym
    else:
        num.evidence["symbolic"] = {"status": sym.status, "message": sym.message}
        res = num
    if res.status == Status.FAILED:
        _localise_mass(ctx, res)
    return res


def unmet_premises(need: list[str], by: dict[CheckName, CheckResult]) -> list[str]:
    """The checks named in ``need`` that are not PROVED among ``by``, each as "name STATUS"
    ("name not run" when absent): what keeps a conditional proof from counting."""
    return [f"{n} {by[CheckName(n)].status}" if CheckName(n) in by else f"{n} not run"
            for n in need if CheckName(n) not in by or by[CheckName(n)].status != Status.PROVED]


def _premises_proved(ctx: ProveContext, res: CheckResult) -> bool:
    """Whether every check a conditional symbolic result ``requires`` (the normalisation by the
    image needs the identity, the sign and the inverse) is PROVED for this spec."""
    return not unmet_premises(res.evidence.get("requires") or [], ctx.seen)


def _localise_mass(ctx: ProveContext, res: CheckResult) -> None:
    """Add the coverage cells of a failed normalisation (within the step's numeric slice)."""
    box: list[dict] = []

    def run() -> CheckResult:
        box.append(mass_mismatch(ctx.spec, ctx.opts))
        return CheckResult(check=CheckName.NORMALISATION, status=Status.INFO, method="coverage", message="")
    ctx.bounded(CheckName.NORMALISATION, CheckName.NORMALISATION, "localising the mass", run)
    if box:
        res.where = res.where.merged(box[0]) if res.where is not None else Localisation(box[0])


def _image_premises(ctx: ProveContext) -> Optional[str]:
    """How the identity, the sign and a left inverse were established, when all three hold."""
    got = [ctx.seen.get(name) for name in (CheckName.IDENTITY, CheckName.SIGN, CheckName.INVERSE)]
    if ctx.spec.inverse is None or any(r is None or not r.status.holds for r in got):
        return None
    return ", ".join(f"{r.check} {r.status}" for r in got if r is not None)


def _by_image(ctx: ProveContext, sym: CheckResult, premises: str) -> Optional[CheckResult]:
    """The change-of-variables normalisation; a FAILED that plain RQMC contradicts (it resolves
    ∫ = 1) is UNKNOWN with both estimates; an unresolved one falls back to RQMC (None)."""
    spec, opts = ctx.spec, ctx.opts
    res = _timed(lambda: ctx.bounded(
        CheckName.NORMALISATION, CheckName.NORMALISATION, "the change-of-variables normalisation",
        lambda: image_normalisation.check(spec, points=opts.normalisation_points, seed=opts.seed,
                                          premises=premises)))
    assert res is not None
    res.evidence["symbolic"] = {"status": sym.status, "message": sym.message}
    if res.status == Status.VERIFIED:
        return res
    if res.status == Status.UNKNOWN:
        return None
    num = _timed(lambda: ctx.bounded(
        CheckName.NORMALISATION, CheckName.NORMALISATION, "the RQMC normalisation check",
        lambda: numeric.check_normalisation(spec, points=opts.normalisation_points, seed=opts.seed)))
    assert num is not None
    res.evidence["rqmc_cross_check"] = {"status": num.status, "message": num.message}
    res.seconds += num.seconds
    if num.status == Status.VERIFIED:
        res.status, res.where = Status.UNKNOWN, None
        res.message = ("the change of variables finds stray mass but RQMC over the support resolves ∫ = 1: "
                       + res.message)
        return res
    _localise_mass(ctx, res)
    return res


def mass_mismatch(spec: Spec, opts: ProveOptions) -> dict:
    """Where the pdf's mass disagrees with the sampler's: coverage cells on the support.

    Under-covered cells hold pdf mass the sampler does not deliver (e.g. a pdf that is
    nonzero where T never goes); over-covered cells get more samples than the pdf claims.
    """
    cov = coverage.check_coverage(spec, points=opts.mass_points, seed=opts.seed)
    if not cov.where:
        return {}
    return {"under_covered": cov.where.get("under_covered", []),
            "over_covered": cov.where.get("over_covered", []),
            "params": cov.where.get("params"),
            "meaning": "support cells where the pdf claims more mass than the sampler delivers "
                       "(under-covered) or less (over-covered)"}


def injectivity(ctx: ProveContext) -> list[CheckResult]:
    """A proved inverse, else its numeric round trip and the global coverage test."""
    spec, opts = ctx.spec, ctx.opts
    out: list[CheckResult] = []
    inv = None
    if spec.inverse is not None:
        inv = _timed(lambda: ctx.symbolic(CheckName.INVERSE, lambda b: ctx.prover.prove_inverse(spec, b)))
        if inv is None or inv.status not in (Status.PROVED, Status.FAILED):
            num = _timed(lambda: ctx.bounded(
                CheckName.INVERSE, CheckName.INVERSE, "the numeric inverse round trip",
                lambda: inverse_check.check_inverse_numeric(spec, points=opts.inverse_points, seed=opts.seed)))
            assert num is not None
            if inv is not None:
                num.evidence["symbolic"] = {"status": inv.status, "message": inv.message}
            inv = num
        out.append(inv)
    if inv is None or inv.status != Status.PROVED:
        cov = _timed(lambda: ctx.bounded(
            CheckName.COVERAGE, CheckName.COVERAGE, "the coverage check",
            lambda: coverage.check_coverage(spec, points=opts.coverage_points, seed=opts.seed)))
        assert cov is not None
        out.append(cov)
    return out


def count_premises(results: list[CheckResult]) -> None:
    """A proof that assumed other checks (``evidence["premises"]``: the inverse side of the
    identity assumes T⁻¹∘T = id, the inverse check's) counts only when each of them is PROVED
    among ``results``; else it becomes its numeric confirmation (VERIFIED when that held), with
    the symbolic work and the unmet premises named.  Changes ``results`` in place."""
    by = {r.check: r for r in results}
    for res in results:
        need = res.evidence.get("premises") or []
        if res.status != Status.PROVED or not need:
            continue
        unmet = unmet_premises(need, by)
        if not unmet:
            continue
        conf = res.evidence.get("numeric_confirmation") or {}
        res.evidence.update({k: v for k, v in conf.items()
                             if k in ("points", "generator", "seed", "tolerance", "float_tolerance", "precision")})
        res.evidence["symbolic_conditional"] = {"strategy": res.evidence.get("strategy"), "unmet_premises": unmet}
        res.status = Status.VERIFIED if conf.get("status") == Status.VERIFIED else Status.UNKNOWN
        res.method = f"{res.method}, conditional + qmc"
        res.message = (f"proved symbolically only given {', '.join(need)} PROVED, and it is not "
                       f"({', '.join(unmet)}): counted by its numeric confirmation ({conf.get('status', 'none')})")


def _injectivity_and_premises(ctx: ProveContext) -> list[CheckResult]:
    """``injectivity``, then the identity's premises counted against it (before the
    normalisation, whose change-of-variables route needs the identity PROVED)."""
    out = injectivity(ctx)
    count_premises([*ctx.seen.values(), *out])
    return out


ORDER = (CheckName.IDENTITY, CheckName.SIGN, CheckName.NORMALISATION, CheckName.INVERSE,
         CheckName.COVERAGE, CheckName.CHI2)
"""The order of checks in a report (whatever order they ran in)."""


def _recorded(fn: Callable[[ProveContext], list[CheckResult]]) -> Callable[[ProveContext], list[CheckResult]]:
    """``fn`` with its results kept in ``ctx.seen`` for the later checks."""
    def run(ctx: ProveContext) -> list[CheckResult]:
        out = fn(ctx)
        ctx.seen.update({r.check: r for r in out})
        return out
    return run


def _in_order(results: list[CheckResult]) -> list[CheckResult]:
    rank = {name: i for i, name in enumerate(ORDER)}
    return sorted(results, key=lambda r: rank.get(r.check, len(rank)))


def prove_checks(opts: ProveOptions) -> list[Check[ProveContext]]:
    """The checks of ``prove``, in order, with their roles in the verdict."""
    checks: list[Check[ProveContext]] = [
        Check(CheckName.IDENTITY, Role.REQUIRED, _recorded(identity_and_sign), roles={CheckName.SIGN: Role.REQUIRED}),
        # injectivity runs before normalisation (which may use the inverse); the report keeps ORDER
        Check(CheckName.INVERSE, Role.INJECTIVITY, _recorded(_injectivity_and_premises),
              roles={CheckName.COVERAGE: Role.INJECTIVITY}),
        Check(CheckName.NORMALISATION, Role.REQUIRED, normalisation),
    ]
    if opts.chi2:
        checks.append(Check(CheckName.CHI2, Role.INFO,
                            lambda ctx: chi2.chi2_check(ctx.spec, samples=ctx.opts.chi2_samples,
                                                        seed=ctx.opts.seed)))
    return checks


def prove_spec(spec: Spec, opts: ProveOptions = ProveOptions(),
               deriv: Optional[Derivation] = None) -> SpecReport:
    """All checks on ``spec``; never raises for a valid spec (internal errors become ERROR reports)."""
    t0 = time.perf_counter()
    deriv = deriv if deriv is not None else derive(spec)
    ctx = ProveContext(spec, deriv, opts, certificate.Session(spec, opts.proofs, replay_cpu(opts.timeout), deriv))
    checks = prove_checks(opts)
    results = _in_order(run_checks(checks, ctx))
    explain = symbolic.explain(spec, ctx.deriv, results[0]) if opts.explain else None
    return ctx.prover.finish(SpecReport(path=spec.path, name=spec.name, verdict=combine(results, roles_of(checks)),
                                        assumptions=spec.assumptions(), checks=results,
                                        seconds=time.perf_counter() - t0, expect=spec.expect, explain=explain))


def prove_path(path: str, opts: ProveOptions = ProveOptions()) -> SpecReport:
    """Load and prove one spec file; bad input becomes an ERROR report (exit status 2).

    Loading and derivation run in a child limited to ``opts.timeout`` seconds of their own.
    """
    from .loading import load_and_derive
    from . import mixture_prove
    if mixture_prove.is_mixture_path(path):   # select: / preimages: (a multi-lobe sampler)
        return mixture_prove.prove_mixture_path(path, opts)

    def run() -> SpecReport:
        spec, deriv = load_and_derive(path, opts.timeout)
        return prove_spec(spec, opts, deriv)
    return report_errors(path, run)


def report_errors(path: str, run: Callable[[], SpecReport]) -> SpecReport:
    """``run()``, with bad input (``SpecError``) and an internal fault each turned into a
    one-line ERROR report of ``path``."""
    t0 = time.perf_counter()
    try:
        return run()
    except SpecError as err:
        return SpecReport(path=path, name="", verdict=Status.ERROR, assumptions=[], checks=[],
                          seconds=time.perf_counter() - t0, error=str(err))
    except Exception as err:  # an internal fault must still yield a one-line verdict
        return SpecReport(path=path, name="", verdict=Status.ERROR, assumptions=[], checks=[],
                          seconds=time.perf_counter() - t0,
                          error=f"{path}: internal error: {type(err).__name__}: {err}")
