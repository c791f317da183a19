"""Run a user's sampler (C or Python) in a child process, so it cannot crash or hang us.

C: the user's file is compiled (``$CC``, default ``cc``) together with a generated
batch driver (``templates/batch_driver.c.j2``) into a shared library in a
temporary directory; a worker child loads it with ctypes.  Python: the worker
child imports the user's file or module.  Either way the parent talks to the
child over pipes with a length-prefixed protocol carrying raw numpy bytes, one
round-trip per *batch* of points:

    message = u64 header length | JSON header | raw array bytes (header["arrays"])

A signal in the child (SIGSEGV, SIGABRT, ...) becomes :class:`UserCodeError`
``kind="crash"``; a call that exceeds the time limit kills the child
(``kind="timeout"``); a Python exception is ``kind="exception"`` with its one-line
message; wrong output shapes are ``kind="bad_output"``.  For C the driver stores
the index of the point being evaluated in a shared mapping before every call, so
a crash or hang is located to the point (u and params) that caused it.  A role
that failed is *poisoned*: later calls fail at once with the same error instead
of crashing (or hanging) again.  Bad input (compile error, missing symbol, module
not importable) is :class:`ImplLoadError`.

This file doubles as the worker: ``python isolate.py worker`` (run by path, so the
child imports only numpy and the user's code); its first message is the
configuration (``op: load``), so the child starts while the parent compiles.

Containment (Linux).  The worker runs under ``supervise.py``, a child subreaper
that kills every process the worker started (fork, setsid, double fork) when the
worker ends, and exits with the worker's status; so a fork followed by a crash is
a crash, and nothing survives a run.  The worker has an address-space limit
(``RLIMIT_AS``, ``memory_limit`` MiB, default :data:`MEMORY_LIMIT_MB`) and its
stdout/stderr go to a file capped by ``RLIMIT_FSIZE`` (:data:`OUTPUT_LIMIT_MB`):
writing past it kills the worker with SIGXFSZ, reported as a crash whose message
says the output was truncated.  Every process of the run carries a marker in its
environment; ``close()`` kills any marked process left (e.g. after the supervisor
itself was killed).  If isval dies (any signal, SIGKILL included), the supervisor
gets a death signal (``PR_SET_PDEATHSIG``), kills the worker tree and removes the
temporary directory; temporary directories of dead runs are also swept by the
next run.  This is containment of the user's own code, not a security sandbox.

Fork server.  Within :func:`forking` (batch mode) workers are not started but forked,
under the same supervisor and limits, from one fork server (``python isolate.py
zygote``, ``forkserver``: this file with numpy, ctypes and mmap imported, never the
user's code), so a worker costs two forks instead of an interpreter start and a numpy
import.  Reports are the same; a fork server that is not usable is not used.  In
every worker numpy's BLAS is single-threaded (:data:`WORKER_THREADS`).
"""
from __future__ import annotations

import json
import os
import re
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import contextlib
import time
import uuid
from pathlib import Path
from typing import Any, Iterator, Optional, Sequence

import numpy as np

_HDR = struct.Struct("<Q")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TEMPLATES = Path(__file__).resolve().parent / "templates"
_SUPERVISOR = Path(__file__).resolve().parent / "supervise.py"
_MARKER = "ISVAL_WORKER_RUN"
MEMORY_LIMIT_MB = 4096   # worker address space; numpy + the worker need about 200 MiB
OUTPUT_LIMIT_MB = 64     # worker stdout + stderr, after which it is killed (SIGXFSZ)
LOAD_TIMEOUT = 60.0      # s, at least, for the worker to start and load the user's code
ROLES = ("sample", "pdf", "inverse")
# numpy's BLAS single-threaded in every worker: a fork server must be single-threaded when
# it forks, and a forked and a started worker run the user's code alike.
WORKER_THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


# ----------------------------------------------------------------------------- errors

class ImplLoadError(Exception):
    """The implementation could not be built or loaded (bad input, not a check failure)."""


class UserCodeError(Exception):
    """The user's code crashed, hung, raised, or returned malformed output in one call.

    ``kind`` is ``crash`` | ``timeout`` | ``exception`` | ``bad_output``; ``symbol`` the
    user's function; ``point`` the index in the batch being evaluated (C only), and
    ``at`` the inputs at that point when known.
    """

    def __init__(self, kind: str, symbol: str, message: str,
                 point: Optional[int] = None, at: Optional[dict[str, Any]] = None) -> None:
        self.kind, self.symbol, self.point, self.at = kind, symbol, point, at
        self.message = message
        super().__init__(message)


# ----------------------------------------------------------------------------- protocol

def _send(fobj, header: dict[str, Any], arrays: Sequence[np.ndarray] = ()) -> None:
    arrays = [np.ascontiguousarray(a) for a in arrays]
    header = dict(header, arrays=[[a.dtype.str, list(a.shape)] for a in arrays])
    raw = json.dumps(header).encode()
    fobj.write(_HDR.pack(len(raw)) + raw)
    for a in arrays:
        fobj.write(a.tobytes())
    fobj.flush()


def _read_exact(fd: int, n: int, deadline: Optional[float]) -> bytes:
    """Read exactly n bytes from fd; EOFError if the writer died, TimeoutError at the deadline."""
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                raise TimeoutError
        b = os.read(fd, min(n - got, 1 << 20))
        if not b:
            raise EOFError
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _recv(fd: int, deadline: Optional[float] = None) -> tuple[dict[str, Any], list[np.ndarray]]:
    (hlen,) = _HDR.unpack(_read_exact(fd, _HDR.size, deadline))
    header = json.loads(_read_exact(fd, hlen, deadline))
    arrays = []
    for dt, shape in header.get("arrays", []):
        dtype = np.dtype(dt)
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        arrays.append(np.frombuffer(_read_exact(fd, nbytes, deadline), dtype=dtype).reshape(shape))
    return header, arrays


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# ----------------------------------------------------------------------------- building C

def check_symbol(name: str) -> str:
    """A C symbol name or :class:`ImplLoadError` (names go into generated code)."""
    if not _IDENT.match(name or ""):
        raise ImplLoadError(f"invalid C symbol name {name!r}")
    return name


def render_driver(symbols: dict[str, str], use_float: bool) -> str:
    """The batch driver C source for the given role -> symbol map."""
    import jinja2  # only the parent renders

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    return env.get_template("batch_driver.c.j2").render(
        real="float" if use_float else "double",
        sample=check_symbol(symbols["sample"]), pdf=check_symbol(symbols["pdf"]),
        inverse=check_symbol(symbols["inverse"]) if symbols.get("inverse") else None)


def _compile_error_line(source: str, src: Path, cc: str, code: int, output: str) -> str:
    """One line: the first compiler diagnostic, located in the user's file (``file:line:col: ...``)."""
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    diag = next((ln for ln in lines if ": error:" in ln or ": fatal error:" in ln),
                next((ln for ln in lines if "error" in ln.lower()), lines[0] if lines else "no output"))
    diag = diag.replace(str(src.resolve()), source)
    if diag.startswith(src.name + ":"):
        diag = source + diag[len(src.name):]
    return f"{diag} (compiling {source} with {cc}: exit {code})"


def compile_c(source: str, symbols: dict[str, str], use_float: bool, workdir: str,
              cflags: Sequence[str] = (), cc: Optional[str] = None,
              timeout: float = 60.0) -> tuple[str, list[str]]:
    """Compile ``source`` + the driver into ``workdir/libimpl.so``; return (path, command).

    ``cc`` defaults to ``$CC`` or ``cc``; the user's directory is on the include path.
    A failure raises :class:`ImplLoadError` with the first lines of the compiler output.
    """
    src = Path(source)
    if not src.is_file():
        raise ImplLoadError(f"{source}: no such file")
    driver = Path(workdir) / "isval_driver.c"
    driver.write_text(render_driver(symbols, use_float))
    lib = str(Path(workdir) / "libimpl.so")
    compiler = (cc or os.environ.get("CC") or "cc").split()
    cmd = [*compiler, "-shared", "-fPIC", "-O2", "-I", str(src.resolve().parent), *cflags,
           str(src.resolve()), str(driver), "-o", lib, "-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=workdir)
    except FileNotFoundError:
        raise ImplLoadError(f"C compiler not found: {compiler[0]} (set $CC)") from None
    except subprocess.TimeoutExpired:
        raise ImplLoadError(f"compiling {source} took longer than {timeout:g} s") from None
    if res.returncode != 0:
        raise ImplLoadError(_compile_error_line(source, src, compiler[0], res.returncode,
                                                res.stderr or res.stdout))
    return lib, cmd


def megabytes(text: str) -> float:
    """A memory limit in MiB from the command line: finite and >= 0 (0: no limit)."""
    value = float(text)
    if not (value >= 0 and value < float("inf")):
        raise ValueError(text)
    return value


# ----------------------------------------------------------------------------- leftovers

_OWNER = "owner"   # in each work directory: "<pid> <start time> <pid namespace>" of its isval


def _pid_ns() -> str:
    try:
        return os.readlink("/proc/self/ns/pid").replace(" ", "_")
    except OSError:
        return "?"


def _start_time(pid: int) -> Optional[str]:
    """The process's start time (clock ticks since boot) from /proc, None if it is gone."""
    from .supervise import proc_stat   # parent side only: the worker runs this file by path
    fields = proc_stat(pid)
    return fields[19].decode() if fields else None


def make_workdir() -> str:
    """A fresh temporary directory owned by this process; first sweep those of dead runs."""
    sweep_workdirs()
    work = tempfile.mkdtemp(prefix="isval_impl_")
    Path(work, _OWNER).write_text(f"{os.getpid()} {_start_time(os.getpid())} {_pid_ns()}\n")
    return work


def sweep_workdirs(base: Optional[str] = None) -> list[str]:
    """Remove ``isval_impl_*`` directories in ``base`` (the temp dir) whose owner process is
    gone (pid not running, or running with another start time); return them.  Directories
    without an owner file, of another user or of another pid namespace are left alone."""
    base = base or tempfile.gettempdir()
    removed: list[str] = []
    if _start_time(os.getpid()) is None:   # no /proc: owners cannot be checked
        return removed
    try:
        names = [e for e in os.scandir(base) if e.name.startswith("isval_impl_")]
    except OSError:
        return removed
    for entry in names:
        try:
            if not entry.is_dir(follow_symlinks=False) or entry.stat().st_uid != os.getuid():
                continue
            pid, start, ns = Path(entry.path, _OWNER).read_text().split()
        except (OSError, ValueError):
            continue
        if ns == _pid_ns() and _start_time(int(pid)) != start:
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(entry.path)
    return removed


def marked(token: str) -> list[int]:
    """Pids of live processes whose environment carries this run's marker."""
    needle = f"{_MARKER}={token}".encode()
    found = []
    try:
        names = [n for n in os.listdir("/proc") if n.isdigit()]
    except OSError:
        return found
    for name in names:
        try:
            with open(f"/proc/{name}/environ", "rb") as f:
                env = f.read()
        except OSError:
            continue
        if needle in env.split(b"\0"):
            found.append(int(name))
    return found


def kill_marked(token: str) -> None:
    """SIGKILL every process of this run still alive (the backstop behind the supervisor)."""
    for _ in range(20):
        pids = [p for p in marked(token) if p != os.getpid()]
        if not pids:
            return
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        time.sleep(0.01)


# ----------------------------------------------------------------------------- fork server

_FORK_SERVER: Any = None   # forkserver.ForkServer of the innermost forking(), or None


@contextlib.contextmanager
def forking() -> Iterator[Any]:
    """Within: every worker this process starts is forked from one fork server started
    here (``forkserver``; ``python isolate.py zygote``), not started as a new interpreter.
    Limits, containment and reports are those of a started worker; if the server is
    not usable, workers are started the usual way.  On exit the server is stopped and
    any process of it still alive is killed.  Threads of this process may share it."""
    global _FORK_SERVER
    from .forkserver import ForkServer
    work = make_workdir()
    token = f"{os.getpid()}-{uuid.uuid4().hex}"
    env = dict(os.environ, **WORKER_THREADS, **{_MARKER: token})
    fs = ForkServer([sys.executable, str(Path(__file__).resolve()), "zygote", work], env,
                    str(Path(work) / "forkserver.stderr"), LOAD_TIMEOUT)
    previous, _FORK_SERVER = _FORK_SERVER, fs
    owner = os.getpid()
    try:
        yield fs
    finally:
        _FORK_SERVER = previous
        if os.getpid() == owner:   # not in a forked copy of this process finalising this generator
            try:
                fs.close()
            finally:
                kill_marked(token)
                shutil.rmtree(work, ignore_errors=True)


# ----------------------------------------------------------------------------- parent side

class Isolated:
    """A user implementation living in a child worker; use as a context manager.

    ``sample(u, params) -> (x, pdf_or_None)``, ``pdf(x, params) -> (N,)``,
    ``inverse(x, params) -> u``: float64 arrays in and out, one round-trip each;
    ``dtypes[role]`` are the dtypes the user code itself returned in the last call
    (``precision.from_dtype`` reads the implementation's precision from them).
    ``names[role]`` is the user's name for the role, ``has(role)`` whether it exists.
    """

    def __init__(self, config: dict[str, Any], *, m: int, n: int, timeout: float,
                 workdir: Optional[str] = None, memory_limit: float = MEMORY_LIMIT_MB) -> None:
        self.config = config
        self._fork_server = _FORK_SERVER      # set by forking(): workers are forked from it
        self.m, self.n = m, n
        self.timeout = float(timeout)
        self.memory_limit = float(memory_limit)
        self._token = f"{os.getpid()}-{uuid.uuid4().hex}"
        self.names: dict[str, str] = dict(config["symbols"])
        self.present: dict[str, bool] = {}
        self._workdir = workdir
        self._own_workdir = workdir is None
        if workdir is None:
            self._workdir = make_workdir()
        self._progress = str(Path(self._workdir) / "progress.bin")
        self._stderr = str(Path(self._workdir) / "worker.stderr")
        self._poisoned: dict[str, UserCodeError] = {}
        self._proc: Any = None               # subprocess.Popen, or forkserver.ForkedProcess
        self.forked = False                  # the last worker came from the fork server
        self._loaded = self._ready = False
        self.calls = 0
        self.dtypes: dict[str, list[Optional[str]]] = {}   # role -> dtypes the user code returned last

    # -- lifecycle
    @property
    def workdir(self) -> str:
        assert self._workdir is not None
        return self._workdir

    def spawn(self) -> "Isolated":
        """Start the worker process; it imports numpy while the caller compiles / prepares
        (or, under :func:`forking`, is forked from the fork server, numpy imported)."""
        Path(self._progress).write_bytes(struct.pack("<q", -1))
        limits = [int(self.memory_limit * 2 ** 20), OUTPUT_LIMIT_MB * 2 ** 20]
        env = dict(os.environ, **WORKER_THREADS, **{_MARKER: self._token})
        self._loaded = self._ready = self.forked = False
        fs = self._fork_server
        if fs is not None and not fs.broken:
            from .forkserver import ForkServerError
            try:
                self._proc = self._fork(fs, env, *limits)
                self.forked = True
                return self
            except ForkServerError:
                pass                   # started the usual way below (the server stays unused)
        # The child runs this file by path, with the caller's cwd first on sys.path,
        # under the supervisor (limits, and nothing it starts outlives it).
        argv = [sys.executable, "-I", "-S", str(_SUPERVISOR), str(os.getpid()), self.workdir,
                *map(str, limits), "--", sys.executable, str(Path(__file__).resolve()), "worker"]
        with open(self._stderr, "wb") as err:
            self._proc = subprocess.Popen(
                argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err,
                cwd=os.getcwd(), env=env, start_new_session=True)
        return self

    def _fork(self, fs: Any, env: dict[str, str], as_bytes: int, fsize_bytes: int) -> Any:
        """A worker forked by the fork server ``fs``, on pipes made here (ForkServerError)."""
        from .forkserver import ForkedProcess
        in_r, in_w = os.pipe()
        out_r, out_w = os.pipe()
        st_r, st_w = os.pipe()
        err = os.open(self._stderr, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        ok = False
        try:
            pid = fs.spawn({"env": env, "cwd": os.getcwd(), "as_bytes": as_bytes,
                            "fsize_bytes": fsize_bytes, "workdir": self.workdir},
                           [in_r, out_w, err, st_w])
            ok = True
        finally:
            for fd in (in_r, out_w, err, st_w, *(() if ok else (in_w, out_r, st_r))):
                os.close(fd)
        return ForkedProcess(pid, os.fdopen(in_w, "wb"), os.fdopen(out_r, "rb"), st_r)

    def load(self) -> "Isolated":
        """Send the configuration (library path or module) to the spawned worker."""
        assert self._proc is not None
        try:
            _send(self._proc.stdin, {"op": "load", "config": dict(self.config, progress=self._progress)})
        except (BrokenPipeError, ConnectionError):
            pass  # reported by the handshake
        self._loaded = True
        return self

    def wait_ready(self) -> "Isolated":
        """Wait for the worker's hello (load errors -> ImplLoadError)."""
        if self._ready:
            return self
        assert self._proc is not None
        if not self._loaded:
            self.load()
        limit = max(self.timeout, LOAD_TIMEOUT)   # start-up is slow on a busy machine
        deadline = time.monotonic() + limit
        try:
            hello, _ = _recv(self._proc.stdout.fileno(), deadline)
        except TimeoutError:
            self._kill()
            raise ImplLoadError(f"loading {self.config['target']} took longer than "
                                f"{limit:g} s (killed)") from None
        except EOFError:
            rc = self._proc.wait()
            limit = f" (worker memory limit {self.memory_limit:g} MiB)" if self.memory_limit else ""
            raise ImplLoadError(f"loading {self.config['target']} failed: "
                                f"{self._describe_exit(rc)}{limit}{self._stderr_tail()}") from None
        if not hello.get("ok"):
            self._kill()
            raise ImplLoadError(hello.get("message", "worker failed to load"))
        self.present = dict(hello["present"])
        self._ready = True
        return self

    def start(self) -> "Isolated":
        """Spawn, configure and wait for the worker."""
        return self.spawn().load().wait_ready()

    def require(self, symbols: dict[str, str]) -> "Isolated":
        """Wait for the worker; ImplLoadError naming any requested symbol that is missing."""
        self.wait_ready()
        missing = [symbols[r] for r in ROLES if symbols.get(r) and not self.has(r)]
        if missing:
            raise ImplLoadError(f"{self.config['target']}: missing symbol{'s' if len(missing) > 1 else ''} "
                                f"{', '.join(missing)} (not defined, or static / not callable)")
        return self

    def __enter__(self) -> "Isolated":
        return self.start() if self._proc is None else self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Stop the worker and remove the temporary directory."""
        try:
            if self._proc is not None and self._proc.poll() is None:
                try:
                    _send(self._proc.stdin, {"op": "exit"})
                    self._proc.wait(timeout=5)
                except Exception:
                    self._kill()
            if self._proc is not None:
                for f in (self._proc.stdin, self._proc.stdout):
                    try:
                        f.close()
                    except Exception:
                        pass
            self._proc = None
        finally:
            kill_marked(self._token)
            if self._own_workdir and self._workdir and os.path.isdir(self._workdir):
                shutil.rmtree(self._workdir, ignore_errors=True)

    def _kill(self) -> None:
        """Stop the worker tree: SIGTERM to the supervisor (it kills every descendant and
        exits with the worker's status), SIGKILL to its group if it does not exit."""
        if self._proc is not None and self._proc.poll() is None:
            try:
                self._proc.send_signal(signal.SIGTERM)
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self._proc.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    self._proc.kill()
                self._proc.wait()
        kill_marked(self._token)

    def _describe_exit(self, rc: Optional[int]) -> str:
        if rc is not None and rc < 0:
            try:
                return f"killed by {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"worker exited with status {rc}"

    def _stderr_tail(self, k: int = 3, width: int = 200) -> str:
        """The last ``k`` non-blank lines of the worker's output, each cut to ``width``."""
        try:
            with open(self._stderr, "rb") as f:
                f.seek(max(0, f.seek(0, os.SEEK_END) - 4 * k * width))
                text = f.read().decode(errors="replace")
        except OSError:
            return ""
        lines = [ln if len(ln) <= width else ln[:width] + "..." for ln in text.splitlines()
                 if ln.strip()]
        return ("; stderr: " + " | ".join(lines[-k:])) if lines else ""

    def _read_progress(self) -> Optional[int]:
        try:
            (i,) = struct.unpack("<q", Path(self._progress).read_bytes()[:8])
        except (OSError, struct.error):
            return None
        return int(i) if i >= 0 else None

    # -- calls
    def has(self, role: str) -> bool:
        self.wait_ready()
        return bool(self.present.get(role))

    def _call(self, role: str, arrays: Sequence[np.ndarray], labels: Sequence[str],
              extra: dict[str, Any]) -> list[np.ndarray]:
        name = self.names.get(role, role)
        if role in self._poisoned:
            raise self._poisoned[role]
        if not self.has(role):
            raise UserCodeError("missing", name, f"{name} is not defined")
        if self._proc is None or self._proc.poll() is not None:
            self.start()
        self.wait_ready()
        assert self._proc is not None
        self.calls += 1
        deadline = time.monotonic() + self.timeout
        try:
            _send(self._proc.stdin, {"op": "call", "role": role, **extra},
                  [np.asarray(a, dtype=np.float64) for a in arrays])
            header, out = _recv(self._proc.stdout.fileno(), deadline)
        except TimeoutError:
            idx = self._read_progress()
            self._kill()
            err = UserCodeError("timeout", name,
                                f"user code did not return within {self.timeout:g} s in {name} "
                                f"(killed){self._at_text(idx, arrays, labels)}",
                                idx, self._at(idx, arrays, labels))
            self._poisoned[role] = err
            raise err from None
        except (EOFError, BrokenPipeError, ConnectionError):
            rc = self._proc.wait()
            idx = self._read_progress()
            sig = self._describe_exit(rc).replace("killed by ", "")
            what = f"crashed with {sig}" if rc is not None and rc < 0 else f"exited ({sig})"
            if rc == -signal.SIGXFSZ:
                what = (f"wrote more than the {OUTPUT_LIMIT_MB} MiB output limit to stdout/stderr "
                        f"(output truncated; killed by SIGXFSZ)")
            elif rc is not None and rc < 0 and self.memory_limit > 0:
                what += f" (worker limits: {self.memory_limit:g} MiB address space)"
            err = UserCodeError("crash", name,
                                f"user code {what} in {name}{self._at_text(idx, arrays, labels)}"
                                f"{self._stderr_tail()}", idx, self._at(idx, arrays, labels))
            self._poisoned[role] = err
            self._proc = None
            raise err from None
        if not header.get("ok"):
            err = UserCodeError(header.get("kind", "exception"), name,
                                f"{name} raised {header.get('message', '')}"
                                if header.get("kind") == "exception"
                                else f"{name}: {header.get('message', '')}")
            self._poisoned[role] = err
            raise err
        self.dtypes[role] = header.get("dtypes") or []
        return out

    @staticmethod
    def _at(idx: Optional[int], arrays: Sequence[np.ndarray], labels: Sequence[str]):
        if idx is None:
            return None
        try:
            return {lab: [float(v) for v in np.ravel(np.asarray(a)[idx])]
                    for lab, a in zip(labels, arrays)}
        except IndexError:
            return None

    def _at_text(self, idx, arrays, labels) -> str:
        at = self._at(idx, arrays, labels)
        if not at:
            return ""
        vals = "; ".join(f"{k}=[{', '.join(f'{v:.6g}' for v in vs)}]" for k, vs in at.items() if vs)
        return f" at point {idx} of the batch ({vals})"

    def sample(self, u: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, Optional[np.ndarray]]:
        """x = T(u) (N, m), and the pdf the sampler returned alongside (N,) or None."""
        u = np.asarray(u, dtype=np.float64).reshape(len(u), -1)
        params = np.asarray(params, dtype=np.float64).reshape(len(u), -1)
        out = self._call("sample", [u, params], ["u", "params"], {"m": self.m})
        return out[0], (out[1] if len(out) > 1 else None)

    def pdf(self, x: np.ndarray, params: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
        params = np.asarray(params, dtype=np.float64).reshape(len(x), -1)
        return self._call("pdf", [x, params], ["x", "params"], {})[0]

    def inverse(self, x: np.ndarray, params: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
        params = np.asarray(params, dtype=np.float64).reshape(len(x), -1)
        return self._call("inverse", [x, params], ["x", "params"], {"n": self.n})[0]


def open_c(source: str, *, symbols: dict[str, str], m: int, n: int, use_float: bool = False,
           cflags: Sequence[str] = (), cc: Optional[str] = None,
           timeout: float = 30.0, wait: bool = True,
           memory_limit: float = MEMORY_LIMIT_MB, lib: Optional[str] = None) -> Isolated:
    """Compile ``source`` with the batch driver and start a worker that loads it.

    ``symbols`` maps role (sample, pdf, optional inverse) to the user's C name.  The
    worker is spawned first, so its start-up overlaps the compilation.  With ``wait``
    the worker is ready and missing symbols raise ImplLoadError on return; without,
    call ``require(symbols)`` later.  The temporary directory (driver, library,
    progress file) is removed on ``close()``.  ``memory_limit`` is the worker's address
    space in MiB (0: none).  ``lib``: a library already built by :func:`compile_c` from
    the same source, symbols and ABI (batch mode compiles in parallel); it is not compiled again.
    """
    work = make_workdir()
    iso = Isolated({"kind": "c", "target": source, "lib": None, "float": use_float,
                    "symbols": {k: v for k, v in symbols.items() if v}},
                   m=m, n=n, timeout=timeout, workdir=work, memory_limit=memory_limit)
    iso._own_workdir = True
    try:
        iso.spawn()
        if lib is None:
            lib, _ = compile_c(source, symbols, use_float, work, cflags, cc, timeout=max(timeout, 60.0))
        iso.config["lib"] = lib
        iso.load()
        return iso.require(symbols) if wait else iso
    except BaseException:
        iso.close()
        raise


def open_py(target: str, *, symbols: dict[str, str], m: int, n: int,
            timeout: float = 30.0, wait: bool = True,
            memory_limit: float = MEMORY_LIMIT_MB) -> Isolated:
    """Start a worker that imports ``target`` (a .py file or a module name)."""
    iso = Isolated({"kind": "py", "target": target,
                    "symbols": {k: v for k, v in symbols.items() if v}},
                   m=m, n=n, timeout=timeout, memory_limit=memory_limit)
    try:
        iso.spawn().load()
        return iso.require(symbols) if wait else iso
    except BaseException:
        iso.close()
        raise


# ----------------------------------------------------------------------------- child side

class _CBackend:
    """Loads the compiled library; calls the batch driver."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        import ctypes
        import mmap

        self.ct = ctypes
        self.lib = ctypes.CDLL(cfg["lib"])
        self.dtype = np.float32 if cfg.get("float") else np.float64
        self.symbols = cfg["symbols"]
        fd = os.open(cfg["progress"], os.O_RDWR)
        self._map = mmap.mmap(fd, 8)
        os.close(fd)
        self._cell = ctypes.c_longlong.from_buffer(self._map)
        self.lib.isval_set_progress(ctypes.byref(self._cell))
        P = ctypes.c_void_p
        L = ctypes.c_long
        self.lib.isval_batch_sample.argtypes = [L, P, L, P, L, P, L]
        self.lib.isval_batch_pdf.argtypes = [L, P, L, P, L, P]
        self.lib.isval_batch_inverse.argtypes = [L, P, L, P, L, P, L]
        for f in ("isval_batch_sample", "isval_batch_pdf", "isval_batch_inverse"):
            getattr(self.lib, f).restype = None

    def present(self) -> dict[str, bool]:
        return {"sample": bool(self.lib.isval_has_sample()),
                "pdf": bool(self.lib.isval_has_pdf()),
                "inverse": bool(self.lib.isval_has_inverse())}

    def _buf(self, a: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=self.dtype)
        return a if a.size else np.zeros(1, dtype=self.dtype)  # never pass a NULL pointer

    def call(self, role: str, arrays: list[np.ndarray], hdr: dict[str, Any]) -> list[np.ndarray]:
        a, params = arrays
        N, k = a.shape
        p = params.shape[1]
        A, Pm = self._buf(a), self._buf(params)
        ptr = lambda b: b.ctypes.data_as(self.ct.c_void_p)  # noqa: E731
        if role == "sample":
            m = int(hdr["m"])
            x = np.zeros((N, m), dtype=self.dtype)
            self.lib.isval_batch_sample(N, ptr(A), k, ptr(Pm), p, ptr(x), m)
            return [x.astype(np.float64)], [np.dtype(self.dtype).str]
        if role == "pdf":
            out = np.zeros(max(N, 1), dtype=self.dtype)
            self.lib.isval_batch_pdf(N, ptr(A), k, ptr(Pm), p, ptr(out))
            return [out[:N].astype(np.float64)], [np.dtype(self.dtype).str]
        n = int(hdr["n"])
        u = np.zeros((N, n), dtype=self.dtype)
        self.lib.isval_batch_inverse(N, ptr(A), k, ptr(Pm), p, ptr(u), n)
        return [u.astype(np.float64)], [np.dtype(self.dtype).str]


class _PyBackend:
    """Imports the user's module; calls its vectorised functions."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        import importlib
        import importlib.util

        target = cfg["target"]
        self.symbols = cfg["symbols"]
        if target.endswith(".py") or os.path.sep in target or os.path.isfile(target):
            path = os.path.abspath(target)
            if not os.path.isfile(path):
                raise FileNotFoundError(f"{target}: no such file")
            sys.path.insert(0, os.path.dirname(path))
            spec = importlib.util.spec_from_file_location("isval_user_impl", path)
            assert spec is not None and spec.loader is not None
            mod = importlib.util.module_from_spec(spec)
            sys.modules["isval_user_impl"] = mod
            spec.loader.exec_module(mod)
        else:
            mod = importlib.import_module(target)
        self.mod = mod

    def present(self) -> dict[str, bool]:
        return {r: callable(getattr(self.mod, self.symbols[r], None)) if r in self.symbols else False
                for r in ROLES}

    def call(self, role: str, arrays: list[np.ndarray], hdr: dict[str, Any]) -> list[np.ndarray]:
        a, params = (np.array(v) for v in arrays)  # writable copies the user may mutate
        N = a.shape[0]
        fn = getattr(self.mod, self.symbols[role])
        res = fn(a, params)
        if role == "sample":
            pdf = None
            if isinstance(res, tuple):
                if len(res) != 2:
                    raise _BadOutput(f"returned a tuple of {len(res)} items, expected x or (x, pdf)")
                res, pdf = res
            x = _as_matrix(res, N, int(hdr["m"]), "x")
            if pdf is None:
                return [x], [_dtype_of(res)]
            return [x, _as_vector(pdf, N, "the returned pdf")], [_dtype_of(res), _dtype_of(pdf)]
        if role == "pdf":
            return [_as_vector(res, N, "pdf")], [_dtype_of(res)]
        return [_as_matrix(res, N, int(hdr["n"]), "u")], [_dtype_of(res)]


class _BadOutput(Exception):
    pass


def _dtype_of(v: Any) -> Optional[str]:
    """The dtype (``numpy.dtype.str``) of what user code returned, None if not an array."""
    dt = getattr(v, "dtype", None)
    try:
        return np.dtype(dt).str if dt is not None else None
    except TypeError:
        return None


def _as_matrix(v: Any, N: int, k: int, what: str) -> np.ndarray:
    try:
        arr = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _BadOutput(f"{what} is not a numeric array ({_one_line(e)})") from None
    if arr.shape == (N, k):
        return arr
    if k == 1 and arr.shape == (N,):
        return arr.reshape(N, 1)
    raise _BadOutput(f"returned {what} of shape {arr.shape}, expected ({N}, {k})")


def _as_vector(v: Any, N: int, what: str) -> np.ndarray:
    try:
        arr = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _BadOutput(f"{what} is not a numeric array ({_one_line(e)})") from None
    if arr.shape in ((N,), (N, 1)):
        return arr.reshape(N)
    raise _BadOutput(f"returned {what} of shape {arr.shape}, expected ({N},)")


def _worker_main() -> int:
    """Child: serve calls until 'exit' or EOF.  stdout is the protocol; user prints go to stderr."""
    try:
        import resource
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core files from crashes
    except (ImportError, ValueError, OSError):
        pass
    # Python ignores SIGXFSZ; restored, output past RLIMIT_FSIZE kills the worker.
    signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sys.path.insert(0, os.getcwd())
    inp = os.fdopen(0, "rb", buffering=0)
    fd = inp.fileno()
    try:
        first, _ = _recv(fd)
    except EOFError:
        return 0
    if first.get("op") != "load":
        return 0
    cfg = first["config"]
    try:
        backend = _CBackend(cfg) if cfg["kind"] == "c" else _PyBackend(cfg)
        present = backend.present()
    except BaseException as e:  # the user's module raised at import, or the library won't load
        _send(proto, {"ok": False, "message": f"loading {cfg['target']} failed: {_one_line(e)}"})
        return 1
    _send(proto, {"ok": True, "present": present})
    while True:
        try:
            header, arrays = _recv(fd)
        except EOFError:
            return 0
        if header.get("op") == "exit":
            return 0
        try:
            out, dtypes = backend.call(header["role"], arrays, header)
        except _BadOutput as e:
            _send(proto, {"ok": False, "kind": "bad_output", "message": str(e)})
            continue
        except BaseException as e:  # noqa: BLE001 - user code may raise anything
            _send(proto, {"ok": False, "kind": "exception", "message": _one_line(e)[:500]})
            continue
        _send(proto, {"ok": True, "dtypes": dtypes}, out)


def _forked_worker() -> None:
    """In a worker forked by the fork server (under its supervisor's limits): the signal
    state of a fresh interpreter, a fresh numpy random state, then :func:`_worker_main`."""
    rc = 1
    try:
        os.close(3)                                   # the supervisor's status pipe
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        sys.argv = [os.path.abspath(__file__), "worker"]
        np.random.seed()
        rc = _worker_main()
    finally:
        for f in (sys.stdout, sys.stderr):
            try:
                f.flush()
            except Exception:
                pass
        os._exit(rc)


def _zygote_main(fd: int, own_dir: str) -> int:
    """The fork server (``forkserver.serve``): the worker's imports done, nothing of the user's."""
    import ctypes  # noqa: F401 - what a C worker imports, loaded once here
    import importlib.util
    import mmap  # noqa: F401

    here = os.path.dirname(os.path.abspath(__file__))
    mods = {}
    for name in ("supervise", "forkserver"):
        spec = importlib.util.spec_from_file_location(f"_isval_{name}", os.path.join(here, f"{name}.py"))
        assert spec is not None and spec.loader is not None
        mods[name] = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mods[name])
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sup, fs = mods["supervise"], mods["forkserver"]

    def child(req: dict[str, Any]) -> None:
        sup.supervise(int(req["parent"]), str(req["workdir"]), int(req["as_bytes"]),
                      int(req["fsize_bytes"]), _forked_worker, remove_workdir=False,
                      status_fd=fs.STATUS_FD)

    return fs.serve(fd, child, own_dir)


if __name__ == "__main__" and sys.argv[1:] == ["worker"]:
    sys.exit(_worker_main())
if __name__ == "__main__" and sys.argv[1:2] == ["zygote"]:
    sys.exit(_zygote_main(int(sys.argv[3]), sys.argv[2]))
