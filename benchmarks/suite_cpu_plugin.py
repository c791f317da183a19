"""pytest plugin of ``bench_suite_cpu.py``: the CPU seconds each test costs, wherever they are spent.

Per test (setup, call and teardown) one JSON line in ``$SUITE_CPU_OUT/tests.PID.jsonl``:

- ``own``: this process's CPU (user + system) during the test;
- ``reaped``: the CPU of the processes this process waited for during the test, with their
  own reaped descendants (``RUSAGE_CHILDREN``);
- ``elsewhere``: the processes that ended during the test under a long-lived descendant of
  this process that is not this process (a fork server's children, a CLI server's commands,
  and their own children), read from the BSD process accounting file ``$SUITE_CPU_ACCT``
  (``bench_suite_cpu.read_acct``).  The servers themselves end after the last test.

Loaded only by the benchmark (``-p suite_cpu_plugin``), never by the test suite.
"""
from __future__ import annotations

import json
import os
import resource
import time
from typing import Any, Iterator, Optional

import pytest

from bench_suite_cpu import RECORD, ancestry, read_acct


class _Acct:
    """The accounting file read incrementally: the records appended since the last call."""

    def __init__(self, path: str) -> None:
        self.path, self.offset = path, os.path.getsize(path) // RECORD * RECORD

    def new(self) -> list[dict[str, Any]]:
        with open(self.path, "rb") as fh:
            fh.seek(self.offset)
            data = fh.read()
        data = data[:len(data) // RECORD * RECORD]
        self.offset += len(data)
        return read_acct(data)


def _descendants(root: int) -> set[int]:
    """The live descendants of ``root`` (``/proc/PID/task/TID/children``)."""
    seen: set[int] = set()
    todo = [root]
    while todo:
        pid = todo.pop()
        try:
            for tid in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{tid}/children") as fh:
                    for child in map(int, fh.read().split()):
                        if child not in seen:
                            seen.add(child)
                            todo.append(child)
        except OSError:
            continue
    return seen


def _cpu(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


_STATE: dict[str, Any] = {"acct": None, "out": None}


def _out() -> Any:
    if _STATE["out"] is None:
        _STATE["out"] = open(os.path.join(os.environ["SUITE_CPU_OUT"], f"tests.{os.getpid()}.jsonl"), "a")
        _STATE["acct"] = _Acct(os.environ["SUITE_CPU_ACCT"])
    return _STATE["out"]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: Optional[pytest.Item]) -> Iterator[None]:
    out, me = _out(), os.getpid()
    before = _descendants(me)
    _STATE["acct"].new()                      # what ended between tests is nobody's
    t0, w0, c0 = time.process_time(), time.monotonic(), _cpu(resource.RUSAGE_CHILDREN)
    yield
    own, reaped, wall = time.process_time() - t0, _cpu(resource.RUSAGE_CHILDREN) - c0, time.monotonic() - w0
    reapers = (before | _descendants(me)) - {me}
    ended = _STATE["acct"].new()
    parent = {r["pid"]: r["ppid"] for r in ended}
    # a process whose ancestors up to a live reaper all ended during the test: its CPU is in
    # no rusage this process reads (acct records a process's own time, not its children's)
    elsewhere = sum(r["cpu"] for r in ended if ancestry(r["ppid"], parent)[-1] in reapers)
    out.write(json.dumps({"test": item.nodeid, "wall": round(wall, 3), "own": round(own, 3),
                          "reaped": round(reaped, 3), "elsewhere": round(elsewhere, 3)}) + "\n")
    out.flush()
