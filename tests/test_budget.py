"""budget.run_limited enforces wall-clock limits by killing a forked child."""
from __future__ import annotations

import multiprocessing as mp
import os
import time

import pytest
import sympy as sp

from isval_sym.budget import Budget, run_limited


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


def test_budget_slices_never_exceed_remaining() -> None:
    b = Budget(0.3)
    assert 0 < b.remaining() <= 0.3
    s = b.slice(10.0)
    assert s <= 0.3 and s >= b.remaining()  # never beyond what was left when asked
    assert b.slice(0.1) == pytest.approx(0.1)
    time.sleep(0.35)
    assert b.remaining() == 0.0 and b.slice(1.0) == 0.0 and b.expired()


def test_budget_bounds_a_sequence_of_stalls() -> None:
    b = Budget(0.6)
    given = []
    for _ in range(5):
        given.append(b.slice(0.25))
        assert run_limited(_spin, timeout=given[-1]) == ("timeout", None)
    assert sum(given) <= 0.6   # the slices handed out never add up to more than the budget
    assert b.expired()
