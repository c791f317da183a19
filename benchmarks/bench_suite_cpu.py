"""Where the test suite's CPU goes: by kind of process, by test file and by test.

The suite runs as CI runs it (``pytest -q -n 2``, or the arguments given) with the kernel's
BSD process accounting on (``acct(2)``: one record per process that ends, with its own user
and system time, its parent and whether it exec'd).  Every process of the suite's tree is
then put in one kind:

- the xdist workers (the tests' in-process work);
- Python children forked by a worker (budgeted strategy and replay children, fork servers);
- Python children forked by another process (a CLI command's children, a server's workers);
- interpreters started by the tests (``isval`` runs, pytester runs, isolated user code);
- the C and C++ compilers (``cc1``, ``cc1plus``, ``as``, ``ld``, drivers);
- everything else (chromium, shells).

A plugin (``suite_cpu_plugin.py``) charges each test its own CPU, its reaped children's and
that of processes reaped during it by a long-lived descendant.  Results go to
``results/suite_cpu.json`` and ``.md``.  Needs Linux and root (``acct`` is privileged); the
figures are CPU seconds, so they compare across hosts only through the host-speed line.

    sudo python benchmarks/bench_suite_cpu.py [PYTEST_ARGS...]     # default: -q -n 2
"""
from __future__ import annotations

import collections
import ctypes
import glob
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
RECORD = 64
"""Bytes of one ``struct acct_v3`` (linux/acct.h)."""
_FORMAT = "<bbHIIIIIIf8H16s"
_AFORK = 0x01          # ac_flag: forked but did not exec
_AHZ = 100.0           # acct_v3's clock: ticks per second
COMPILERS = {"cc", "gcc", "g++", "c++", "cc1", "cc1plus", "as", "ld", "collect2"}
KEPT_TESTS = 200
"""The costliest tests written to the JSON (every test counts in the per-file figures)."""


def _comp(v: int) -> int:
    """A ``comp_t``: 13-bit mantissa, 3-bit base-8 exponent."""
    return (v & 0x1FFF) << (3 * (v >> 13))


def read_acct(data: bytes) -> list[dict[str, Any]]:
    """The ``acct_v3`` records in ``data``: pid, ppid, command, forked (no exec), user, sys, cpu."""
    out = []
    for i in range(0, len(data) - RECORD + 1, RECORD):
        f = struct.unpack(_FORMAT, data[i:i + RECORD])
        if f[1] != 3:
            raise ValueError(f"accounting record version {f[1]}, not 3 (acct_v3)")
        user, sys_ = _comp(f[10]) / _AHZ, _comp(f[11]) / _AHZ
        out.append({"pid": f[6], "ppid": f[7], "comm": f[18].rstrip(b"\0").decode(errors="replace"),
                    "forked": bool(f[0] & _AFORK), "user": user, "sys": sys_, "cpu": user + sys_})
    return out


def ancestry(pid: int, parent: dict[int, int]) -> list[int]:
    """``pid`` and its ancestors through ``parent`` (pid -> ppid of the processes recorded),
    up to and including the first one with no record (a process still alive, or outside)."""
    chain = [pid]
    while pid in parent and parent[pid] not in chain:
        pid = parent[pid]
        chain.append(pid)
    return chain


def _acct(path: str | None) -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.acct(path.encode() if path else None) != 0:
        raise OSError(ctypes.get_errno(), f"acct({path!r}): {os.strerror(ctypes.get_errno())}")


def _host_speed() -> float:
    """CPU seconds of 10^7 Python additions (the host's speed drifts; this says how fast it was)."""
    t, s = time.process_time(), 0
    for i in range(10_000_000):
        s += i
    return round(time.process_time() - t, 2)


def kinds(records: list[dict[str, Any]], root: int, workers: set[int]) -> tuple[dict[str, dict[str, float]], float]:
    """CPU by kind of process over the descendants of ``root`` (module docstring), and the CPU
    of records outside that tree (other jobs, orphans re-parented to init)."""
    parent = {r["pid"]: r["ppid"] for r in records}
    out: dict[str, dict[str, float]] = collections.defaultdict(lambda: {"processes": 0, "user_s": 0.0, "sys_s": 0.0})
    outside = 0.0
    for r in records:
        if r["pid"] != root and root not in ancestry(r["ppid"], parent):
            outside += r["cpu"]
            continue
        if r["pid"] == root:
            kind = "pytest's controller"
        elif r["pid"] in workers:
            kind = "xdist workers (tests in-process)"
        elif r["comm"] in COMPILERS:
            kind = "C/C++ compilers"
        elif r["comm"].startswith("python"):
            kind = ("Python forked by a worker" if r["ppid"] in workers else "Python forked by another process") \
                if r["forked"] else "interpreters started by tests"
        else:
            kind = "other programs"
        k = out[kind]
        k["processes"] += 1
        k["user_s"] += r["user"]
        k["sys_s"] += r["sys"]
    return {k: {"processes": v["processes"], "user_s": round(v["user_s"], 1), "sys_s": round(v["sys_s"], 1),
                "cpu_s": round(v["user_s"] + v["sys_s"], 1)} for k, v in sorted(out.items())}, round(outside, 1)


def _markdown(doc: dict[str, Any]) -> str:
    lines = [f"# Where the test suite's CPU goes ({doc['date']}, commit {doc['commit']})", "",
             f"`pytest {' '.join(doc['pytest_args'])}`: {doc['summary']}; {doc['wall_s']} s wall, "
             f"{doc['cpu_s']} CPU s in the suite's process tree (host: 10^7 Python additions in "
             f"{doc['host_speed_s']} s CPU before the run).", "",
             "| kind of process | processes | user s | sys s | CPU s |", "|---|---|---|---|---|"]
    for k, v in sorted(doc["kinds"].items(), key=lambda kv: -kv[1]["cpu_s"]):
        lines.append(f"| {k} | {v['processes']} | {v['user_s']} | {v['sys_s']} | {v['cpu_s']} |")
    lines += ["", "Per test file (own + reaped + elsewhere, `suite_cpu_plugin.py`):", "",
              "| file | tests | CPU s | own | reaped | elsewhere |", "|---|---|---|---|---|---|"]
    for f, v in doc["files"][:25]:
        lines.append(f"| {f} | {v['tests']} | {v['cpu_s']} | {v['own']} | {v['reaped']} | {v['elsewhere']} |")
    lines += ["", "The 25 costliest tests:", "", "| test | CPU s | wall s |", "|---|---|---|"]
    for t in doc["tests"][:25]:
        lines.append(f"| `{t['test']}` | {t['cpu_s']} | {t['wall']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        sys.stderr.write("bench_suite_cpu: needs Linux and root (BSD process accounting, acct(2))\n")
        return 2
    args = argv or ["-q", "-n", "2"]
    speed = _host_speed()
    with tempfile.TemporaryDirectory(prefix="isval_suite_cpu_") as tmp:
        acct = os.path.join(tmp, "acct")
        open(acct, "wb").close()
        env = dict(os.environ, SUITE_CPU_ACCT=acct, SUITE_CPU_OUT=tmp,
                   PYTHONPATH=os.pathsep.join([str(ROOT / "benchmarks"), os.environ.get("PYTHONPATH", "")]))
        t0 = time.monotonic()
        _acct(acct)
        try:
            proc = subprocess.Popen([sys.executable, "-m", "pytest", "-p", "suite_cpu_plugin",
                                     "-p", "no:cacheprovider", *args], cwd=ROOT, env=env,
                                    stdout=subprocess.PIPE, text=True)
            stdout = proc.communicate()[0]
        finally:
            _acct(None)
        wall = round(time.monotonic() - t0, 1)
        with open(acct, "rb") as fh:
            records = read_acct(fh.read())
        logs = glob.glob(os.path.join(tmp, "tests.*.jsonl"))      # one per process that ran tests
        tests = [json.loads(line) for f in logs for line in open(f)]
        workers = {int(os.path.basename(f).split(".")[1]) for f in logs}
    by_kind, outside = kinds(records, proc.pid, workers - {proc.pid})
    for t in tests:
        t["cpu_s"] = round(t["own"] + t["reaped"] + t["elsewhere"], 2)
    files: dict[str, dict[str, float]] = collections.defaultdict(lambda: collections.Counter())
    for t in tests:
        f = files[t["test"].split("::")[0]]
        f["tests"] += 1
        for k in ("cpu_s", "own", "reaped", "elsewhere"):
            f[k] += t[k]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    doc = {"date": time.strftime("%Y-%m-%d"), "commit": commit, "pytest_args": args, "returncode": proc.returncode,
           "summary": (stdout.strip().splitlines() or [""])[-1], "wall_s": wall, "host_speed_s": speed,
           "cpu_s": round(sum(v["cpu_s"] for v in by_kind.values()), 1), "outside_tree_cpu_s": outside,
           "kinds": by_kind,
           "files": sorted(([k, {kk: round(vv, 1) if kk != "tests" else int(vv) for kk, vv in v.items()}]
                            for k, v in files.items()), key=lambda kv: -kv[1]["cpu_s"]),
           "tests": sorted(tests, key=lambda t: -t["cpu_s"])[:KEPT_TESTS]}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "suite_cpu.json").write_text(json.dumps(doc, indent=1) + "\n")
    text = _markdown(doc)
    (OUT / "suite_cpu.md").write_text(text)
    print(text.split("\n\nPer test file")[0])
    return 0 if proc.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
