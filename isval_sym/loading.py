"""Spec loading and derivation under a hard CPU-time limit (and a wall-clock backstop).

Loading builds and checks sympy objects (lets substituted into the transform, a
triangle's area) and derivation differentiates them; on a hostile spec either
can run for minutes (a ``let`` chain where each let squares the previous one
differentiates an exponentially large tree).  Both therefore run in a forked
child (:func:`isval_sym.budget.run_limited`) that is killed when its limit runs
out, and whatever ends them comes back as a one-line :class:`SpecError`
naming the limit.  The result crosses back by pickle, which keeps shared
subtrees shared.
"""
from __future__ import annotations

from typing import Any, Callable

from .budget import WALL_FACTOR, cpu_backstop, run_limited
from .derive import Derivation, derive
from .errors import SpecError
from .model import Spec

LOAD_TIMEOUT_S = 30.0   # loading budget (CPU s) of the commands without --timeout for sympy (gen, check-impl)


def _job_in_child(path: str, job: Callable[[Spec], Any]) -> tuple[Any, ...]:
    from .spec import load_spec
    try:
        return ("ok", job(load_spec(path)), None)
    except SpecError as err:
        return ("spec-error", err.file, err.field, err.message)


_WARM = ("yaml", "isval_sym.spec", "isval_sym.exprparse", "isval_sym.mixture_load",
         "sympy.integrals", "sympy.integrals.manualintegrate", "sympy.integrals.risch",
         "sympy.physics.units",      # sp.simplify imports it on every call (0.3 s in a fresh child)
         "sympy.codegen", "sympy.sets", "sympy.combinatorics", "sympy.tensor",
         "sympy.assumptions", "isval_sym.symbolic.interval")
_warmed = False


def warm() -> None:
    """Import, once in this process, the modules the forked children (loading, certificate
    replay, symbolic strategies) would otherwise each import again: a fork inherits them."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    import importlib
    for name in _WARM:
        try:
            importlib.import_module(name)
        except ImportError:   # an optional module: the child imports what it needs
            pass


def run_on_spec(path: str, job: Callable[[Spec], Any], timeout: float, what: str) -> Any:
    """``job(load_spec(path))`` in one child limited to ``timeout`` CPU seconds (the limit that
    decides, load-independent) and killed after ``WALL_FACTOR x timeout x deadline.contention()``
    seconds of wall clock (the backstop, for a child that stops using CPU): loading and
    whatever sympy does for the job (e.g. printing code) share that limit; the result
    (picklable) comes back, a time-out or error as a one-line SpecError naming ``what``."""
    warm()
    wall = cpu_backstop(timeout, WALL_FACTOR)
    status, value = run_limited(_job_in_child, path, job, timeout=wall, cpu_limit=timeout)
    if status in ("timeout", "cpu"):
        limit = f"{timeout:g} s of CPU time" if status == "cpu" else f"{wall:.3g} s of wall clock"
        raise SpecError(path, "spec", f"{what} exceeded its budget of {limit} "
                        "(the spec's expressions are too costly; simplify its lets, constants or vertices)")
    if status != "ok":
        raise SpecError(path, "spec", f"{what} failed: {value}")
    if value[0] == "spec-error":
        raise SpecError(value[1], value[2], value[3])
    return value[1]


def _spec(spec: Spec) -> Spec:
    return spec


def _spec_and_derivation(spec: Spec) -> tuple[Spec, Derivation]:
    return spec, derive(spec)


def load_limited(path: str, timeout: float = LOAD_TIMEOUT_S) -> Spec:
    """``spec.load_spec(path)`` in a child killed after ``timeout`` seconds (SpecError then)."""
    return run_on_spec(path, _spec, timeout, "loading")


LOAD_FLOOR_S = 8.0
"""Loading and derivation in ``prove`` get ``max(--timeout, LOAD_FLOOR_S)`` seconds: a bundled
spec needs under 1 s even on a busy machine, and ``--timeout 0`` (no symbolic search) must
still load."""


def load_and_derive(path: str, timeout: float) -> tuple[Spec, Derivation]:
    """Load ``path`` and derive its identity quantities in one child limited to
    ``max(timeout, LOAD_FLOOR_S)`` CPU seconds (``isval prove --timeout``; ``run_on_spec``)."""
    return run_on_spec(path, _spec_and_derivation, max(timeout, LOAD_FLOOR_S),
                       "loading and derivation (--timeout)")
