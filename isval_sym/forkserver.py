"""A fork server ("zygote"): isolated workers made by ``fork`` of one clean process.

Starting a worker is an interpreter start and ``import numpy`` (~0.2 CPU s); a batch of
50 implementations pays it 50 times.  The fork server is one process started once
(``python isolate.py zygote FD``: numpy, ctypes and the worker code imported, nothing of
the user's), which on request forks a *supervisor* (``supervise.supervise``), which
forks the *worker* under the limits; so a worker costs two forks.  The worker is the
same code as ``python isolate.py worker`` and talks to isval over pipes isval made:

    isval --(AF_UNIX SOCK_SEQPACKET: JSON request + 4 fds)--> fork server
    fork server --fork--> supervisor (setsid, subreaper) --fork--> worker (limits, user code)

The request carries the worker's environment, cwd, memory and output limits and work
directory; the fds are the worker's stdin, stdout (the protocol pipes), stderr (a
file) and a *status pipe*: the supervisor writes the worker's wait status there
(``<i``) once the worker and all its descendants are gone, since isval is not the
supervisor's parent and cannot ``waitpid`` it (:class:`ForkedProcess` reads it, with
the interface of ``subprocess.Popen`` that ``isolate.Isolated`` uses).  A supervisor
killed before writing reads as killed by SIGKILL.

Soundness of forking: the server is single-threaded when it forks (numpy's BLAS is
started with one thread; the thread count is checked before every fork, else the
request is refused and isval starts the worker the usual way); it never loads user
code (only the forked worker does); a worker's crash is its supervisor's business,
never the server's.  The server is a child subreaper too: what a worker started and
a killed supervisor left behind is re-parented to it and killed.  It stops on
isval's ``exit`` or when its socket reaches EOF (isval died: then it also stops the
live supervisors and removes their work directories).  Differences from a started
worker, none of which a verdict may depend on: the interpreter (sys.path, hash seed)
was set up at the server's start; numpy's global random state is reseeded per worker.
"""
from __future__ import annotations

import json
import os
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from typing import Any, Callable, Optional

try:
    from .supervise import PR_SET_CHILD_SUBREAPER, _prctl, descendants
except ImportError:            # in the fork server, loaded by path beside supervise.py
    from _isval_supervise import PR_SET_CHILD_SUBREAPER, _prctl, descendants  # type: ignore

_STATUS = struct.Struct("<i")
_MAX_MSG = 1 << 20
STATUS_FD = 3                 # in the supervisor: the status pipe


class ForkServerError(Exception):
    """The fork server is not usable (did not start, refused, or died): start workers directly."""


# ----------------------------------------------------------------------------- client side

def _exited(pid: int) -> bool:
    """True when ``pid`` is gone or a zombie (``/proc/PID/stat``; True where /proc is absent)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state in (b"Z", b"X")


class ForkedProcess:
    """A forked supervisor as isval sees it: ``stdin``/``stdout`` (the worker's protocol
    pipes), ``pid`` (the supervisor, a session leader), ``poll``/``wait``/``send_signal``/
    ``kill`` as ``subprocess.Popen``; ``returncode`` is the worker's (-N: signal N)."""

    def __init__(self, pid: int, stdin: Any, stdout: Any, status_fd: int) -> None:
        self.pid, self.stdin, self.stdout = pid, stdin, stdout
        self._status_fd = status_fd
        self.returncode: Optional[int] = None

    def _take(self, timeout: Optional[float]) -> Optional[int]:
        if self.returncode is not None:
            return self.returncode
        ready, _, _ = select.select([self._status_fd], [], [], timeout)
        if not ready:
            return None
        data = b""
        while len(data) < _STATUS.size:
            chunk = os.read(self._status_fd, _STATUS.size - len(data))
            if not chunk:
                break
            data += chunk
        # As Popen.wait: return once the supervisor has exited (it writes, then exits; EOF
        # comes when its files are released, its memory already gone), not while it exits.
        end = time.monotonic() + 10.0
        while len(data) == _STATUS.size and time.monotonic() < end:
            ready, _, _ = select.select([self._status_fd], [], [], max(0.0, end - time.monotonic()))
            if ready and not os.read(self._status_fd, 64):
                break
        # EOF comes when the exiting supervisor releases its files, a moment before it becomes
        # a zombie: wait for that too, so that once wait() returns nothing of the run is running
        while not _exited(self.pid) and time.monotonic() < end:
            time.sleep(0.001)
        os.close(self._status_fd)
        if len(data) == _STATUS.size:
            (st,) = _STATUS.unpack(data)
            self.returncode = -os.WTERMSIG(st) if os.WIFSIGNALED(st) else \
                (os.WEXITSTATUS(st) if os.WIFEXITED(st) else 1)
        else:                                   # the supervisor was killed before reporting
            self.returncode = -signal.SIGKILL
        return self.returncode

    def poll(self) -> Optional[int]:
        return self._take(0)

    def wait(self, timeout: Optional[float] = None) -> int:
        rc = self._take(timeout)
        if rc is None:
            raise subprocess.TimeoutExpired(f"isval worker {self.pid}", timeout or 0)
        return rc

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:          # not reported yet: the supervisor is alive (not reaped)
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class ForkServer:
    """Client of one fork server process, shared by the threads of one isval process.

    ``argv``: the server's command line (the socket's fd number is appended); ``env``
    its environment; ``stderr``: a file for its own output.  Not waited for here: the
    first :meth:`spawn` waits for its hello (``timeout`` s at most)."""

    def __init__(self, argv: list[str], env: dict[str, str], stderr: str, timeout: float) -> None:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._stderr = stderr
        self._timeout = timeout
        try:
            with open(stderr, "wb") as err:
                self.proc = subprocess.Popen(argv + [str(theirs.fileno())], pass_fds=[theirs.fileno()],
                                             stdin=subprocess.DEVNULL, stdout=err, stderr=err,
                                             env=env, start_new_session=True)
        finally:
            theirs.close()
        self._sock = ours
        self._owner = os.getpid()       # a forked copy of this process must not stop the server
        self._lock = threading.Lock()
        self._ready = False
        self.broken: Optional[str] = None
        self.spawned = 0

    def _recv(self) -> dict[str, Any]:
        ready, _, _ = select.select([self._sock], [], [], self._timeout)
        if not ready:
            raise ForkServerError(f"the fork server did not answer within {self._timeout:g} s")
        msg = self._sock.recv(_MAX_MSG)
        if not msg:
            raise ForkServerError(f"the fork server exited{_tail(self._stderr)}")
        return json.loads(msg)

    def spawn(self, request: dict[str, Any], fds: list[int]) -> int:
        """Fork a supervised worker with ``fds`` (stdin, stdout, stderr, status pipe) and
        ``request`` (env, cwd, as_bytes, fsize_bytes, workdir); the supervisor's pid.
        ForkServerError when the server is not usable (then it stays unused)."""
        with self._lock:
            if self.broken:
                raise ForkServerError(self.broken)
            if os.getpid() != self._owner:
                raise ForkServerError("the fork server belongs to the process that started it")
            try:
                if not self._ready:
                    hello = self._recv()
                    if not hello.get("ok"):
                        raise ForkServerError(hello.get("message", "the fork server refused to start"))
                    self._ready = True
                socket.send_fds(self._sock, [json.dumps(dict(request, op="spawn")).encode()], fds)
                reply = self._recv()
            except (OSError, ValueError, ForkServerError) as e:
                self.broken = str(e) if isinstance(e, ForkServerError) else f"fork server: {e}"
                raise ForkServerError(self.broken) from None
            if not reply.get("ok"):
                self.broken = reply.get("message", "the fork server refused")
                raise ForkServerError(self.broken)
            self.spawned += 1
            return int(reply["pid"])

    def close(self, timeout: float = 15.0) -> None:
        """Stop the server (it stops any supervisor still running) and wait for it.  Only in
        the process that started it (a fork of that process, e.g. a budgeted child, must not)."""
        if os.getpid() != self._owner:
            return
        with self._lock:
            try:
                self._sock.send(json.dumps({"op": "exit"}).encode())
            except OSError:
                pass
            self._sock.close()
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except OSError:
                    pass
                self.proc.wait()


def _tail(path: str, n: int = 600) -> str:
    try:
        with open(path, "rb") as f:
            text = " ".join(f.read()[-n:].decode(errors="replace").split())
    except OSError:
        return ""
    return f": {text}" if text else ""


# ----------------------------------------------------------------------------- server side

def _threads() -> int:
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 1 if threading.active_count() == 1 else 2


def _children(me: int) -> list[int]:
    """Direct children of ``me``, a single-threaded process (from /proc)."""
    try:
        with open(f"/proc/{me}/task/{me}/children") as f:
            return [int(v) for v in f.read().split()]
    except OSError:           # no CONFIG_PROC_CHILDREN: scan every process
        pass
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat", "rb") as f:
                    stat = f.read()
            except OSError:
                continue
            if int(stat[stat.rfind(b")") + 2:].split()[1]) == me:
                out.append(int(name))
    return out


def _reap(live: dict[int, str]) -> bool:
    """Reap every ended child; True if a supervisor was among them (orphans may follow)."""
    ended = False
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return ended
        if pid == 0:
            return ended
        if live.pop(pid, None) is not None:
            ended = True


def _kill_orphans(live: dict[int, str], budget: float = 10.0) -> None:
    """SIGKILL what was re-parented to us (children that are not live supervisors) and
    their descendants, until none is left (or ``budget`` s passed)."""
    me = os.getpid()
    end = time.monotonic() + budget
    while time.monotonic() < end:
        orphans = [p for p in _children(me) if p not in live]
        pids = [q for p in orphans for q in (p, *descendants(p))]
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        _reap(live)
        if not orphans:
            return
        time.sleep(0.005)


def _close_from(low: int) -> None:
    """Close every fd >= ``low`` (listed in /proc/self/fd; else up to 4096)."""
    try:
        fds = [int(n) for n in os.listdir("/proc/self/fd")]
    except OSError:
        fds = list(range(low, 4096))
    for fd in fds:
        if fd >= low:
            try:
                os.close(fd)
            except OSError:
                pass


def _fork(sock: socket.socket, req: dict[str, Any], fds: list[int],
          child: Callable[[dict[str, Any]], None]) -> int:
    """Fork a child that gets ``fds`` as 0, 1, 2, STATUS_FD (nothing else), ``req``'s env and
    cwd, its own session, and runs ``child(req)`` (never returning here)."""
    if len(fds) != 4:
        raise ValueError(f"expected 4 file descriptors, got {len(fds)}")
    n = _threads()
    if n != 1:
        raise RuntimeError(f"the fork server has {n} threads; it forks only single-threaded")
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    try:
        sock.detach()                       # closed below with the rest; no object may close it later
        high = [os.dup(f) for f in fds]
        for target, f in enumerate(high):
            os.dup2(f, target)
        _close_from(STATUS_FD + 1)
        os.setsid()
        os.environ.clear()
        os.environ.update(req["env"])
        os.chdir(req["cwd"])
        child(req)
    except BaseException as e:  # noqa: BLE001 - nothing may return into the server
        try:
            os.write(2, f"isval fork server: cannot start the worker: {e}\n".encode())
        except OSError:
            pass
    finally:
        os._exit(127)
    return 0


def serve(fd: int, child: Callable[[dict[str, Any]], None], own_dir: Optional[str] = None,
          poll: float = 0.5) -> int:
    """The fork server's loop on the socket ``fd`` (module doc): hello, then one forked
    supervisor per ``spawn`` request (``child(req)`` runs in it, ``req["parent"]`` being
    this process), until ``exit`` or EOF.  ``own_dir``: the server's own work directory,
    removed with the workers' at EOF."""
    sock = socket.socket(fileno=fd)
    me = os.getpid()
    _prctl(PR_SET_CHILD_SUBREAPER, 1)
    live: dict[int, str] = {}             # supervisor pid -> its work directory
    n = _threads()
    sock.send(json.dumps({"ok": n == 1, "pid": me,
                          "message": f"the fork server has {n} threads after start-up"}).encode())
    if n != 1:
        return 1
    orderly = False
    while True:
        if _reap(live):
            _kill_orphans(live)
        ready, _, _ = select.select([sock], [], [], poll)
        if not ready:
            continue
        try:
            msg, fds, _, _ = socket.recv_fds(sock, _MAX_MSG, 8)
        except OSError:
            break
        if not msg:
            break                             # EOF: isval is gone
        try:
            req = json.loads(msg)
            if req.get("op") == "exit":
                orderly = True
                break
            pid = _fork(sock, dict(req, parent=me), fds, child)
            live[pid] = str(req["workdir"])
            reply: dict[str, Any] = {"ok": True, "pid": pid}
        except Exception as e:  # noqa: BLE001 - a bad request is refused, the server goes on
            reply = {"ok": False, "message": f"fork server: {type(e).__name__}: {e}"}
        finally:
            for f in fds:
                os.close(f)
        try:
            sock.send(json.dumps(reply).encode())
        except OSError:
            break                             # isval is gone

    # At EOF isval is gone: the work directories it cannot remove any more go too.
    _stop(live, remove=[] if orderly else [*live.values(), *([own_dir] if own_dir else [])])
    return 0


def _stop(live: dict[int, str], remove: list[str], budget: float = 10.0) -> None:
    """Stop every live supervisor (SIGTERM: it kills its worker tree), then orphans; then
    remove the directories ``remove``."""
    for pid in list(live):
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass
    end = time.monotonic() + budget
    while live and time.monotonic() < end:
        _reap(live)
        time.sleep(0.01)
    for pid in list(live):
        try:
            os.killpg(pid, signal.SIGKILL)
        except OSError:
            pass
    live.clear()                          # what is left is killed as an orphan
    _kill_orphans(live)
    for d in remove:
        shutil.rmtree(d, ignore_errors=True)
