"""In-process limits for numeric work (lambdify, printing, numpy, mpmath re-evaluation).

Symbolic steps run in killed children (``budget.run_limited``); numeric checks run in the
parent, because what they compile (lambdified functions) is reused and cannot cross a
process boundary.  ``run(fn, cpu_s, wall_s)`` evaluates ``fn()`` with two interval timers:

- ``ITIMER_PROF`` after ``cpu_s`` seconds of this process's CPU time (user + system): the
  primary limit, nearly independent of how loaded the machine is, so verdicts reproduce;
- ``ITIMER_REAL`` after ``wall_s`` seconds of wall clock: the backstop that bounds the run.
  It only ends work that stopped using CPU: when it fires while this process's CPU time is
  still growing (the machine got busier after ``contention`` was measured), it is re-armed
  for ``PROGRESS_WINDOW_S``, window by window while each shows CPU progress, up to
  ``EXTEND_FACTOR x wall_s`` in all (the same rule as ``budget.run_limited``'s children).

Either raises :class:`OutOfTime` (a ``BaseException``, so no ``except Exception`` in a
library swallows it) at the next Python bytecode; ``run`` returns ``(value, usage)`` or
``(None, usage)`` with ``usage.ended_by`` naming the limit.  Timers work in the main thread
only; elsewhere ``fn`` runs unlimited and ``usage.limited`` is False.  Not reentrant, but
an enclosing ``ITIMER_PROF`` (the CPU limit of a ``budget.run_limited`` child) is re-armed
afterwards with what is left of it.

A signal handler's exception can still be lost: Python prints and ignores an exception
raised while it runs a finaliser (``__del__``, a weakref or garbage-collector callback), and
the signal may land there.  So a value is kept only if ``fn`` also *measured* within both
limits; one computed past a limit is discarded (``ended_by`` names that limit), whichever
way the limit was missed.
"""
from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional, TypeVar

T = TypeVar("T")


EXTEND_FACTOR = 3.0
"""Work still using CPU at its wall-clock backstop is given up to this many times that
backstop in all (``run`` here, ``budget.run_limited`` for a child)."""

PROGRESS_WINDOW_S = 0.25
"""Past its backstop, work is given more wall clock window by window while each window shows
CPU progress of at least ``PROGRESS_TICK_S``."""

PROGRESS_TICK_S = 0.01
"""The CPU time a window must show to count as progress: one clock tick (Linux's
``/proc/PID/stat`` counts in 10 ms ticks); the signal handling of a sleeping process uses far
less, a process given an eighth of a core (``MAX_STRETCH``) 30 ms per window."""

MAX_STRETCH = 8.0
"""The most a wall-clock backstop is stretched by contention (``contention``)."""


def _runnable() -> float:
    """Runnable tasks now (the 4th field of /proc/loadavg, "running/total"), 0 if unknown."""
    try:
        with open("/proc/loadavg", encoding="ascii") as fh:
            return float(fh.read().split()[3].split("/")[0])
    except (OSError, IndexError, ValueError):
        return 0.0


def contention() -> float:
    """How many runnable processes share each core: ``clip(max(L1, R) / cores, 1, MAX_STRETCH)``
    with ``L1`` the 1-minute load average and ``R`` the runnable tasks now.

    A CPU-bound step on a machine with ``k`` runnable processes per core gets about ``1/k`` of
    a core, so using ``c`` CPU seconds takes about ``k·c`` seconds of wall clock.  Wall-clock
    backstops of CPU-limited work are multiplied by this factor, so that they still only catch
    a step that stops using CPU (blocked), never a step merely slowed by other jobs: the CPU
    limit stays the one that decides, and the verdict does not depend on load."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 0.0
    cores = os.cpu_count() or 1
    return float(min(MAX_STRETCH, max(1.0, max(load, _runnable()) / cores)))


class OutOfTime(BaseException):
    """A numeric step reached its CPU or wall-clock limit."""

    def __init__(self, kind: str) -> None:
        super().__init__(kind)
        self.kind = kind


@dataclass
class Usage:
    """What one limited call used, and which limit (if any) ended it."""

    cpu_limit: float
    wall_limit: float
    cpu: float = 0.0
    wall: float = 0.0
    ended_by: Optional[str] = None      # None, "cpu time" or "wall clock"
    limited: bool = True
    stretch: float = 1.0                # the wall clock armed was wall_limit x stretch (contention)
    extended: float = 0.0               # wall seconds granted past the armed backstop (CPU progress)

    def to_json(self) -> dict[str, Any]:
        def g(v: float) -> float:
            return float(f"{v:.4g}")
        # the measured times and the machine's contention go under "seconds" (like every timing
        # of a report): the rest is deterministic, so two runs' JSON agree once timings are
        # stripped; "wall_limit_s" is the stated (idle) backstop, armed x seconds.contention, and
        # seconds.extended the wall clock granted past it while the work kept using CPU
        return {"cpu_limit_s": g(self.cpu_limit), "wall_limit_s": g(self.wall_limit),
                "ended_by": self.ended_by, "enforced": self.limited,
                "seconds": {"cpu": g(self.cpu), "wall": g(self.wall), "contention": g(self.stretch),
                            "extended": g(self.extended)}}


def _handlers(wall_s: float) -> tuple[dict[str, Any], Callable[[int, Any], None], Callable[[int, Any], None]]:
    """The shared state and the SIGPROF and SIGALRM handlers of :func:`run`.

    SIGPROF raises ``OutOfTime("cpu time")``.  SIGALRM re-arms the wall clock for
    ``PROGRESS_WINDOW_S`` while this process's CPU time grows and the total stays within
    ``EXTEND_FACTOR x wall_s``, else raises ``OutOfTime("wall clock")``.  Either does nothing
    once ``state["live"]`` is False: the first raise clears it, and so does ``run`` as soon as
    ``fn`` is done.  So at most one ``OutOfTime`` is ever raised (inside ``fn`` or as ``run``
    starts its teardown, where it is caught), and a late handler neither raises outside ``run``
    nor re-arms a timer after it was disarmed (whose signal, its handler restored to the
    default, would end the process)."""
    state: dict[str, Any] = {"live": True, "cpu": time.process_time(), "fired": None,
                             "end": time.monotonic() + (EXTEND_FACTOR - 1.0) * wall_s}

    def out_of(kind: str) -> None:
        state["live"] = False
        raise OutOfTime(kind)

    def on_prof(signum: int, frame: Any) -> None:
        if state["live"]:
            out_of("cpu time")

    def on_alarm(signum: int, frame: Any) -> None:
        if not state["live"]:
            return
        now, left = time.process_time(), state["end"] - time.monotonic()
        if now - state["cpu"] >= PROGRESS_TICK_S and left > 0:
            state["cpu"] = now
            if state["fired"] is None:
                state["fired"] = time.monotonic()   # the armed backstop: extensions start here
            signal.setitimer(signal.ITIMER_REAL, min(PROGRESS_WINDOW_S, left))
            return
        out_of("wall clock")
    return state, on_prof, on_alarm


def _disarm(state: dict[str, Any]) -> None:
    state["live"] = False
    signal.setitimer(signal.ITIMER_PROF, 0)
    signal.setitimer(signal.ITIMER_REAL, 0)


def run(fn: Callable[[], T], cpu_s: float, wall_s: float, stretch: float = 1.0) -> tuple[Optional[T], Usage]:
    """``fn()`` under the two limits (module doc); the wall clock armed is ``wall_s x stretch``
    (pass ``contention()`` so that a slice slowed by other jobs still ends by its CPU limit)."""
    use = Usage(cpu_limit=float(cpu_s), wall_limit=float(wall_s), stretch=float(stretch))
    wall_s = float(wall_s) * float(stretch)
    c0, w0 = time.process_time(), time.monotonic()
    if threading.current_thread() is not threading.main_thread():
        use.limited = False
        value = fn()
        use.cpu, use.wall = time.process_time() - c0, time.monotonic() - w0
        return value, use
    if cpu_s <= 0 or wall_s <= 0:
        use.ended_by = "cpu time" if cpu_s <= 0 else "wall clock"
        return None, use
    outer = signal.getitimer(signal.ITIMER_PROF)[0]   # an enclosing CPU limit (budget.run_limited's child)
    state, on_prof, on_alarm = _handlers(wall_s)
    old_prof = signal.signal(signal.SIGPROF, on_prof)
    old_alrm = signal.signal(signal.SIGALRM, on_alarm)
    value: Optional[T] = None
    try:
        signal.setitimer(signal.ITIMER_PROF, cpu_s)
        signal.setitimer(signal.ITIMER_REAL, wall_s)
        try:
            value = fn()
        finally:
            _disarm(state)
    except OutOfTime as exc:
        value, use.ended_by = None, exc.kind
    finally:
        _disarm(state)   # again: an OutOfTime raised as the first teardown began skipped it
        signal.signal(signal.SIGPROF, old_prof)
        signal.signal(signal.SIGALRM, old_alrm)
        use.cpu, use.wall = time.process_time() - c0, time.monotonic() - w0
        if state["fired"] is not None:
            use.extended = time.monotonic() - state["fired"]
        if outer > 0:   # re-arm the enclosing limit with what is left of it (at once if none)
            signal.setitimer(signal.ITIMER_PROF, max(outer - use.cpu, 1e-3))
    if use.ended_by is None and (use.cpu > cpu_s or use.wall > EXTEND_FACTOR * wall_s):   # the signal was lost
        value, use.ended_by = None, "cpu time" if use.cpu > cpu_s else "wall clock"
    return value, use
