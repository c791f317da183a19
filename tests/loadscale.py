"""Search budgets for tests that assert a symbolic search *succeeds*.

A proof found is checked the same however long the search took, so the budget a test
gives a search decides only whether the proof is found in time, never whether it is
right.  On a busy machine every strategy runs slower; a test that asserts PROVED from a
fresh search (no certificate) therefore scales its budget by how loaded the machine is
now, so the suite gives the same results idle and under load.  Tests that assert a search
does *not* finish within a small budget keep fixed budgets.
"""
from __future__ import annotations

import os

from isval_sym.budget import Budget

MAX_FACTOR = 8.0


def factor() -> float:
    """How many times slower than idle a CPU-bound child runs now: the 1-minute load
    average per core, clipped to [1, MAX_FACTOR]."""
    try:
        per_core = os.getloadavg()[0] / (os.cpu_count() or 1)
    except OSError:
        per_core = 1.0
    return min(MAX_FACTOR, max(1.0, per_core))


def budget(seconds: float) -> Budget:
    """``Budget(seconds)`` with its total and every strategy cap scaled by :func:`factor`."""
    k = factor()
    return Budget(seconds * k, scale=k)


def timeout(seconds: float) -> float:
    """A ``--timeout`` (ProveOptions.timeout) scaled by :func:`factor`; prove scales its
    strategy caps with the timeout itself."""
    return seconds * factor()
