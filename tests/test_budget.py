"""budget.run_limited enforces CPU and wall-clock limits by killing a forked child; a Budget
counts CPU seconds, with a wall-clock backstop."""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time

import pytest
import sympy as sp

from isval_sym import deadline
from isval_sym.budget import WALL_FACTOR, Budget, run_limited


def _spin() -> None:
    while True:
        pass


def _boom() -> None:
    raise ValueError("bad input 42")


def _pid() -> int:
    return os.getpid()


def test_ok_value_roundtrip() -> None:
    x = sp.Symbol("x", positive=True)
    st, val = run_limited(sp.cancel, (x ** 2 - 1) / (x - 1), timeout=5.0)
    assert st == "ok"
    assert val == x + 1


def test_runs_in_a_child_process() -> None:
    st, pid = run_limited(_pid, timeout=5.0)
    assert st == "ok" and pid != os.getpid()


def test_error_is_reported_with_type_and_message() -> None:
    assert run_limited(_boom, timeout=5.0) == ("error", "ValueError: bad input 42")


def test_unpicklable_result_is_an_error() -> None:
    st, msg = run_limited(lambda: (lambda: 1), timeout=5.0)
    assert st == "error" and "picklable" in msg


def test_while_true_child_is_killed_within_margin() -> None:
    st, val = run_limited(_spin, timeout=0.5)   # returns at all only because the child is killed
    assert (st, val) == ("timeout", None)
    assert mp.active_children() == []  # killed and reaped


def test_sympy_stall_is_killed() -> None:
    x = sp.Symbol("x")
    st, _ = run_limited(sp.expand, (x + sp.sin(x) + sp.cos(x) + sp.exp(x) + 1) ** 400, timeout=0.4)
    assert st == "timeout"
    assert mp.active_children() == []


def test_zero_timeout_does_not_run() -> None:
    assert run_limited(_spin, timeout=0.0) == ("timeout", None)


def _burn(seconds: float) -> None:
    t0 = time.process_time()
    while time.process_time() - t0 < seconds:
        pass


def _sleep(seconds: float) -> None:
    time.sleep(seconds)


def test_budget_slices_never_exceed_remaining() -> None:
    b = Budget(0.3)
    assert 0 < b.remaining() <= 0.3
    s = b.slice(10.0)
    assert s <= 0.3 and s >= b.remaining()  # never beyond what was left when asked
    assert b.slice(0.1) == pytest.approx(0.1, abs=0.01)
    _burn(0.35)   # CPU seconds of this process count against the budget
    assert b.remaining() == 0.0 and b.slice(1.0) == 0.0 and b.expired()


def test_a_child_cpu_time_counts_against_the_budget_and_sleep_does_not() -> None:
    b = Budget(5.0)
    assert run_limited(_burn, 0.5, timeout=20.0) == ("ok", None)
    assert 0.45 <= b.elapsed()                      # the reaped child's CPU seconds
    before = b.elapsed()
    assert run_limited(_sleep, 0.3, timeout=20.0) == ("ok", None)
    assert b.elapsed() - before < 0.25             # a child that sleeps uses (almost) no CPU


def test_a_child_still_using_cpu_at_its_wall_timeout_is_ended_by_its_cpu_limit(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """0.25 CPU seconds cannot fit in 0.2 s of wall clock: only the extension for a child that
    keeps using CPU lets the CPU limit, not the wall clock, end it (EXTEND_FACTOR raised so the
    extension outlasts any load)."""
    monkeypatch.setattr(deadline, "EXTEND_FACTOR", 40.0)
    assert run_limited(_spin, timeout=0.2, cpu_limit=0.25) == ("cpu", None)
    assert mp.active_children() == []


def test_a_sleeping_child_gets_no_extension(monkeypatch: pytest.MonkeyPatch) -> None:
    """A child that uses no CPU past its timeout is ended there: had it been waited for, it
    would have woken after 3 s and returned ("ok", None)."""
    monkeypatch.setattr(deadline, "EXTEND_FACTOR", 40.0)
    assert run_limited(_sleep, 3.0, timeout=0.2, cpu_limit=5.0) == ("timeout", None)


def test_without_a_cpu_limit_the_wall_timeout_is_final(monkeypatch: pytest.MonkeyPatch) -> None:
    """No CPU limit, no extension: a busy child needing 1 s is ended at 0.2 s."""
    monkeypatch.setattr(deadline, "EXTEND_FACTOR", 40.0)
    assert run_limited(_burn, 1.0, timeout=0.2) == ("timeout", None)


def test_budget_bounds_a_sequence_of_cpu_bound_stalls() -> None:
    b = Budget(0.6)
    given = []
    for _ in range(5):
        given.append(b.slice(0.25))
        if given[-1] <= 0:
            break
        assert run_limited(_spin, timeout=b.backstop(given[-1]), cpu_limit=given[-1]) == ("cpu", None)
    assert sum(given) <= 0.6 + 0.1   # the slices handed out never add up to more than the budget
    assert b.expired()


def test_a_small_cpu_limit_is_not_cut_short_by_the_child_starting_late() -> None:
    """A backstop of a few milliseconds (3 x a small CPU limit) can pass before a forked child
    runs at all; the child still ends by its CPU limit (once a flake of the test above)."""
    for _ in range(3):
        assert run_limited(_spin, timeout=0.001, cpu_limit=0.004) == ("cpu", None)


def _late(seconds: float) -> str:
    """A job whose limit's signal never comes (the timer disarmed): it finishes past its limit."""
    signal.setitimer(signal.ITIMER_PROF, 0)
    _burn(seconds)
    return "done"


def test_a_result_finished_past_the_cpu_limit_does_not_count() -> None:
    """The signal comes at a timer tick, later on a busy machine; a job that finishes in that
    gap is ended by its limit all the same, so what counts depends on CPU, not on delivery."""
    assert run_limited(_late, 0.4, timeout=20.0, cpu_limit=0.2) == ("cpu", None)
    assert run_limited(_late, 0.05, timeout=20.0, cpu_limit=0.5) == ("ok", "done")
    assert run_limited(_late, 0.3, timeout=20.0) == ("ok", "done")        # no limit: no check


def test_a_cpu_limit_below_a_second_ends_the_child_at_that_limit() -> None:
    """ITIMER_PROF ends the child at its CPU limit, not at RLIMIT_CPU's whole second."""
    b = Budget(10.0)
    assert run_limited(_spin, timeout=20.0, cpu_limit=0.2) == ("cpu", None)
    assert 0.15 <= b.elapsed() < 0.7


def test_a_sleeping_child_is_ended_by_its_wall_backstop_and_spends_its_slice() -> None:
    """A child that stops using CPU never reaches its CPU limit: its wall backstop ends it, and
    it is charged its whole slice, so a budget of 0.2 s in slices of 0.1 s is spent by two such
    children (a third only if rusage rounding left a sliver), each within its own backstop."""
    b = Budget(0.2)
    rounds = 0
    while b.remaining() > 0:
        cpu = b.slice(0.1)
        wall = b.backstop(cpu)
        t0 = time.monotonic()
        assert run_limited(_sleep, 60.0, timeout=wall, cpu_limit=cpu) == ("timeout", None)
        assert time.monotonic() - t0 <= wall + 1.0    # no extension: it used no CPU
        rounds += 1
        assert rounds <= 3
    assert b.expired() and b.wall_left() > 0    # spent by the charges, not by the wall clock


def test_wall_clock_passing_while_nothing_stalls_does_not_spend_the_budget() -> None:
    """The wall clock running on (here: this process sleeping past WALL_FACTOR x the budget, as
    when other jobs take the cores) leaves the CPU allowance intact: a later slice is as large,
    and its child is still ended by its CPU limit."""
    b = Budget(0.3)
    time.sleep(WALL_FACTOR * 0.3 * 1.2)
    assert b.slice(0.25) == pytest.approx(0.25, abs=0.02)
    assert run_limited(_spin, timeout=b.backstop(0.25), cpu_limit=0.25) == ("cpu", None)
