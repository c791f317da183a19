"""Hard wall-clock limits for computations that may never return (sympy).

``run_limited(fn, *args, timeout=t)`` evaluates ``fn(*args)`` in a forked child
process and waits at most ``t`` seconds; a child still running then is killed
with SIGKILL and reaped, so the call returns within ``t`` plus a few tens of
milliseconds whatever the child is doing (C loops included).  ``Budget`` is a
total allowance of seconds from which each strategy takes a slice.  These are the
outer safety net; the deterministic limits (expression size) live with the strategies.
"""
from __future__ import annotations

import math
import multiprocessing as mp
import resource
import signal
import time
from typing import Any, Callable, Optional

_CTX = mp.get_context("fork")
_REAP_S = 0.1


def _child(conn: Any, fn: Callable[..., Any], args: tuple[Any, ...], cpu_limit: Optional[float] = None) -> None:
    """Child body: send ("ok", value) or ("error", "ExcType: msg") down ``conn``.  With
    ``cpu_limit``, the kernel ends the child after that many CPU seconds (RLIMIT_CPU, rounded
    up to whole seconds: SIGXCPU, then SIGKILL one second later), with no core file."""
    if cpu_limit is not None:
        soft = max(1, math.ceil(cpu_limit))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
    try:
        msg: tuple[str, Any] = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - everything is reported to the parent
        msg = ("error", f"{type(exc).__name__}: {exc}")
    try:
        conn.send(msg)
    except Exception as exc:  # unpicklable value
        conn.send(("error", f"{type(exc).__name__}: result not picklable: {exc}"))
    finally:
        conn.close()


def _reap(proc: Any) -> None:
    """Make sure ``proc`` is dead and reaped."""
    proc.join(_REAP_S)
    if proc.is_alive():
        proc.kill()
        proc.join()


_CPU_SIGNALS = (-signal.SIGXCPU, -signal.SIGKILL)


def run_limited(fn: Callable[..., Any], *args: Any, timeout: float,
                cpu_limit: Optional[float] = None) -> tuple[str, Any]:
    """Run ``fn(*args)`` in a forked child with a hard limit of ``timeout`` seconds.

    Returns ``("ok", value)``, ``("timeout", None)`` or ``("error", "ExcType: msg")``, and
    ``("cpu", None)`` when a child given ``cpu_limit`` CPU seconds was ended by that limit.
    ``value`` must be picklable.
    """
    if timeout <= 0:
        return ("timeout", None)
    recv, send = _CTX.Pipe(duplex=False)
    proc = _CTX.Process(target=_child, args=(send, fn, args, cpu_limit), daemon=True)
    proc.start()
    send.close()
    try:
        if recv.poll(timeout):
            try:
                return recv.recv()
            except (EOFError, OSError):
                proc.join(_REAP_S)
                if cpu_limit is not None and proc.exitcode in _CPU_SIGNALS:
                    return ("cpu", None)
                return ("error", f"ChildDied: exit code {proc.exitcode}")
        return ("timeout", None)
    finally:
        recv.close()
        if proc.is_alive():
            proc.kill()
        _reap(proc)


def cpu_backstop(cpu_s: float, wall_factor: float) -> float:
    """The wall-clock backstop of a child given ``cpu_s`` CPU seconds (``run_limited``'s
    ``cpu_limit``): ``wall_factor x cpu_s x deadline.contention()``, so other jobs slowing the
    child never end it (its CPU limit does); only a child that stops using CPU is caught."""
    from .deadline import contention
    return wall_factor * cpu_s * contention()


class Budget:
    """A total of ``total`` seconds of wall clock, counted from construction.

    ``scale`` multiplies every per-strategy cap asked of :meth:`slice` (a larger total
    budget gives each strategy proportionally more time, not just more strategies).
    """

    def __init__(self, total: float = 8.0, scale: float = 1.0) -> None:
        self.total = float(total)
        self.scale = float(scale)
        self._t0 = time.monotonic()

    def elapsed(self) -> float:
        return time.monotonic() - self._t0

    def remaining(self) -> float:
        """Seconds left (never negative)."""
        return max(0.0, self.total - self.elapsed())

    def slice(self, max_s: float) -> float:
        """A per-strategy limit: ``min(scale * max_s, remaining())``."""
        return max(0.0, min(self.scale * float(max_s), self.remaining()))

    def expired(self) -> bool:
        return self.remaining() <= 0.0
