"""Run every check on one spec and combine them into a verdict.

The sampler holds only if all of these hold:

1. the local identity ``sqrt(det JᵀJ)·w·pdf(T(u)) = p_in(u)`` (symbolic proof,
   else QMC numerics at float64 with mpmath re-evaluation; numerics also run as
   a confirmation of a proof),
2. the sign check ``pdf(T(u)) >= 0`` (needed by the squared form of the proof),
3. normalisation ``∫_support pdf dμ = 1`` (symbolic within budget, else RQMC),
4. injectivity: a proved inverse ``T⁻¹(T(u)) = u``, or else the global
   coverage check (cell indicators and moments, sample side vs pdf side).

Verdict: FAILED if any check fails; PROVED if the identity, sign,
normalisation and inverse are all proved symbolically; VERIFIED otherwise.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

from . import certificate, coverage, numeric, symbolic
from . import inverse as inverse_check
from .budget import Budget
from .derive import derive
from .errors import SpecError
from .model import CheckResult, Spec, SpecReport


@dataclass(frozen=True)
class ProveOptions:
    """Knobs of ``isval prove`` (defaults are the CLI's)."""

    timeout: float = 8.0          # symbolic budget per spec, seconds (wall clock, enforced)
    points: int = 4096            # QMC points for the identity check
    coverage_points: int = 2 ** 12
    seed: int = 0
    explain: bool = False
    chi2: bool = False
    chi2_samples: int = 2 ** 16
    proofs: str = "use"           # proof certificates: "use" (replay), "write" (also write), "off"


def _combine(checks: list[CheckResult]) -> str:
    by = {c.check: c for c in checks}
    if any(c.status in ("FAILED", "ERROR") for c in checks):
        return "FAILED"
    ident, sign = by.get("identity"), by.get("sign")
    if ident is None or ident.status not in ("PROVED", "VERIFIED"):
        return "UNKNOWN"
    if sign is None or sign.status not in ("PROVED", "VERIFIED"):
        return "UNKNOWN"   # the squared identity says nothing about the sign of the pdf
    norm = by.get("normalisation")
    if norm is None or norm.status not in ("PROVED", "VERIFIED"):
        return "UNKNOWN"
    inv, cov = by.get("inverse"), by.get("coverage")
    injective = (inv is not None and inv.status in ("PROVED", "VERIFIED")) or \
        (cov is not None and cov.status == "VERIFIED")
    if not injective:
        return "UNKNOWN"
    proved = all(by.get(k) is not None and by[k].status == "PROVED"
                 for k in ("identity", "sign", "normalisation", "inverse"))
    return "PROVED" if proved else "VERIFIED"


def _timed(fn: Callable[[], Optional[CheckResult]]) -> Optional[CheckResult]:
    t0 = time.perf_counter()
    res = fn()
    if res is not None and not res.seconds:
        res.seconds = time.perf_counter() - t0
    return res


def _identity(spec: Spec, deriv, opts: ProveOptions, budget: Budget, prover=symbolic) -> list[CheckResult]:
    """Symbolic identity + sign, confirmed (or decided) by QMC numerics."""
    sym = _timed(lambda: prover.prove_identity(spec, deriv, budget))
    sign = _timed(lambda: prover.prove_sign(spec, deriv, budget))
    num = _timed(lambda: numeric.check_identity(spec, deriv, points=opts.points, seed=opts.seed))
    assert sym is not None and sign is not None and num is not None
    if num.status == "FAILED":
        if sym.status == "PROVED":
            num.message = ("numerics contradict the symbolic proof (reported as FAILED; "
                           "please report this spec): " + num.message)
        num.evidence["symbolic"] = {"status": sym.status, "strategy": sym.evidence.get("strategy")}
        return [num, sign]
    if sym.status == "PROVED":
        sym.evidence["numeric_confirmation"] = {"status": num.status, **num.evidence}
        sym.seconds += num.seconds
        if sign.status == "PROVED" or sym.evidence.get("form") == "direct":
            return [sym, sign]
        # the squared identity is proved, but pdf >= 0 only holds numerically (if at all)
        sym.status = "VERIFIED" if num.status == "VERIFIED" else "UNKNOWN"
        sym.message = ("squared identity det(JᵀJ)·(w·pdf)² = p_in² proved symbolically; "
                       "the sign pdf(T(u)) >= 0 holds numerically only")
        return [sym, _numeric_sign(num)]
    if sym.status == "FAILED":
        # a symbolic disproof stands; numerics found no failing point (e.g. sets of measure zero)
        sym.evidence["numeric"] = {"status": num.status, **num.evidence}
        return [sym, sign]
    num.evidence["symbolic"] = {"status": sym.status, "tried": sym.evidence.get("tried", [])}
    num.message = (num.message + " " if num.message else "") + "(symbolic simplification did not finish within budget)"
    return [num, sign if sign.status != "UNKNOWN" else _numeric_sign(num)]


def _numeric_sign(num: CheckResult) -> CheckResult:
    """The sign of pdf(T(u)) is covered by the numeric ratio check (a negative pdf fails it)."""
    return CheckResult(check="sign", status="VERIFIED" if num.status == "VERIFIED" else num.status,
                       method="qmc (via identity ratio)",
                       message="pdf(T(u)) >= 0 at every identity point",
                       evidence={k: num.evidence[k] for k in ("points", "generator", "seed") if k in num.evidence})


def _normalisation(spec: Spec, opts: ProveOptions, budget: Budget, prover=symbolic) -> CheckResult:
    """Symbolic integral within budget, else RQMC; a failure is localised over the support."""
    sym = _timed(lambda: prover.prove_normalisation(spec, budget))
    assert sym is not None
    if sym.status == "PROVED":
        return sym
    num = _timed(lambda: numeric.check_normalisation(spec, seed=opts.seed))
    assert num is not None
    if sym.status == "FAILED":
        # the symbolic value decides; the RQMC estimate is shown beside it as a cross-check
        sym.evidence["numeric_cross_check"] = {"status": num.status, "message": num.message,
                                               **{k: num.evidence[k] for k in ("points", "replicates", "seed")
                                                  if k in num.evidence}}
        sym.seconds += num.seconds
        res = sym
    else:
        num.evidence["symbolic"] = {"status": sym.status, "message": sym.message}
        res = num
    if res.status == "FAILED":
        res.where = dict(res.where or {}, **_mass_mismatch(spec, opts))
    return res


def _mass_mismatch(spec: Spec, opts: ProveOptions) -> dict:
    """Where the pdf's mass disagrees with the sampler's: coverage cells on the support.

    Under-covered cells hold pdf mass the sampler does not deliver (e.g. a pdf that is
    nonzero where T never goes); over-covered cells get more samples than the pdf claims.
    """
    cov = coverage.check_coverage(spec, points=2 ** 12, seed=opts.seed)
    if not cov.where:
        return {}
    return {"under_covered": cov.where.get("under_covered", []),
            "over_covered": cov.where.get("over_covered", []),
            "params": cov.where.get("params"),
            "meaning": "support cells where the pdf claims more mass than the sampler delivers "
                       "(under-covered) or less (over-covered)"}


def _injectivity(spec: Spec, opts: ProveOptions, budget: Budget, prover=symbolic) -> list[CheckResult]:
    out: list[CheckResult] = []
    inv = None
    if spec.inverse is not None:
        inv = _timed(lambda: prover.prove_inverse(spec, budget))
        if inv is None or inv.status not in ("PROVED", "FAILED"):
            num = _timed(lambda: inverse_check.check_inverse_numeric(spec, seed=opts.seed))
            assert num is not None
            if inv is not None:
                num.evidence["symbolic"] = {"status": inv.status, "message": inv.message}
            inv = num
        out.append(inv)
    if inv is None or inv.status != "PROVED":
        cov = _timed(lambda: coverage.check_coverage(spec, points=opts.coverage_points, seed=opts.seed))
        assert cov is not None
        out.append(cov)
    return out


def prove_spec(spec: Spec, opts: ProveOptions = ProveOptions()) -> SpecReport:
    """All checks on ``spec``; never raises for a valid spec (internal errors become ERROR checks)."""
    t0 = time.perf_counter()
    def share(fraction: float) -> Budget:
        """A fixed slice of --timeout.  The slices sum to the whole budget, so each check's
        budget is independent of how long the others took (more reproducible verdicts)."""
        return Budget(fraction * opts.timeout, scale=max(1.0, opts.timeout / 8.0))

    deriv = derive(spec)
    checks: list[CheckResult] = []
    proofs = certificate.Session(spec, opts.proofs)   # replays a matching certificate, else searches
    checks += _identity(spec, deriv, opts, share(0.45), proofs)
    checks.append(_normalisation(spec, opts, share(0.3), proofs))
    checks += _injectivity(spec, opts, share(0.25), proofs)
    if opts.chi2:
        from . import chi2
        res = chi2.chi2_test(spec, samples=opts.chi2_samples, seed=opts.seed)
        checks.append(CheckResult(check="chi2", status="INFO", method="Pearson chi-square (informational, "
                                  "does not affect the verdict)",
                                  message=f"{res['samples']} samples, {res.get('cells', '?')} pooled cells, "
                                          f"p-value {res['p_value']:.3g}",
                                  evidence=res))
    explain = symbolic.explain(spec, deriv, checks[0]) if opts.explain else None
    return proofs.finish(SpecReport(path=spec.path, name=spec.name, verdict=_combine(checks),  # type: ignore[arg-type]
                                    assumptions=spec.assumptions(), checks=checks,
                                    seconds=time.perf_counter() - t0, expect=spec.expect, explain=explain))


def prove_path(path: str, opts: ProveOptions = ProveOptions()) -> SpecReport:
    """Load and prove one spec file; bad input becomes an ERROR report (exit status 2)."""
    from .spec import load_spec
    t0 = time.perf_counter()
    try:
        spec = load_spec(path)
        return prove_spec(spec, opts)
    except SpecError as err:
        return SpecReport(path=path, name="", verdict="ERROR", assumptions=[], checks=[],
                          seconds=time.perf_counter() - t0, error=str(err))
    except Exception as err:  # an internal fault must still yield a one-line verdict
        return SpecReport(path=path, name="", verdict="ERROR", assumptions=[], checks=[],
                          seconds=time.perf_counter() - t0,
                          error=f"{path}: internal error: {type(err).__name__}: {err}")
