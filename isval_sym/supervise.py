"""Supervisor between isval and a worker running user code: nothing the worker starts outlives it.

Run by path (stdlib only, so it starts in milliseconds)::

    python supervise.py PARENT_PID WORKDIR AS_BYTES FSIZE_BYTES -- WORKER_ARGV...

On Linux the supervisor makes itself a *child subreaper* (``PR_SET_CHILD_SUBREAPER``),
so every process the worker starts -- after ``fork``, ``setsid``, a double fork --
stays its descendant: orphans are re-parented to it, not to init.  It asks for
``SIGUSR1`` when isval dies (``PR_SET_PDEATHSIG``; strictly, when the isval thread
that started it exits), forks the worker with its
limits (``RLIMIT_AS`` = AS_BYTES, ``RLIMIT_FSIZE`` = FSIZE_BYTES, no core files,
``SIGKILL`` on the supervisor's death) and then waits.  When the worker ends, or
on ``SIGTERM``/``SIGINT``/``SIGHUP``/``SIGUSR1``, it kills the worker and *every* descendant
(found by parent chain in ``/proc``), reaps them, removes WORKDIR if isval itself
has died, and exits with the worker's status (the same signal, re-raised), so the
parent sees the worker's crash as its own.  The supervisor holds no end of the
protocol pipes: the parent reads EOF exactly when the worker and its descendants
are gone.  A limit of 0 means "no limit".  This is containment, not a sandbox:
code that kills the supervisor with ``SIGKILL`` gets its descendants re-parented
to init (isval's marker scan in ``isolate`` is the backstop).

The fork server (``forkserver``) runs the same :func:`supervise` in a forked child
instead of this file: PARENT is then the fork server (itself a subreaper, so what a
killed supervisor leaves is re-parented to it and killed), the worker is the forked
``isolate`` worker instead of an ``exec``, WORKDIR is left to the fork server, and the
worker's wait status is written to a status pipe, isval not being our parent.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import signal
import struct
import sys
import time
from typing import Callable, Optional

PR_SET_PDEATHSIG = 1
PR_SET_CHILD_SUBREAPER = 36
_DEATH_SIGNAL = signal.SIGUSR1   # from the kernel: the thread that started us has exited
_STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, _DEATH_SIGNAL)


class _Stop(Exception):
    pass


def _prctl(option: int, value: int) -> bool:
    """prctl(option, value) through libc; False where unavailable (not Linux)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(option, ctypes.c_ulong(value), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def proc_stat(pid: int) -> Optional[list[bytes]]:
    """The fields of /proc/PID/stat after ``pid (comm)`` (state, ppid, pgrp, session, ...)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    return stat[stat.rfind(b")") + 2:].split()


def _table() -> dict[int, int]:
    """pid -> ppid for every process visible in /proc."""
    out: dict[int, int] = {}
    try:
        names = os.listdir("/proc")
    except OSError:          # no /proc (not Linux): only the worker itself is known
        return out
    for name in names:
        fields = proc_stat(int(name)) if name.isdigit() else None
        if fields:
            out[int(name)] = int(fields[1])
    return out


def descendants(root: int) -> list[int]:
    """All processes whose parent chain reaches ``root`` (``root`` excluded)."""
    table = _table()
    kids: dict[int, list[int]] = {}
    for pid, ppid in table.items():
        kids.setdefault(ppid, []).append(pid)
    found, todo = [], list(kids.get(root, []))
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo.extend(kids.get(pid, []))
    return found


def _reap_all() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def kill_descendants(budget: float = 10.0) -> None:
    """SIGKILL every descendant, reap, repeat until none is left (or ``budget`` s passed)."""
    me = os.getpid()
    end = time.monotonic() + budget
    while time.monotonic() < end:
        pids = descendants(me)
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        _reap_all()
        if not pids:
            return
        time.sleep(0.005)


_stopping: list[int] = []


def _raise_stop(signum: int, frame: object) -> None:
    """The first stop signal interrupts the wait; later ones must not interrupt the cleanup."""
    if not _stopping:
        _stopping.append(signum)
        raise _Stop


def _exit_like(status: int) -> None:
    """Exit with the worker's wait status: the same code, or the same signal re-raised."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            import resource
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
            signal.signal(sig, signal.SIG_DFL)
            os.kill(os.getpid(), sig)
        except (OSError, ValueError, ImportError):
            pass
        os._exit(128 + sig)
    os._exit(os.WEXITSTATUS(status) if os.WIFEXITED(status) else 1)


def _child(start: Callable[[], None], as_bytes: int, fsize_bytes: int) -> None:
    """In the forked worker: limits, default signals, SIGKILL with the supervisor, ``start()``
    (which execs or runs the worker and never returns)."""
    try:
        import resource
        for sig in (*_STOP_SIGNALS, signal.SIGXFSZ, signal.SIGPIPE):
            signal.signal(sig, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
        _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        for lim, value in ((resource.RLIMIT_AS, as_bytes), (resource.RLIMIT_FSIZE, fsize_bytes)):
            if value > 0:
                _, hard = resource.getrlimit(lim)
                value = value if hard == resource.RLIM_INFINITY else min(value, hard)
                resource.setrlimit(lim, (value, value))
        start()
    except BaseException as e:  # noqa: BLE001 - nothing may escape a forked child
        try:
            os.write(2, f"isval supervisor: cannot start the worker: {e}\n".encode())
        finally:
            os._exit(127)
    os._exit(127)


def _report_status(fd: int, status: int) -> None:
    """Write the worker's wait status (``<i``) to ``fd`` (the fork server's status pipe)."""
    if fd >= 0:
        try:
            os.write(fd, struct.pack("<i", status))
        except OSError:
            pass


def supervise(parent: int, workdir: str, as_bytes: int, fsize_bytes: int,
              start: Callable[[], None], *, remove_workdir: bool = True, status_fd: int = -1) -> None:
    """Be the supervisor of the module doc (never returns): fork the worker, which runs
    ``start()`` under the limits; wait; kill every descendant; exit like the worker.
    ``parent``: the process whose death stops the run.  ``remove_workdir``: remove
    WORKDIR when ``parent`` has died (the fork server removes it itself).  ``status_fd``
    (>= 0): the worker's wait status is written there before exiting, for a parent that
    cannot wait for us (the fork server's client)."""
    for sig in _STOP_SIGNALS:
        signal.signal(sig, _raise_stop)
    _prctl(PR_SET_CHILD_SUBREAPER, 1)
    _prctl(PR_SET_PDEATHSIG, _DEATH_SIGNAL)
    status = 0
    worker = None
    try:
        if os.getppid() != parent:     # the parent died before the death signal was armed
            raise _Stop
        signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)   # no _Stop inside the fork
        worker = os.fork()
        if worker == 0:
            _child(start, as_bytes, fsize_bytes)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
        # The protocol pipes belong to the worker alone.
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, 0)
        os.dup2(null, 1)
        os.close(null)
        while True:
            pid, st = os.waitpid(-1, 0)
            if pid == worker:
                status = st
                break
    except _Stop:
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        if worker:
            try:
                os.kill(worker, signal.SIGKILL)
            except OSError:
                pass
        status = signal.SIGKILL          # as a wait status: killed by SIGKILL
    for sig in _STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    kill_descendants()
    if _stopping == [_DEATH_SIGNAL]:
        # The death signal comes when the parent's *thread* exits; the process may still be
        # ending (its other threads), and we are re-parented only once it has ended.
        end = time.monotonic() + 5.0
        while os.getppid() == parent and time.monotonic() < end:
            time.sleep(0.01)
    if remove_workdir and os.getppid() != parent:   # isval is gone: nobody else will clean up
        shutil.rmtree(workdir, ignore_errors=True)
    _report_status(status_fd, status)
    _exit_like(status)


def main(args: list[str]) -> int:
    parent, workdir, as_bytes, fsize_bytes = int(args[0]), args[1], int(args[2]), int(args[3])
    argv = args[args.index("--") + 1:]
    supervise(parent, workdir, as_bytes, fsize_bytes, lambda: os.execv(argv[0], argv))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
