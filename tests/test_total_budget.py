"""``isval prove --timeout S`` bounds the whole run per spec: numeric checks (lambdify,
printing, numpy, mpmath re-evaluation) get fixed CPU slices with a wall-clock backstop, and a
check that cannot finish in its slice is UNKNOWN, saying what was done."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from isval_sym import certificate, deadline
from isval_sym.budget import WALL_FACTOR, Budget, run_limited
from isval_sym.derive import derive
from isval_sym.prove import (NUMERIC_FACTOR, NUMERIC_FLOOR, NUMERIC_SLICES, REPLAY_FACTOR, REPLAY_FLOOR, ProveOptions,
                             prove_path, prove_spec, replay_cpu, total_bound)
from isval_sym.model import SpecReport
from isval_sym.results import Status
from isval_sym.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def test_deadline_returns_the_value_within_the_limits() -> None:
    value, use = deadline.run(lambda: 41 + 1, cpu_s=5.0, wall_s=5.0)
    assert value == 42 and use.ended_by is None and use.limited


def test_deadline_stops_a_cpu_bound_loop() -> None:
    def spin() -> int:
        while True:
            pass
    value, use = deadline.run(spin, cpu_s=0.05, wall_s=30.0)
    assert value is None and use.ended_by == "cpu time"


def test_deadline_discards_a_value_computed_past_a_lost_signal() -> None:
    """The timer's exception can be lost (Python ignores an exception raised in a finaliser);
    a value measured past the CPU limit is discarded all the same."""
    def swallow_then_finish() -> int:
        t0 = time.process_time()
        while time.process_time() - t0 < 0.3:
            try:
                while time.process_time() - t0 < 0.3:
                    pass
            except deadline.OutOfTime:   # as if it had landed in a __del__
                pass
        return 42
    value, use = deadline.run(swallow_then_finish, cpu_s=0.05, wall_s=30.0)
    assert value is None and use.ended_by == "cpu time" and use.cpu >= 0.3


def _burn_cpu(seconds: float) -> str:
    t0 = time.process_time()
    while time.process_time() - t0 < seconds:
        pass
    return "finished"


def test_deadline_gives_work_still_using_cpu_more_wall_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """0.15 CPU seconds cannot fit in 0.1 s of wall clock: the work finishes only because the
    backstop is re-armed while it keeps using CPU (EXTEND_FACTOR raised past any load)."""
    monkeypatch.setattr(deadline, "EXTEND_FACTOR", 40.0)
    value, use = deadline.run(lambda: _burn_cpu(0.15), cpu_s=30.0, wall_s=0.1)
    assert (value, use.ended_by) == ("finished", None) and use.wall > 0.1
    assert 0 < use.extended <= use.wall - 0.1 + 0.05 and use.to_json()["seconds"]["extended"] > 0   # named


def test_deadline_gives_a_sleeper_no_extension(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(deadline, "EXTEND_FACTOR", 40.0)
    value, use = deadline.run(lambda: time.sleep(2.0) or "finished", cpu_s=30.0, wall_s=0.1)
    assert (value, use.ended_by) == (None, "wall clock") and use.extended == 0.0


def test_deadline_wall_clock_backstop_stops_a_sleeper() -> None:
    value, use = deadline.run(lambda: time.sleep(30), cpu_s=30.0, wall_s=0.05)
    assert value is None and use.ended_by == "wall clock"


def test_deadline_leaves_no_timer_armed_whenever_its_limits_fire() -> None:
    """Limits of microseconds fire anywhere in ``run``, its teardown included: no timer may be
    left armed afterwards (its signal, the handler restored to the default, would end the
    process: an xdist worker crashed so), and no OutOfTime escapes.  Before the teardown
    ignored late handlers, about one run in five left a timer armed here."""
    def work() -> int:
        return sum(range(200))
    ends = set()
    for i in range(3000):
        value, use = deadline.run(work, 1e-5 * (1 + i % 7), 1e-5 * (1 + i % 5))
        ends.add(use.ended_by)
        armed = (signal.getitimer(signal.ITIMER_REAL)[0], signal.getitimer(signal.ITIMER_PROF)[0])
        assert armed == (0.0, 0.0), (i, use.ended_by)
    assert {None, "wall clock"} <= ends      # both ways of ending were exercised


def test_deadline_zero_budget_runs_nothing() -> None:
    ran = []
    value, use = deadline.run(lambda: ran.append(1), cpu_s=0.0, wall_s=1.0)
    assert value is None and not ran and use.ended_by == "cpu time"


def test_total_bound_is_stated_in_parts() -> None:
    b = total_bound(8.0)
    assert b["total"] == b["load"] + b["symbolic"] + b["replay_wall"] + b["numeric_wall"]
    # work still using CPU at its backstop may be given EXTEND_FACTOR x that
    assert b["hard_total"] == pytest.approx(deadline.EXTEND_FACTOR * b["total"])
    assert b["numeric_cpu"] == NUMERIC_FACTOR * 8.0
    # certificate replays are inside the bound: a CPU limit, and its wall backstop counted
    assert b["replay_cpu"] == replay_cpu(8.0) == max(REPLAY_FLOOR, REPLAY_FACTOR * 8.0)
    assert b["replay_wall"] == certificate.replay_wall(b["replay_cpu"]) == WALL_FACTOR * b["replay_cpu"]
    assert total_bound(100.0)["replay_cpu"] == REPLAY_FACTOR * 100.0
    assert total_bound(0.0)["numeric_cpu"] == NUMERIC_FLOOR          # --timeout 0 still runs numerics
    assert sum(NUMERIC_SLICES.values()) == pytest.approx(1.0)
    # the search is --timeout CPU seconds, with a wall backstop of WALL_FACTOR x that
    assert b["symbolic_cpu"] == 8.0 and b["symbolic"] == WALL_FACTOR * 8.0
    # on a busy machine every wall-clock backstop stretches; no CPU limit does
    b2 = total_bound(8.0, stretch=2.0)
    assert (b2["load"], b2["symbolic"], b2["replay_wall"], b2["numeric_wall"]) == \
        (2 * b["load"], 2 * b["symbolic"], 2 * b["replay_wall"], 2 * b["numeric_wall"])
    assert (b2["symbolic_cpu"], b2["replay_cpu"], b2["numeric_cpu"]) == (b["symbolic_cpu"], b["replay_cpu"], b["numeric_cpu"])


def test_contention_is_runnable_processes_per_core_clipped(monkeypatch: pytest.MonkeyPatch) -> None:
    cores = os.cpu_count() or 1
    monkeypatch.setattr(deadline, "_runnable", lambda: 0.0)
    monkeypatch.setattr(deadline.os, "getloadavg", lambda: (0.1, 0.1, 0.1))
    assert deadline.contention() == 1.0                      # idle: backstops as stated
    monkeypatch.setattr(deadline.os, "getloadavg", lambda: (3.0 * cores, 0.0, 0.0))
    assert deadline.contention() == pytest.approx(3.0)
    monkeypatch.setattr(deadline, "_runnable", lambda: 5.0 * cores)   # a burst the 1-min average lags behind
    assert deadline.contention() == pytest.approx(5.0)
    monkeypatch.setattr(deadline.os, "getloadavg", lambda: (1e6, 0.0, 0.0))
    assert deadline.contention() == deadline.MAX_STRETCH      # bounded, so the total bound is too


def test_numeric_backstop_stretches_with_contention_and_the_cpu_limit_does_not(monkeypatch: pytest.MonkeyPatch) -> None:
    """Other jobs slowing a numeric slice must not end it (the verdict would depend on load):
    its wall backstop is WALL_FACTOR x CPU x contention, its CPU limit unchanged."""
    spec = load_spec(str(ROOT / "specs" / "cosine_hemisphere.yaml"))
    monkeypatch.setattr(deadline, "contention", lambda: 5.0)
    rep = prove_spec(spec, ProveOptions(points=1024, coverage_points=256, proofs="off", timeout=0.0))
    b = next(c for c in rep.checks if c.check == "identity").evidence["budget"]
    assert b["seconds"]["contention"] == 5.0
    assert b["cpu_limit_s"] == pytest.approx(NUMERIC_SLICES["identity"] * NUMERIC_FLOOR, rel=1e-3)
    assert b["wall_limit_s"] == pytest.approx(WALL_FACTOR * b["cpu_limit_s"], rel=1e-3)   # stated; armed x 5


def test_run_arms_the_stretched_wall_clock() -> None:
    """A sleeper (no CPU used) is still ended by the wall backstop, at wall_s x stretch."""
    value, use = deadline.run(lambda: time.sleep(30) or "finished", cpu_s=60.0, wall_s=0.1, stretch=3.0)
    assert value is None and use.ended_by == "wall clock"
    assert use.wall >= 0.3                       # a timer never fires early: the armed limit was 0.1 x 3
    assert use.to_json()["wall_limit_s"] == 0.1 and use.to_json()["seconds"]["contention"] == 3.0


def test_unused_symbolic_cpu_carries_to_the_next_step_and_the_total_stays_the_timeout() -> None:
    """SLICES in the order identity, sign, inverse, normalisation: a step gets its slice plus
    what the steps before it left; a step that used its whole budget leaves nothing."""
    from isval_sym.prove import SLICES, ProveContext
    from isval_sym.results import CheckName
    spec = load_spec(str(ROOT / "specs" / "cosine_hemisphere.yaml"))
    ctx = ProveContext(spec, derive(spec), ProveOptions(timeout=2.0), certificate.Session(spec, "off"))
    totals: list[float] = []
    ctx.symbolic(CheckName.IDENTITY, lambda b: totals.append(b.total))             # uses nothing
    ctx.symbolic(CheckName.SIGN, lambda b: totals.append(b.total) or _burn_cpu(b.total + 0.05))   # uses all
    ctx.symbolic(CheckName.INVERSE, lambda b: totals.append(b.total))
    assert totals[0] == pytest.approx(2.0 * SLICES[CheckName.IDENTITY])
    assert totals[1] == pytest.approx(2.0 * (SLICES[CheckName.IDENTITY] + SLICES[CheckName.SIGN]), abs=0.05)
    assert totals[2] == pytest.approx(2.0 * SLICES[CheckName.INVERSE])              # nothing carried
    assert sum(SLICES.values()) == pytest.approx(1.0)


def test_numeric_checks_out_of_budget_are_unknown_with_what_was_done() -> None:
    spec = load_spec(str(ROOT / "specs" / "cosine_hemisphere.yaml"))
    rep = prove_spec(spec, ProveOptions(timeout=1e-4, proofs="off", numeric_floor=0.0))
    st = {c.check: c for c in rep.checks}
    assert rep.verdict == "UNKNOWN"
    ident = st["identity"]
    assert ident.status == "UNKNOWN" and "numeric budget" in ident.message
    assert ident.evidence["budget"]["cpu_limit_s"] == pytest.approx(NUMERIC_SLICES["identity"] * NUMERIC_FACTOR * 1e-4, rel=1e-3)
    assert ident.evidence["budget"]["ended_by"] in ("cpu time", "wall clock")
    assert all(c.status != "FAILED" for c in rep.checks)          # running out of time is no finding


def test_numeric_checks_in_budget_report_it() -> None:
    spec = load_spec(str(ROOT / "specs" / "cosine_hemisphere.yaml"))
    rep = prove_spec(spec, ProveOptions(points=1024, coverage_points=256))
    ident = next(c for c in rep.checks if c.check == "identity")
    conf = ident.evidence["numeric_confirmation"]
    assert conf["status"] == "VERIFIED" and conf["budget"]["ended_by"] is None
    assert conf["budget"]["cpu_limit_s"] == pytest.approx(NUMERIC_SLICES["identity"] * NUMERIC_FACTOR * 8.0, rel=1e-3)


@pytest.mark.slow
def test_many_let_spec_answers_within_its_budget() -> None:
    """Visible-normal GGX with 28 lets (its Jacobian ratio is large): a verdict arrives under
    --timeout 8 and every numeric check names its slice (timings: benchmarks/bench_normalisation.py)."""
    rep = prove_path(str(ROOT / "tests" / "specs_budget" / "vndf_ggx_many_lets.yaml"),
                     ProveOptions(timeout=8.0, proofs="off"))
    assert rep.error is None, rep.error
    assert rep.verdict in ("VERIFIED", "UNKNOWN", "PROVED")
    budgets = [c.evidence.get("budget") or c.evidence.get("numeric_confirmation", {}).get("budget")
               for c in rep.checks if c.method != "qmc (via identity ratio)" and not c.method.startswith("symbolic")]
    assert budgets and all(b is not None and b["timeout"] == 8.0 for b in budgets)


# ---------------------------------------------------------------- certificate replays in the bound

def _certified(name: str = "cosine_hemisphere") -> tuple:
    spec = load_spec(str(ROOT / "specs" / f"{name}.yaml"))
    doc = certificate.load(certificate.path_for(spec))
    assert doc is not None and doc["key"] == certificate.key(spec)
    return spec, derive(spec), doc["checks"]


def test_replays_record_their_limits() -> None:
    """Every replayed check names the replay child's limits, which are those of total_bound."""
    spec = load_spec(str(ROOT / "specs" / "cosine_hemisphere.yaml"))
    rep = prove_spec(spec, ProveOptions(points=1024, coverage_points=256))
    replayed = [c for c in rep.checks if c.evidence.get("certificate") == certificate.REPLAYED]
    assert {c.check for c in replayed} == {"identity", "sign", "normalisation", "inverse"}
    for c in replayed:
        b = c.evidence["replay_budget"]
        assert b["cpu_limit_s"] == total_bound(8.0)["replay_cpu"]
        # the stated (idle) backstop; the one armed was stretched by the machine's contention
        assert b["wall_limit_s"] == total_bound(8.0)["replay_wall"]
        assert b["seconds"]["contention"] >= 1.0
        assert b["ended_by"] is None and c.status == "PROVED"


def test_replay_over_its_cpu_limit_is_unknown_and_loud() -> None:
    """A replay child that runs out of CPU time proves nothing: each recorded check is UNKNOWN,
    'certificate failed to replay ... (CPU limit)', with the limit recorded."""
    spec, deriv, recorded = _certified()
    out = certificate.replay_all(spec, deriv, recorded, cpu_s=1e-3)
    assert set(out) == set(recorded)
    for res in out.values():
        assert res.status == "UNKNOWN"
        assert res.message.startswith("certificate failed to replay") and "(CPU limit)" in res.message
        assert res.evidence["replay_budget"]["ended_by"] == "CPU limit"
        assert res.evidence["replay_budget"]["cpu_limit_s"] == 1e-3


def test_a_check_finished_past_the_replay_cpu_limit_does_not_count(monkeypatch) -> None:
    """The limit's signal can arrive some milliseconds late (a timer tick, a bytecode boundary,
    a loaded machine: one CI run got a PROVED from a 1 ms replay child).  Simulated here by a
    deadline that never fires: a check that finished past ``cpu_s`` of CPU time is not kept."""
    from isval_sym.symbolic import core
    spec, deriv, recorded = _certified()
    real = deadline.run
    monkeypatch.setattr(core, "INLINE", core.INLINE)      # the job sets it, in this process here
    monkeypatch.setattr(deadline, "run", lambda fn, cpu_s, wall_s, stretch=1.0: real(fn, 600.0, 600.0))
    done, ended, used = certificate._replay_all_job(spec, deriv, recorded, 1e-3, 60.0)
    assert (done, ended) == ({}, "cpu time") and used > 1e-3


def test_session_over_its_cpu_limit_never_proves() -> None:
    spec, deriv, _ = _certified()
    s = certificate.Session(spec, "use", cpu_limit=1e-3, deriv=deriv)
    res = [s.prove_identity(spec, deriv, Budget(0.0)), s.prove_sign(spec, deriv, Budget(0.0)),
           s.prove_normalisation(spec, Budget(0.0)), s.prove_inverse(spec, Budget(0.0))]
    assert all(r is not None and r.status == "UNKNOWN" and "(CPU limit)" in r.message for r in res), \
        [(r.status, r.message) for r in res if r is not None]
    assert all(r.evidence["certificate"] == certificate.FAILED for r in res if r is not None)
    rep = s.finish(SpecReport(path=spec.path, name=spec.name, verdict=Status.UNKNOWN, assumptions=[],
                              checks=[r for r in res if r is not None]))
    (line,) = certificate.problems([rep])                     # loud: --check-proofs and prove list it
    assert line.count(certificate.FAILED) == 4


def _spin() -> None:
    while True:
        pass


def test_kernel_cpu_limit_ends_a_child_that_ignores_its_timer() -> None:
    """The replay child's backstop: RLIMIT_CPU ends a child whatever it runs, reported as 'cpu'."""
    assert run_limited(_spin, timeout=120.0, cpu_limit=0.5) == ("cpu", None)
