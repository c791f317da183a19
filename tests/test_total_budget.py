"""``isval prove --timeout S`` bounds the whole run per spec: numeric checks (lambdify,
printing, numpy, mpmath re-evaluation) get fixed CPU slices with a wall-clock backstop, and a
check that cannot finish in its slice is UNKNOWN, saying what was done."""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from isval_sym import deadline
from isval_sym.prove import NUMERIC_FACTOR, NUMERIC_FLOOR, NUMERIC_SLICES, ProveOptions, prove_path, prove_spec, total_bound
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


def test_deadline_wall_clock_backstop_stops_a_sleeper() -> None:
    value, use = deadline.run(lambda: time.sleep(30), cpu_s=30.0, wall_s=0.05)
    assert value is None and use.ended_by == "wall clock"


def test_deadline_zero_budget_runs_nothing() -> None:
    ran = []
    value, use = deadline.run(lambda: ran.append(1), cpu_s=0.0, wall_s=1.0)
    assert value is None and not ran and use.ended_by == "cpu time"


def test_total_bound_is_stated_in_parts() -> None:
    b = total_bound(8.0)
    assert b["total"] == b["load"] + b["symbolic"] + b["numeric_wall"]
    assert b["numeric_cpu"] == NUMERIC_FACTOR * 8.0
    assert total_bound(0.0)["numeric_cpu"] == NUMERIC_FLOOR          # --timeout 0 still runs numerics
    assert sum(NUMERIC_SLICES.values()) == pytest.approx(1.0)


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
