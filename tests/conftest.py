"""Shared test fixtures and the ``--fast`` selection.

``library`` is one run of ``isval prove specs/ --json --check-proofs`` for the whole session (with
pytest-xdist, one run shared by every worker through a lock file; its JSON parsed
strictly), read by every test that needs the bundled library's verdicts or its JSON.
The slow items run first (longest first packs xdist's workers better).  ``pytest
--fast`` skips the tests marked ``slow``; the full suite (CI, README) runs them.

The session writes bytecode caches even where ``PYTHONDONTWRITEBYTECODE`` is set (the xdist
workers and the few hundred interpreters the tests start inherit this environment): without
them every one of those interpreters compiles this package, and pytest re-rewrites the
assertions of every plugin it loads, from source (about 0.3 s and 1.7 s per interpreter).
"""
from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]

os.environ.pop("PYTHONDONTWRITEBYTECODE", None)   # for the interpreters started from here on
sys.dont_write_bytecode = False


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--fast", action="store_true",
                     help="skip the tests marked slow (a quick selection for development)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The slow (long) items first, each group in collection order: with pytest-xdist's
    work stealing (pyproject's addopts) the short ones then fill in, so the workers finish
    together instead of one waiting for a long item collected last."""
    items.sort(key=lambda item: "slow" not in item.keywords)
    if not config.getoption("--fast"):
        return
    skip = pytest.mark.skip(reason="slow (the full suite runs it; drop --fast)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def _no_constant(name: str) -> None:
    raise ValueError(f"non-standard JSON constant {name} in the library's --json output")


def _prove_library() -> dict[str, Any]:
    res = subprocess.run([sys.executable, "-m", "isval_sym", "prove", "specs", "--json", "--quiet", "--check-proofs"],
                         cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert res.returncode in (0, 1), res.stderr
    doc = json.loads(res.stdout, parse_constant=_no_constant)     # strict JSON: no bare NaN/Infinity
    doc["_returncode"] = res.returncode
    doc["_stderr"] = res.stderr
    return doc


def session_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory shared by every xdist worker of this session (the base temp without xdist)."""
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent          # the directory every xdist worker's base temp lives in
    return shared


@pytest.fixture(scope="session")
def library(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``isval prove specs/ --json --check-proofs`` (every bundled spec, each certificate
    replayed: a missing, stale or failing one makes the exit status 1), once per session."""
    shared = session_dir(tmp_path_factory)
    cache = shared / "library.json"
    with open(shared / "library.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if cache.exists():
            return json.loads(cache.read_text())
        doc = _prove_library()
        cache.write_text(json.dumps(doc))
        return doc


@pytest.fixture(scope="session")
def library_reports(library: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The library's reports by spec path relative to the repository (e.g. ``specs/beckmann.yaml``)."""
    return {r["path"]: r for r in library["results"]}
