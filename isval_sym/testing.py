"""Checks for users' own test suites: ``assert_sampler`` and the pass rule the pytest plugin uses.

A report *holds* when its verdict is PROVED or VERIFIED, or, if the spec (or manifest
entry) has an ``expect`` block, when it fails exactly as that block says.
"""
from __future__ import annotations

from typing import Any, Optional

from .model import SpecReport


def holds(report: SpecReport) -> bool:
    """The pass rule of ``isval`` (exit status 0) for one report."""
    from .report import expectation_met
    if report.verdict == "ERROR":
        return False
    met = expectation_met(report)
    return met if met is not None else report.verdict in ("PROVED", "VERIFIED")


def failure_text(report: SpecReport) -> str:
    """What a failing report says: the CLI's table and localisation for it."""
    from .report import format_table
    return format_table([report])


def assert_sampler(spec: str, *, c: Optional[str] = None, py: Optional[str] = None,
                   precision: str = "auto", **options: Any) -> SpecReport:
    """Assert that ``spec`` holds, or, given ``c=`` (C file) or ``py=`` (Python file or
    module), that the implementation matches ``spec`` at ``precision`` (``float32``,
    ``float64`` or ``auto``: C follows its ABI, float32 being the C float ABI; Python
    reads it from the dtype the implementation returns; ``precision.Tolerance``).
    ``options`` go to ``isval_sym.check_impl`` (sample=, pdf=, inverse=, points=, seed=,
    ...) or, without an implementation, to
    ``ProveOptions`` (timeout=, points=, ...).

    Raises AssertionError with the report text (verdicts, evidence, where it fails);
    returns the report otherwise.
    """
    __tracebackhide__ = True
    if precision not in ("float64", "float32", "auto"):
        raise ValueError(f"precision must be float64, float32 or auto, not {precision!r}")
    if c and py:
        raise ValueError("give at most one of c= and py=")
    if c or py:
        from . import check_impl
        report = check_impl(spec, c=c, py=py, precision=precision, **options)
    else:
        from .prove import ProveOptions, prove_path
        report = prove_path(spec, ProveOptions(**options))
    if not holds(report):
        raise AssertionError(report.error if report.verdict == "ERROR" and report.error
                             else failure_text(report))
    return report
