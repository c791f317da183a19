"""Hostile Python implementations of cosine_hemisphere, for tests/test_isolation.py.

Each ``<mode>_sample`` is the correct vectorised sampler plus one way of escaping
isolation; the bad behaviour happens in batches holding a point with u[0] > 0.99.
Every process started here appends "pid pgid sid" to ``$ISVAL_HOSTILE_PIDS``.
Safety: the memory bomb and the flood give up (returning NaN) after 3 GiB.
"""
import os
import signal
import sys
import time

import numpy as np

_started = []


def _record():
    path = os.environ.get("ISVAL_HOSTILE_PIDS")
    if path:
        with open(path, "a") as f:
            f.write(f"{os.getpid()} {os.getpgid(0)} {os.getsid(0)}\n")


def _spawn(body):
    """Fork; the child runs body(fd) and writes a byte to fd once it has recorded itself;
    return after that byte, so the test knows every pid before anything crashes."""
    r, w = os.pipe()
    if os.fork() == 0:
        try:
            os.close(r)
            body(w)
        finally:
            os._exit(0)
    os.close(w)
    os.read(r, 1)
    os.close(r)


def _linger(ready):
    _record()
    os.write(ready, b"x")
    while True:
        time.sleep(1000)


def _escape(ready):
    """The middle of a double fork: a new session, with a grandchild lingering in it."""
    os.setsid()
    _spawn(_linger)
    _record()
    os.write(ready, b"x")


def _correct(u):
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - u[:, 0]))])


def _fork_lingering():
    if not _started:
        _started.append(1)
        _record()
        _spawn(_linger)


def _fork_escaping():
    if not _started:
        _started.append(1)
        _record()
        _spawn(_escape)


def _hit(u):
    return bool(np.any(u[:, 0] > 0.99))


def hostile_pdf(x, params):
    return np.where(x[:, 2] > 0, x[:, 2] / np.pi, 0.0)


def fork_sample(u, params):
    _fork_lingering()
    return _correct(u)


def setsid_sample(u, params):
    _fork_escaping()
    return _correct(u)


def forkcrash_sample(u, params):
    _fork_lingering()
    if _hit(u):
        os.kill(os.getpid(), signal.SIGSEGV)
    return _correct(u)


def setsidcrash_sample(u, params):
    _fork_escaping()
    if _hit(u):
        os.kill(os.getpid(), signal.SIGSEGV)
    return _correct(u)


def bomb_sample(u, params):
    """20 GiB of ones in 64 MiB arrays (numpy writes them, so they are resident)."""
    if _hit(u):
        _record()
        hoard = []
        for _ in range(20 * 16):
            if len(hoard) >= 3 * 16:
                return np.full((len(u), 3), np.nan)   # safety: limit not enforced
            hoard.append(np.ones(8 << 20))
    return _correct(u)


def flood_sample(u, params):
    if _hit(u):
        _record()
        block = "x" * (1 << 20)
        for i in range(3 * 1024):   # safety: 3 GiB at most
            (sys.stderr if i & 1 else sys.stdout).write(block)
        return np.full((len(u), 3), np.nan)
    return _correct(u)


def limits_sample(u, params):
    """Correct; records the worker's address-space limit once."""
    if not _started:
        _started.append(1)
        import resource
        path = os.environ.get("ISVAL_HOSTILE_PIDS")
        if path:
            with open(path + ".limits", "w") as f:
                f.write(f"{resource.getrlimit(resource.RLIMIT_AS)[0]}\n")
    return _correct(u)


def hang_sample(u, params):
    _fork_escaping()
    while True:
        time.sleep(1000)
