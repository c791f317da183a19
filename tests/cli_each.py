"""``isval`` commands for the tests, each in a fresh fork of one started interpreter.

Starting ``python -m isval_sym`` costs each command an interpreter start and its imports
(sympy, scipy.stats, numpy: about 1.5 CPU s, more than many commands' own work).  Here one
process per test worker imports the CLI once, warms it as ``isval prove`` does
(``loading.warm``, ``qmc.load``), and serves requests with the package's own fork server
(``isval_sym.forkserver``): per command it forks a child that takes the caller's stdin,
stdout and stderr files, environment and working directory, runs ``cli.main(argv)`` (what
``python -m isval_sym`` runs, ``sys.exit(main())``) and exits with its status.  So every
command still runs in a process of its own, with nothing of an earlier command's state.

What differs from a started interpreter: the hash seed and ``sys.path`` are the server's,
the imports are done, and numpy's BLAS is single-threaded.  Tests that depend on those (the
byte-determinism tests across hash seeds, ``python -m isval_sym`` as a program, process
trees killed by signal) start real interpreters instead.
"""
from __future__ import annotations

import atexit
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from isval_sym.forkserver import STATUS_FD, ForkedProcess, ForkServer

_STATUS = struct.Struct("<i")
_SERVER: dict[str, Any] = {}        # this process's server: "server", "pid" (its owner), "workdir"


def _server() -> tuple[ForkServer, str]:
    """This process's CLI server and its work directory, started on first use, stopped at exit."""
    if _SERVER.get("pid") != os.getpid() or _SERVER["server"].broken:
        from isval_sym.isolate import WORKER_THREADS   # a single-threaded server can fork soundly
        work = tempfile.mkdtemp(prefix="isval_cli_server_")
        server = ForkServer([sys.executable, str(Path(__file__).resolve()), "serve"],
                            dict(os.environ, **WORKER_THREADS), os.path.join(work, "server.stderr"), 120.0)
        _SERVER.update(server=server, pid=os.getpid(), workdir=work)
        atexit.register(_stop, server, work)
    return _SERVER["server"], _SERVER["workdir"]


def _stop(server: ForkServer, work: str) -> None:
    server.close()
    shutil.rmtree(work, ignore_errors=True)


def isval(*argv: str, cwd: Path | str = ".", timeout: float = 300, env: Optional[Mapping[str, str]] = None,
          input: Optional[str] = None) -> subprocess.CompletedProcess:
    """As ``subprocess.run([python, -m, isval_sym, *argv], capture_output=True, text=True,
    timeout=timeout)``: the exit status (-N for signal N), stdout and stderr (undecodable
    bytes as surrogates); ``subprocess.TimeoutExpired`` after ``timeout`` s, the command killed."""
    server, work = _server()
    with tempfile.TemporaryFile() as fin, tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        if input is not None:
            fin.write(input.encode())
            fin.seek(0)
        status_r, status_w = os.pipe()
        try:
            req = {"argv": list(argv), "cwd": str(Path(cwd).resolve()), "workdir": work,
                   "env": dict(os.environ if env is None else env)}
            pid = server.spawn(req, [fin.fileno(), out.fileno(), err.fileno(), status_w])
        except BaseException:
            os.close(status_r)
            raise
        finally:
            os.close(status_w)
        proc = ForkedProcess(pid, None, None, status_r)
        try:
            rc = proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise subprocess.TimeoutExpired(["isval", *argv], timeout) from None
        texts = []
        for f in (out, err):
            f.seek(0)
            texts.append(f.read().decode("utf-8", "surrogateescape"))
    return subprocess.CompletedProcess(["isval", *argv], rc, *texts)


def isval_each(argvs: Sequence[Sequence[str]], cwd: Path | str, timeout: float) -> list[subprocess.CompletedProcess]:
    """One ``isval(*argv, cwd=cwd, timeout=timeout)`` per argv, in order."""
    return [isval(*a, cwd=cwd, timeout=timeout) for a in argvs]


# ----------------------------------------------------------------------------- the server side

def _run_cli(req: dict[str, Any]) -> None:
    """In the forked child (fds 0-2 the caller's files, STATUS_FD the status pipe): exit as
    ``sys.exit(main(argv))`` would, writing that wait status to the status pipe first."""
    tempfile.tempdir = None                   # TMPDIR is the request's
    from isval_sym.cli import main
    try:
        code: Any = main(req["argv"])
    except SystemExit as exc:
        code = exc.code
    except BaseException:  # noqa: BLE001 - what the interpreter would print, exit status 1
        traceback.print_exc()
        code = 1
    if code is None:
        code = 0
    elif not isinstance(code, int):
        sys.stderr.write(f"{code}\n")
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    code &= 0xFF
    os.write(STATUS_FD, _STATUS.pack(code << 8))      # the wait status of exit(code)
    os._exit(code)


def _serve(fd: int) -> int:
    """The server: the CLI's imports and ``isval prove``'s warm-up done once, then forks."""
    import importlib
    from isval_sym import loading, qmc
    from isval_sym.forkserver import serve
    importlib.import_module("isval_sym.cli")
    loading.warm()
    qmc.load()
    return serve(fd, _run_cli)


if __name__ == "__main__" and sys.argv[1:2] == ["serve"]:
    sys.exit(_serve(int(sys.argv[2])))
