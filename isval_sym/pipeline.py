"""Checks as units, and the one verdict rule that ``prove`` and ``check-impl`` share.

A :class:`Check` has a name, a :class:`Role` in the verdict and ``run(context)``,
which returns its results (usually one; the identity unit of ``prove`` returns the
identity and the sign).  A pipeline is a context and a list of checks:
``run_checks`` runs them in order, ``combine`` turns the results into a verdict:

- FAILED if any check FAILED (a failure anywhere is a finding);
- else ERROR if any check is ERROR (something could not be checked at all);
- else UNKNOWN if a ``REQUIRED`` check does not hold, or if there are
  ``INJECTIVITY`` checks and none of them holds (an injective map needs one proof
  of injectivity: a proved or verified inverse, or the coverage test);
- else PROVED if every counted check is PROVED, VERIFIED otherwise.

``INFO`` checks (and INFO results) never change the verdict.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Callable, Generic, Iterable, Mapping, Optional, Sequence, TypeVar, Union

from .results import CheckName, CheckResult, Status

C = TypeVar("C")


class Role(StrEnum):
    """How a check's status enters the verdict (module doc)."""

    REQUIRED = "required"
    INJECTIVITY = "injectivity"
    INFO = "info"


@dataclass(frozen=True)
class Check(Generic[C]):
    """One check: ``run(context)`` returns its result(s); ``roles`` overrides ``role``
    for results of other names that the same unit produces."""

    name: CheckName
    role: Role
    run: Callable[[C], Union[CheckResult, Sequence[CheckResult], None]]
    roles: Optional[Mapping[str, Role]] = None


def combine(results: Iterable[CheckResult], roles: Mapping[str, Role]) -> Status:
    """The verdict of ``results`` (module doc).  ``roles`` names every check the pipeline
    declares: a declared REQUIRED check without a result does not hold; a result of an
    undeclared check counts as REQUIRED."""
    results = list(results)
    role = {**{r.check: Role.REQUIRED for r in results}, **roles}
    counted = [r for r in results if r.status != Status.INFO and role[r.check] != Role.INFO]
    if any(r.status == Status.FAILED for r in counted):
        return Status.FAILED
    if any(r.status == Status.ERROR for r in counted):
        return Status.ERROR
    by = {r.check: r for r in counted}
    required = [name for name, rl in role.items() if rl == Role.REQUIRED]
    if not required or not all(name in by and by[name].status.holds for name in required):
        return Status.UNKNOWN
    injective = [by[name] for name, rl in role.items() if rl == Role.INJECTIVITY and name in by]
    if any(rl == Role.INJECTIVITY for rl in role.values()) and not any(r.status.holds for r in injective):
        return Status.UNKNOWN
    holding = [by[name] for name in required] + [r for r in injective if r.status.holds]
    return Status.PROVED if all(r.status == Status.PROVED for r in holding) else Status.VERIFIED


def roles_of(checks: Iterable[Check]) -> dict[str, Role]:
    """The declared role of every result name the ``checks`` can produce."""
    out: dict[str, Role] = {}
    for check in checks:
        out[check.name] = check.role
        out.update(check.roles or {})
    return out


def run_checks(checks: Sequence[Check[C]], context: C,
               progress: Optional[Callable[[str], None]] = None,
               ) -> list[CheckResult]:
    """Run ``checks`` in order on ``context``; a unit's single result is timed unless it
    timed itself (a unit with several results times each of them)."""
    results: list[CheckResult] = []
    for check in checks:
        if progress:
            progress(str(check.name))
        t0 = time.perf_counter()
        out = check.run(context)
        if out is None:
            continue
        batch = [out] if isinstance(out, CheckResult) else list(out)
        if len(batch) == 1 and not batch[0].seconds:
            batch[0].seconds = time.perf_counter() - t0
        results += batch
    return results
