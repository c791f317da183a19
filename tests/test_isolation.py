"""Implementations that try to escape isolation: nothing of a run outlives check-impl.

The hostile samplers (tests/impls/hostile/hostile.{c,py}) are the correct
cosine_hemisphere sampler plus one escape each: a lingering fork, setsid with a
double fork, either followed by a crash, a 20 GiB memory bomb, an output flood, a
hang.  Each process they start appends "pid pgid sid" to $ISVAL_HOSTILE_PIDS.
After check-impl returns (or its process is killed) the test checks that none of
those pids is alive and that no process is left in any of their sessions or
process groups, or with the run's environment.  Each runs with a started worker
and with one forked from a fork server (``isolate.forking``, as batch mode does).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cli_each
from isval_sym import check_impl
from isval_sym.isolate import MEMORY_LIMIT_MB, OUTPUT_LIMIT_MB, forking, sweep_workdirs

ROOT = Path(__file__).resolve().parent.parent
SPEC = str(ROOT / "specs" / "cosine_hemisphere.yaml")
HOSTILE = ROOT / "tests" / "impls" / "hostile"
POINTS = 1024

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux containment")


# ----------------------------------------------------------------------------- helpers

def _stat(pid: int) -> list[str] | None:
    """Fields of /proc/pid/stat after the command name (state first), None if gone."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return None
    return raw[raw.rfind(b")") + 2:].decode().split()


def alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def records(path: Path) -> list[tuple[int, int, int]]:
    if not path.exists():
        return []
    return [tuple(int(v) for v in ln.split()) for ln in path.read_text().splitlines() if ln.strip()]


def survivors(pidfile: Path) -> list[str]:
    """Live processes of the run: recorded pids, members of recorded sessions or process
    groups, and any process whose environment names this run's pid file."""
    recs = records(pidfile)
    me = os.getpid()
    groups = {r[1] for r in recs} | {r[2] for r in recs}
    assert os.getsid(0) not in groups and os.getpgid(0) not in groups   # the run had its own
    needle = f"ISVAL_HOSTILE_PIDS={pidfile}".encode()
    found = [f"pid {r[0]}" for r in recs if alive(r[0])]
    for name in os.listdir("/proc"):
        if not name.isdigit() or int(name) == me:
            continue
        pid = int(name)
        st = _stat(pid)
        if st is None or st[0] in ("Z", "X"):
            continue
        if int(st[2]) in groups or int(st[3]) in groups:        # pgrp, session
            found.append(f"pid {pid} in group/session {st[2]}/{st[3]}")
            continue
        try:
            env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if needle in env:
            found.append(f"pid {pid} with the run's environment")
    return found


def run_hostile(lang: str, mode: str, tmp_path: Path, monkeypatch, via: str = "started", **kw):
    """check_impl of a hostile sampler; ``via`` "forked": its worker comes from a fork
    server (which must have forked it, and must outlive whatever the sampler did)."""
    pidfile = tmp_path / "pids"
    monkeypatch.setenv("ISVAL_HOSTILE_PIDS", str(pidfile))
    target = {lang: str(HOSTILE / f"hostile.{lang}")}

    def run():
        return check_impl(SPEC, **target, sample=f"{mode}_sample", pdf="hostile_pdf",
                          points=POINTS, timeout=60, **kw)
    if via == "started":
        return run(), pidfile
    with forking() as fs:
        rep = run()
        assert fs.spawned >= 1 and fs.broken is None and fs.proc.poll() is None
        # nothing of the entry is left while the server lives on (it has the run's environment)
        assert [s for s in survivors(pidfile) if s != f"pid {fs.proc.pid} with the run's environment"] == []
    assert fs.proc.returncode == 0
    return rep, pidfile


def first_failure(rep):
    return next(c for c in rep.checks if c.status == "FAILED")


LANGS = ["c", "py"]
VIAS = ["started", "forked"]


# ----------------------------------------------------------------------------- forks

@pytest.mark.parametrize("lang", LANGS)
@pytest.mark.parametrize("mode,procs", [("fork", 2), ("setsid", 3)])
@pytest.mark.parametrize("via", VIAS)
def test_lingering_children_are_no_finding_and_do_not_survive(via, lang, mode, procs, tmp_path,
                                                               monkeypatch):
    rep, pidfile = run_hostile(lang, mode, tmp_path, monkeypatch, via)
    assert rep.verdict == "VERIFIED", [c.message for c in rep.checks]
    recs = records(pidfile)
    assert len(recs) == procs                       # worker + child (+ grandchild)
    if mode == "setsid":
        assert len({r[2] for r in recs}) == 2       # the grandchild is in a session of its own
    assert survivors(pidfile) == []


@pytest.mark.parametrize("lang", LANGS)
@pytest.mark.parametrize("mode", ["forkcrash", "setsidcrash"])
@pytest.mark.parametrize("via", VIAS)
def test_fork_then_crash_is_a_crash_at_the_point(via, lang, mode, tmp_path, monkeypatch):
    rep, pidfile = run_hostile(lang, mode, tmp_path, monkeypatch, via)
    sc = first_failure(rep)
    assert rep.verdict == "FAILED" and sc.check == "self-consistency"
    assert sc.evidence["user_error"] == "crash" and "SIGSEGV" in sc.message
    assert f"{mode}_sample" in sc.message and "did not return" not in sc.message
    if lang == "c":
        assert sc.where["crash_point"]["u"][0] > 0.99
    assert len(records(pidfile)) >= 2
    assert survivors(pidfile) == []


# ----------------------------------------------------------------------------- limits

@pytest.mark.parametrize("lang", LANGS)
@pytest.mark.parametrize("via", VIAS)
def test_memory_bomb_is_stopped_by_the_limit(via, lang, tmp_path, monkeypatch):
    # The bomb asks for 20 GiB and gives up (NaN, a different finding) after 3 GiB.
    rep, pidfile = run_hostile(lang, "bomb", tmp_path, monkeypatch, via, memory_limit=512)
    sc = first_failure(rep)
    assert rep.verdict == "FAILED" and sc.check == "self-consistency"
    assert "bomb_sample" in sc.message
    if lang == "c":   # malloc returns NULL, the bomb writes through it
        assert sc.evidence["user_error"] == "crash" and "SIGSEGV" in sc.message
        assert "512 MiB" in sc.message and sc.where["crash_point"]["u"][0] > 0.99
    else:
        assert sc.evidence["user_error"] == "exception" and "MemoryError" in sc.message
    assert records(pidfile)
    assert survivors(pidfile) == []


@pytest.mark.parametrize("limit,expected", [(None, MEMORY_LIMIT_MB * 2 ** 20), (700, 700 * 2 ** 20)])
@pytest.mark.parametrize("via", VIAS)
def test_worker_address_space_limit(via, limit, expected, tmp_path, monkeypatch):
    kw = {} if limit is None else {"memory_limit": limit}
    rep, pidfile = run_hostile("py", "limits", tmp_path, monkeypatch, via, **kw)
    assert rep.verdict == "VERIFIED"
    assert int(Path(str(pidfile) + ".limits").read_text()) == expected


def test_memory_limit_default_is_in_help():
    out = cli_each.isval("check-impl", "--help", timeout=120, cwd=ROOT).stdout
    assert "--memory-limit" in out and f"(default {MEMORY_LIMIT_MB})" in " ".join(out.split())


@pytest.mark.parametrize("lang", LANGS)
@pytest.mark.parametrize("via", VIAS)
def test_output_flood_is_cut_at_the_cap(via, lang, tmp_path, monkeypatch):
    rep, pidfile = run_hostile(lang, "flood", tmp_path, monkeypatch, via)
    sc = first_failure(rep)
    assert rep.verdict == "FAILED" and sc.check == "self-consistency"
    assert sc.evidence["user_error"] == "crash" and "flood_sample" in sc.message
    assert f"{OUTPUT_LIMIT_MB} MiB output limit" in sc.message and "truncated" in sc.message
    assert len(sc.message) < 2000                   # the flood is not echoed
    if lang == "c":
        assert sc.where["crash_point"]["u"][0] > 0.99
    assert survivors(pidfile) == []


# ----------------------------------------------------------------------------- killing isval

def _wait_for(cond, what: str, proc=None, limit: float = 120.0, why=lambda: "") -> None:
    """Poll ``cond`` (generous limit: only to avoid hanging the suite)."""
    end = time.monotonic() + limit
    while not cond():
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"check-impl exited ({proc.returncode}) before {what}: "
                        f"{proc.stderr.read()[-2000:] if proc.stderr else ''}")
        if time.monotonic() > end:
            pytest.fail(f"gave up waiting for {what} {why()}")
        time.sleep(0.05)


def _stop(proc: subprocess.Popen) -> None:
    """Kill and reap ``proc`` if it still runs (a test that failed before it ended)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def _wait_until_gone(pidfile, tmp) -> None:
    """Until the run's recorded processes and its temp dirs under ``tmp`` are gone (60 s)."""
    _wait_for(lambda: not survivors(pidfile) and not list(tmp.glob("isval_impl_*")),
              "the run's processes and temp dirs to go", limit=60,
              why=lambda: f"{survivors(pidfile)} {list(tmp.glob('isval_impl_*/*'))}")


def _default_stop_signals() -> None:
    """In the child before exec: SIGINT and SIGTERM at their default dispositions.  A process
    started with SIGINT ignored keeps ignoring it (a shell's background job, and so a test
    run started from one); that is the convention isval follows, so the test sets it."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


@pytest.mark.parametrize("lang,sig", [("c", signal.SIGTERM), ("c", signal.SIGINT),
                                      ("c", signal.SIGKILL), ("py", signal.SIGKILL)])
def test_killing_isval_leaves_no_worker_and_no_temp_dir(lang, sig, tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    pidfile = tmp_path / "pids"
    env = dict(os.environ, TMPDIR=str(tmp), ISVAL_HOSTILE_PIDS=str(pidfile))
    proc = subprocess.Popen(
        [sys.executable, "-m", "isval_sym", "check-impl", SPEC, f"--{lang}",
         str(HOSTILE / f"hostile.{lang}"), "--sample", "hang_sample", "--pdf", "hostile_pdf",
         "--points", "256", "--timeout", "300", "-q"],
        cwd=str(tmp_path), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        preexec_fn=_default_stop_signals)
    try:
        _wait_for(lambda: len(records(pidfile)) >= 3, "the worker's escaping grandchild", proc)
        assert list(tmp.glob("isval_impl_*"))     # the run's temp dir is where we look
        proc.send_signal(sig)
        proc.wait(timeout=120)
    finally:
        _stop(proc)
    _wait_until_gone(pidfile, tmp)
    assert survivors(pidfile) == [] and list(tmp.glob("isval_impl_*")) == []


def test_sweep_removes_only_dead_runs_dirs(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    ns = os.readlink("/proc/self/ns/pid").replace(" ", "_")
    mine = (_stat(os.getpid()) or [])[19]
    dirs = {name: tmp_path / f"isval_impl_{name}" for name in ("dead", "live", "unowned", "reused")}
    for d in dirs.values():
        d.mkdir()
    (dirs["dead"] / "owner").write_text(f"{dead.pid} 1 {ns}\n")
    (dirs["live"] / "owner").write_text(f"{os.getpid()} {mine} {ns}\n")
    (dirs["reused"] / "owner").write_text(f"{os.getpid()} {int(mine) - 1} {ns}\n")  # pid reused
    removed = sweep_workdirs(str(tmp_path))
    assert sorted(removed) == sorted([str(dirs["dead"]), str(dirs["reused"])])
    assert dirs["live"].is_dir() and dirs["unowned"].is_dir()
    assert not dirs["dead"].exists() and not dirs["reused"].exists()


def _zygotes(pidfile: Path) -> list[int]:
    """Processes of the run's fork server (started with its environment): the server and
    what it forked (their command line is the server's)."""
    needle = f"ISVAL_HOSTILE_PIDS={pidfile}".encode()
    found = []
    for name in filter(str.isdigit, os.listdir("/proc")):
        try:
            env = Path(f"/proc/{name}/environ").read_bytes().split(b"\0")
            cmd = Path(f"/proc/{name}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if needle in env and b"zygote" in cmd:
            found.append(int(name))
    return found


def test_killing_a_batch_leaves_no_fork_server_no_worker_and_no_temp_dir(tmp_path):
    """SIGKILL of ``check-impl --manifest`` while a forked worker hangs: the fork server sees
    its socket close, stops the worker's supervisor (which kills the escaped grandchild too),
    removes the work directories, and exits."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    pidfile = tmp_path / "pids"
    manifest = tmp_path / "m.json"
    manifest.write_text(
        '{"implementations": [{"spec": "%s", "py": "%s", "sample": "hang_sample", "pdf": "hostile_pdf", '
        '"points": 256, "timeout": 300}]}' % (SPEC, HOSTILE / "hostile.py"))
    env = dict(os.environ, TMPDIR=str(tmp), ISVAL_HOSTILE_PIDS=str(pidfile))
    proc = subprocess.Popen([sys.executable, "-m", "isval_sym", "check-impl", "--manifest", str(manifest),
                             "--no-cache", "-q"],
                            cwd=str(tmp_path), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        _wait_for(lambda: len(records(pidfile)) >= 3, "the worker's escaping grandchild", proc)
        (zygote,) = [p for p in _zygotes(pidfile) if int((_stat(p) or [0, 0])[1]) == proc.pid]
        worker = records(pidfile)[0][0]
        supervisor = int((_stat(worker) or [0, 0])[1])
        assert int((_stat(supervisor) or [0, 0])[1]) == zygote      # the worker was forked by it
        assert list(tmp.glob("isval_impl_*"))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=120)
    finally:
        _stop(proc)
    _wait_until_gone(pidfile, tmp)
    assert survivors(pidfile) == [] and _zygotes(pidfile) == [] and list(tmp.glob("isval_impl_*")) == []
