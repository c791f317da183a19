"""Ship the header-only C check harness ``isval_check.h`` to a user's test suite.

The header (package data ``isval_sym/data/isval_check.h``) checks, inside the
user's own C/C++ tests, the identity sqrt(det JᵀJ)·w(T(u))·pdf(T(u)) = p_in(u) with
the same finite-difference method as :mod:`isval_sym.fd`; ``isval gen --harness
DIR`` copies it out with :func:`write_harness`.
"""
from __future__ import annotations

from importlib import resources

from .safewrite import write_tree

HEADER = "isval_check.h"


def harness_path() -> str:
    """Filesystem path of the bundled ``isval_check.h``."""
    ref = resources.files("isval_sym") / "data" / HEADER
    with resources.as_file(ref) as path:
        return str(path)


def write_harness(directory: str) -> str:
    """Copy ``isval_check.h`` into ``directory`` (created if needed; links refused, see
    ``safewrite``); return the new path."""
    data = (resources.files("isval_sym") / "data" / HEADER).read_bytes()
    return write_tree(directory, {HEADER: data}, "--harness")[0]
