"""Hard limits for computations that may never return (sympy).

``run_limited(fn, *args, timeout=t, cpu_limit=c)`` evaluates ``fn(*args)`` in a forked
child process.  The child is ended by the kernel after ``c`` seconds of its own CPU time
(``ITIMER_PROF`` with SIGPROF's default action, which terminates it; RLIMIT_CPU one whole
second later as a second net), and the parent waits at most ``t`` seconds of wall clock
before killing it with SIGKILL.  The wall clock only catches a child that stops using
CPU: a child given a CPU limit that is still using CPU when ``t`` runs out (another job
took its core) is given more wall clock, in windows of ``deadline.PROGRESS_WINDOW_S``,
while each window shows CPU progress (or the child is runnable, waiting for a core), up to
``deadline.EXTEND_FACTOR x t`` in all (at least ``t + START_S``).  So the call returns within
``max(deadline.EXTEND_FACTOR x t, t + START_S)`` (``t`` for a child that stalls, or without
a CPU limit) plus a few tens of milliseconds whatever the child is doing (C loops included),
and the limit that ends a busy child is its CPU limit, not the machine's load.
A child that finishes past its CPU limit before the kernel's signal arrives reports the
limit too (``("cpu", None)``), so a result counts only if it took at most its CPU seconds.

``Budget`` is a total allowance of CPU seconds (this process's and its reaped children's,
user + system) from which each strategy takes a slice.  CPU time barely depends on how
busy the machine is, so a search given a budget tries the same strategies idle and under
load.  A child that stalls is ended by its own wall backstop (``cpu_backstop``, stretched
by the machine's contention) and is charged its whole slice, so stalls spend the budget
too; the wall clock passing while children compute (the machine got busier) never does.
The budget's own wall clock is only the outer net, ``EXTEND_FACTOR`` times the stretched
backstop of its total.  The deterministic limits (expression size) live with the strategies.
"""
from __future__ import annotations

import math
import multiprocessing as mp
import os
import resource
import signal
import time
from typing import Any, Callable, Optional

from . import deadline

_CTX = mp.get_context("fork")
_REAP_S = 0.1


def _child(conn: Any, fn: Callable[..., Any], args: tuple[Any, ...], cpu_limit: Optional[float] = None) -> None:
    """Child body: send ("ok", value) or ("error", "ExcType: msg") down ``conn``.  With
    ``cpu_limit``, the kernel ends the child after that many CPU seconds: ``ITIMER_PROF``
    delivers SIGPROF, whose default action terminates the process (no handler to be delayed
    by a C loop); RLIMIT_CPU (whole seconds: SIGXCPU, then SIGKILL a second later) catches a
    library that rearms the timer.  No core file either way."""
    if cpu_limit is not None:
        soft = max(1, math.ceil(cpu_limit)) + 1
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
        signal.signal(signal.SIGPROF, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_PROF, max(float(cpu_limit), 1e-3))
    try:
        msg: tuple[str, Any] = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - everything is reported to the parent
        msg = ("error", f"{type(exc).__name__}: {exc}")
    if cpu_limit is not None and _own_cpu() > cpu_limit:
        # finished past its limit before the signal arrived (it comes at a timer tick, later
        # on a busy machine): the same outcome as the signal, so whether a result counts
        # depends on the CPU it took, not on when the kernel delivered SIGPROF
        msg = ("cpu", None)
    try:
        conn.send(msg)
    except Exception as exc:  # unpicklable value
        conn.send(("error", f"{type(exc).__name__}: result not picklable: {exc}"))
    finally:
        conn.close()


def _own_cpu() -> float:
    """CPU seconds (user + system) this process has used (a forked child counts from 0)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    return me.ru_utime + me.ru_stime


def _reap(proc: Any) -> None:
    """Make sure ``proc`` is dead and reaped."""
    proc.join(_REAP_S)
    if proc.is_alive():
        proc.kill()
        proc.join()


_CPU_SIGNALS = (-signal.SIGPROF, -signal.SIGXCPU, -signal.SIGKILL)

_TICK = float(os.sysconf("SC_CLK_TCK")) if hasattr(os, "sysconf") else 100.0


def _proc_stat(pid: int) -> tuple[Optional[float], str]:
    """(CPU seconds (user + system) process ``pid`` has used, its scheduler state) from
    ``/proc/PID/stat`` (fields 14, 15 and 3), or (None, "") where that is not readable (not
    Linux, or the process is gone)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / _TICK, fields[0]
    except (OSError, IndexError, ValueError):
        return None, ""


START_S = 0.5
"""A child with a CPU limit that still computes at its wall backstop gets at least this much
more wall clock (``_wait``): a fork of a large process on a busy machine can take longer than
the backstop of a small CPU limit (3 x 5 ms) before it runs at all."""


def _wait(recv: Any, proc: Any, timeout: float, extend: bool) -> bool:
    """Wait for a message on ``recv``: ``timeout`` seconds, then (``extend``) window by window
    while the child computes, up to ``deadline.EXTEND_FACTOR x timeout`` in all (at least
    ``timeout + START_S``).  A child
    computes when its CPU time grew by at least one clock tick of ``/proc/PID/stat`` in the
    window, or it is runnable (state R: it wants a core other jobs hold; a child with a
    CPU limit under one tick shows no tick of progress).  True when a message (or EOF) arrived."""
    if recv.poll(timeout):
        return True
    if not extend:
        return False
    end = time.monotonic() + max((deadline.EXTEND_FACTOR - 1.0) * timeout, START_S)
    last, _ = _proc_stat(proc.pid)
    while last is not None and time.monotonic() < end:
        if recv.poll(min(deadline.PROGRESS_WINDOW_S, max(0.0, end - time.monotonic()))):
            return True
        now, state = _proc_stat(proc.pid)
        if now is None or (now - last < deadline.PROGRESS_TICK_S / 2 and state != "R"):   # stalled
            return False
        last = now
    return False


def _children_cpu() -> float:
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return kids.ru_utime + kids.ru_stime


_UNMEASURED = [0.0]
"""CPU seconds that children ended by a limit were granted but rusage did not show:
``cpu_seconds`` counts a child ended by its CPU limit (the kernel's timer and its rusage
accounting differ by a few per cent) or by its wall clock (it stopped using CPU) as having
used its whole CPU limit.  So slices never add up to more than a budget, and a child that
stalls spends its slice of the budget as surely as one that computes."""


def run_limited(fn: Callable[..., Any], *args: Any, timeout: float,
                cpu_limit: Optional[float] = None) -> tuple[str, Any]:
    """Run ``fn(*args)`` in a forked child with a hard limit of ``timeout`` seconds of wall
    clock and, given ``cpu_limit``, that many seconds of its own CPU time; a child with a CPU
    limit still using CPU at ``timeout`` gets up to ``deadline.EXTEND_FACTOR x timeout`` (``_wait``).

    Returns ``("ok", value)``, ``("timeout", None)`` or ``("error", "ExcType: msg")``, and
    ``("cpu", None)`` when a child given ``cpu_limit`` CPU seconds was ended by that limit.
    ``value`` must be picklable.  The child is reaped before this returns.
    """
    if timeout <= 0:
        return ("timeout", None)
    c0 = _children_cpu()
    recv, send = _CTX.Pipe(duplex=False)
    proc = _CTX.Process(target=_child, args=(send, fn, args, cpu_limit), daemon=True)
    proc.start()
    send.close()
    out: tuple[str, Any] = ("timeout", None)
    try:
        if _wait(recv, proc, timeout, extend=cpu_limit is not None):
            try:
                out = recv.recv()
            except (EOFError, OSError):
                proc.join(_REAP_S)
                if cpu_limit is not None and proc.exitcode in _CPU_SIGNALS:
                    out = ("cpu", None)
                else:
                    out = ("error", f"ChildDied: exit code {proc.exitcode}")
        return out
    finally:
        recv.close()
        if proc.is_alive():
            proc.kill()
        _reap(proc)
        if out[0] in ("cpu", "timeout") and cpu_limit is not None:
            _UNMEASURED[0] += max(0.0, float(cpu_limit) - (_children_cpu() - c0))


def cpu_backstop(cpu_s: float, wall_factor: float) -> float:
    """The wall-clock backstop of a child given ``cpu_s`` CPU seconds (``run_limited``'s
    ``cpu_limit``): ``wall_factor x cpu_s x deadline.contention()``, so other jobs slowing the
    child never end it (its CPU limit does); only a child that stops using CPU is caught."""
    return wall_factor * cpu_s * deadline.contention()


def cpu_seconds() -> float:
    """CPU seconds (user + system) used so far by this process and its reaped children, a
    child ended by its CPU limit counted as having used all of it (``_UNMEASURED``)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    return me.ru_utime + me.ru_stime + _children_cpu() + _UNMEASURED[0]


WALL_FACTOR = 3.0
"""Every CPU limit's wall-clock backstop is this many times its CPU seconds, times the
machine's contention (``cpu_backstop``): a search budget and each strategy's child, a numeric
slice (``prove``), a loading child (``loading``), a replay child (``certificate``)."""


class Budget:
    """A total of ``total`` CPU seconds, counted from construction: what this process and
    the children it has reaped since (each strategy's killed child) used, user + system,
    a child ended by a limit counted as having used its whole slice (``_UNMEASURED``).

    Every child of a strategy is reaped before ``run_limited`` returns, so after each
    strategy ``elapsed`` includes all it used, and a slice handed out never exceeds what is
    left.  Each child's wall clock is ``cpu_backstop`` of its slice (stretched while it keeps
    computing, ``run_limited``); a child that stalls is ended there and spends its slice, so
    the budget's wall clock is bounded by ``WALL_FACTOR x total x contention`` (plus the
    extensions of children that compute).  ``wall_total``, ``deadline.EXTEND_FACTOR`` times
    that (contention measured at construction), is the outer net for everything else: past
    it, nothing more is handed out.  ``scale`` multiplies every per-strategy cap asked of
    :meth:`slice` (a larger total budget gives each strategy proportionally more time, not
    just more strategies).
    """

    def __init__(self, total: float = 8.0, scale: float = 1.0) -> None:
        self.total = float(total)
        self.scale = float(scale)
        self._c0 = cpu_seconds()
        self._w0 = time.monotonic()
        self.wall_total = deadline.EXTEND_FACTOR * cpu_backstop(self.total, WALL_FACTOR)

    def elapsed(self) -> float:
        """CPU seconds used since construction (this process and its reaped children)."""
        return cpu_seconds() - self._c0

    def wall_left(self) -> float:
        """Seconds of the outer wall-clock net (``wall_total``) left (never negative)."""
        return max(0.0, self.wall_total - (time.monotonic() - self._w0))

    def remaining(self) -> float:
        """CPU seconds left (never negative); 0 once the outer wall-clock net is spent."""
        if self.wall_left() <= 0.0:
            return 0.0
        return max(0.0, self.total - self.elapsed())

    def slice(self, max_s: float) -> float:
        """A per-strategy CPU limit: ``min(scale * max_s, remaining())``."""
        return max(0.0, min(self.scale * float(max_s), self.remaining()))

    def backstop(self, cpu_s: float) -> float:
        """The wall clock armed for a child given ``cpu_s`` CPU seconds of this budget:
        ``cpu_backstop(cpu_s, WALL_FACTOR)``, at most what is left of the outer net."""
        return min(cpu_backstop(cpu_s, WALL_FACTOR), self.wall_left())

    def expired(self) -> bool:
        return self.remaining() <= 0.0
