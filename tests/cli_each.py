"""Many ``isval`` commands from one fresh interpreter: ``cli.main(argv)`` (what ``python -m
isval_sym`` runs, ``sys.exit(main())``) once per argv, each with its own captured stdout and
stderr, so a test of many commands pays one process start instead of one per command.  A
command that hangs still fails the test after ``timeout`` instead of hanging the suite."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Sequence

_DRIVER = """
import contextlib, io, json, sys, traceback
from isval_sym.cli import main
for argv in json.load(sys.stdin):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
        except BaseException:
            rc = None
            err.write(traceback.format_exc())
    sys.__stdout__.write(json.dumps([rc, out.getvalue(), err.getvalue()]) + "\\n")
    sys.__stdout__.flush()
"""


def isval_each(argvs: Sequence[Sequence[str]], cwd: Path | str, timeout: float) -> list[subprocess.CompletedProcess]:
    """One ``subprocess.CompletedProcess(argv, returncode, stdout, stderr)`` per argv, in order
    (returncode None and the traceback in stderr if ``main`` raised)."""
    proc = subprocess.run([sys.executable, "-c", _DRIVER], input=json.dumps([list(a) for a in argvs]), cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, errors="surrogateescape")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    assert len(rows) == len(argvs), proc.stdout[-3000:]
    return [subprocess.CompletedProcess(list(a), rc, out, err) for a, (rc, out, err) in zip(argvs, rows)]
