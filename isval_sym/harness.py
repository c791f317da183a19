"""Ship the header-only C check harness ``isval_check.h`` to a user's test suite.

The header (package data ``isval_sym/data/isval_check.h``) checks, inside the
user's own C/C++ tests, the identity sqrt(det JᵀJ)·w(T(u))·pdf(T(u)) = p_in(u) with
the same finite-difference method as :mod:`isval_sym.fd`, probes the input cube's
edges where check-impl does (u_k in {0, 1/8, ..., 7/8, U_HI}, one or more at an edge;
U_HI the largest value below 1 in the precision) with
check-impl's classes and bounds (:mod:`isval_sym.precision`: NaN/Inf or a NaN/negative
pdf FAILED, a sample off the support by at most 8·sqrt(eps) a warning), and prints the
precision model with check-impl's field names; ``isval gen --harness DIR`` copies it out
with :func:`write_harness`.  Overview: docs/harness.md.
"""
from __future__ import annotations

from importlib import resources

from .safewrite import write_tree

HEADER = "isval_check.h"
MIXTURE_HEADER = "isval_check_mixture.h"   # mixture mode: per-branch checks of a multi-lobe sampler


def harness_path() -> str:
    """Filesystem path of the bundled ``isval_check.h``."""
    ref = resources.files("isval_sym") / "data" / HEADER
    with resources.as_file(ref) as path:
        return str(path)


def write_harness(directory: str) -> str:
    """Copy ``isval_check.h`` and its mixture mode ``isval_check_mixture.h`` into ``directory``
    (created if needed; links refused, see ``safewrite``); return the path of ``isval_check.h``."""
    data = {h: (resources.files("isval_sym") / "data" / h).read_bytes() for h in (HEADER, MIXTURE_HEADER)}
    paths = write_tree(directory, data, "--harness")
    return next(p for p in paths if p.endswith(HEADER))
