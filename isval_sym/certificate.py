"""Proof certificates: how a symbolic check was proved, recorded so that it can be replayed.

A certificate ``<spec dir>/.proofs/<spec stem>.json`` holds, per PROVED symbolic check
(identity, sign, normalisation, inverse), the deterministic steps that proved it: the
form and, per branch, the condition and the one strategy/variant that reduced the
residual to 0 (or the ratio to 1); per quantity and branch the sign method; the
integration coordinates and the integral (srepr); per (cell, input) the step of each
piece.  It is keyed by ``spec_hash`` (sha256 of an argument-order-free srepr of the parsed spec's
expressions and ranges, not of the file bytes), the isval version and sympy's version.

Replay rule: a certificate is only ever a hint of *which* step to run.  Replay
recomputes every residual, branch, cell and integral from the spec itself, runs the
recorded step on it (no search), and says PROVED
only if that computation gives the literal 0 / 1 again and the recomputed structure
(branch conditions, cells, coordinates, integral) equals the recorded one.  A replay
that does not reproduce is UNKNOWN with "certificate failed to replay" (never a silent
PROVED, and no search behind it); a missing or stale certificate means the normal search.

All recorded checks of one spec replay in one forked child (:func:`replay_all`): one fork,
one derivation of the residuals' context, a warm sympy cache from check to check.  The child
has a CPU-time limit (``cpu_s``: an interval timer on its own CPU time, and RLIMIT_CPU one
second above it as the kernel's backstop), which does not depend on how busy the machine
is, and a wall-clock backstop of ``WALL_FACTOR`` x that (at least ``WALL_MIN_S``); both are part of
``prove.total_bound``.  A check the child did not finish within them is UNKNOWN,
"certificate failed to replay: ... (CPU limit)" or "(wall clock)", never PROVED.

A matching certificate fixes the whole symbolic outcome: a check it does not record was
not proved when it was written, so it is not searched again (UNKNOWN, and the numeric
checks decide).  The verdict then no longer depends on how fast the machine is;
``--write-proofs`` or ``--no-proofs`` search again.

:class:`Session` is a drop-in for the four ``symbolic.prove_*`` functions of one spec.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from typing import Any, Optional

import sympy as sp

from . import __version__, deadline, symbolic
from .budget import WALL_FACTOR, Budget, run_limited
from .derive import Derivation, derive
from .model import CheckResult, Spec, SpecReport
from .results import NOT_RECORDED, CheckName, Status
from .symbolic import core

FORMAT = "isval-proof-certificate/1"
REPLAY_CPU_S = 30.0
"""CPU seconds of one spec's replay child at the default ``--timeout`` (``prove.replay_cpu``);
the largest bundled replay needs about 5."""
WALL_MIN_S = 10.0
"""Wall-clock backstop of the replay child: max(``budget.WALL_FACTOR`` x its CPU seconds, WALL_MIN_S)
(a shared machine; ``replay_wall``)."""


def replay_wall(cpu_s: float) -> float:
    """The wall-clock backstop of a replay child given ``cpu_s`` CPU seconds."""
    return max(WALL_FACTOR * cpu_s, WALL_MIN_S)


REPLAY_LIMIT_S = replay_wall(REPLAY_CPU_S)   # the wall backstop at the default limit
CHECKS = ("identity", "sign", "normalisation", "inverse")

# evidence["certificate"] states
REPLAYED, FAILED, MISSING, STALE = "replayed", "failed to replay", "missing", "stale"   # and results.NOT_RECORDED


_UNORDERED = (sp.Add, sp.Mul, sp.And, sp.Or, sp.Max, sp.Min)


def canonical(expr: Any) -> str:
    """A text of ``expr`` that does not depend on the order of its commutative arguments.

    ``srepr`` prints ``.args`` in the order the object was first built with: sympy's cache
    returns an equal object built earlier in the process, so ``srepr`` of one spec differs
    with what the process did before.  Sorting the argument texts of Add, Mul, And, Or,
    Max and Min removes that (the other heads keep their order, which is meaningful).  A
    symbol prints its name and its full set of deduced assumptions: ``Symbol('g',
    positive=True)`` and ``Symbol('g', real=True, positive=True)`` are one symbol, and the
    cache returns whichever was built first."""
    if expr is None:
        return "None"
    if isinstance(expr, (tuple, list)):
        return "(" + ",".join(canonical(e) for e in expr) + ")"
    if not isinstance(expr, sp.Basic):
        return repr(expr)
    if isinstance(expr, sp.Symbol):   # equal symbols may print their assumptions differently
        facts = ",".join(f"{k}={v}" for k, v in sorted(expr.assumptions0.items()))
        return f"{type(expr).__name__}({expr.name!r},{facts})"
    if not expr.args:
        return sp.srepr(expr)
    parts = [canonical(a) for a in expr.args]
    if isinstance(expr, _UNORDERED):
        parts.sort()
    return f"{type(expr).__name__}({','.join(parts)})"


def spec_hash(spec: Spec) -> str:
    """sha256 of the normalised spec: the :func:`canonical` text of every expression and range
    the checks read."""
    sr = canonical
    doc = {
        "inputs": [sr(u) for u in spec.inputs], "input_pdf": sr(spec.input_pdf),
        "params": [[p.name, sr(p.symbol), sr(p.lo), sr(p.hi)] for p in spec.params],
        "outputs": [sr(x) for x in spec.outputs], "transform": [sr(t) for t in spec.transform],
        "measure": [spec.measure.kind, sr(spec.measure.density) if spec.measure.density is not None else None],
        "pdf": sr(spec.pdf),
        "support": [spec.support.domain, sr(spec.support.box), sr(spec.support.where), sr(spec.support.vertices)],
        "inverse": [sr(e) for e in spec.inverse] if spec.inverse is not None else None,
    }
    if spec.stages:   # only then, so the key of a spec without stages is as before
        # a stage on the sphere adds its domain (so the key of a flat stage is as before)
        doc["stages"] = [[[sr(c) for c in st.coords], sr(st.box), sr(st.pdf), [sr(e) for e in st.map]]
                         + ([st.domain] if st.on_sphere else []) for st in spec.stages]
        doc["stages"].append([sr(e) for e in spec.stage_output])
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def key(spec: Spec) -> dict[str, str]:
    """What a certificate must match to be replayed."""
    return {"spec_hash": spec_hash(spec), "isval": __version__, "sympy": sp.__version__}


def path_for(spec: Spec) -> Optional[str]:
    """``<dir>/.proofs/<stem>.json`` for a spec loaded from a .yaml file, else None."""
    if not spec.path.endswith((".yaml", ".yml")) or not os.path.isfile(spec.path):
        return None
    d, base = os.path.split(spec.path)
    return os.path.join(d, ".proofs", os.path.splitext(base)[0] + ".json")


def dumps(doc: dict[str, Any]) -> str:
    """Deterministic bytes: sorted keys, fixed indentation, trailing newline."""
    return json.dumps(doc, sort_keys=True, indent=1, ensure_ascii=False) + "\n"


def load(path: str) -> Optional[dict[str, Any]]:
    """The certificate at ``path`` (None if absent or not a certificate)."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == FORMAT else None


def _steps(check: str, res: Optional[CheckResult]) -> Optional[dict[str, Any]]:
    if res is None or res.status != Status.PROVED:
        return None
    fn = {"identity": symbolic.identity_steps, "sign": symbolic.sign_steps,
          "normalisation": symbolic.normalisation_steps, "inverse": symbolic.inverse_steps}[check]
    return fn(res)


def _replay_one(check: str, spec: Spec, deriv: Optional[Derivation], rec: dict[str, Any],
                limit: float) -> CheckResult:
    if check == "identity":
        assert deriv is not None
        return symbolic.replay_identity(spec, deriv, rec, limit)
    if check == "sign":
        assert deriv is not None
        return symbolic.replay_sign(spec, deriv, rec, limit)
    if check == "normalisation":
        return symbolic.replay_normalisation(spec, rec, limit)
    return symbolic.replay_inverse(spec, rec, limit)


def _replay_all_job(spec: Spec, deriv: Optional[Derivation], recorded: dict[str, dict[str, Any]],
                    cpu_s: float, wall_s: float) -> tuple[dict[str, CheckResult], Optional[str], float]:
    """In the replay child: every recorded check in turn, in this process, under one CPU limit.
    Returns (the results finished, the limit that ended the rest or None, CPU seconds used).

    A check counts only if it finished within ``cpu_s`` of CPU time: the limit's signal arrives
    at a timer tick and a bytecode boundary, some milliseconds late under load, and a check
    finished in that gap must not depend on it."""
    core.INLINE = True
    done: dict[str, CheckResult] = {}
    c0 = time.process_time()

    def work() -> None:
        d = deriv
        if d is None and ("identity" in recorded or "sign" in recorded):
            d = derive(spec)
        for check in CHECKS:
            if check in recorded:
                res = _replay_one(check, spec, d, recorded[check], wall_s)
                if time.process_time() - c0 > cpu_s:
                    raise deadline.OutOfTime("cpu time")
                done[check] = res
    _, use = deadline.run(work, cpu_s, wall_s)
    return done, use.ended_by, use.cpu


_LIMIT_NAMES = {"cpu time": "CPU limit", "cpu": "CPU limit", "wall clock": "wall clock", "timeout": "wall clock"}


def replay_all(spec: Spec, deriv: Optional[Derivation], recorded: dict[str, dict[str, Any]],
               cpu_s: float = REPLAY_CPU_S) -> dict[str, CheckResult]:
    """The replay of every check in ``recorded`` (check -> steps), in one child with ``cpu_s``
    CPU seconds and a wall backstop of ``replay_wall(cpu_s)`` x ``deadline.contention()`` (so
    other jobs slowing the child never end it: its CPU limit does).  A check the child did not
    finish is UNKNOWN "certificate failed to replay: ... (CPU limit)" / "(wall clock)"."""
    t0 = time.monotonic()
    stretch = deadline.contention()
    wall_s = replay_wall(cpu_s) * stretch     # the backstop armed; replay_wall(cpu_s) is the stated one
    status, val = run_limited(_replay_all_job, spec, deriv, recorded, cpu_s, wall_s,
                              timeout=wall_s + 1.0, cpu_limit=cpu_s + 1.0)
    done: dict[str, CheckResult] = {}
    ended, used = None, None
    if status == "ok":
        done, ended, used = val
    elif status == "error":
        ended = "error: " + str(val)
    else:
        ended = status
    budget = {"cpu_limit_s": float(f"{cpu_s:.4g}"), "wall_limit_s": float(f"{replay_wall(cpu_s):.4g}"),
              "ended_by": _LIMIT_NAMES.get(ended or "", ended), "scope": "every recorded check of this spec, one child",
              "seconds": {"cpu": float(f"{used:.4g}") if used is not None else None,
                          "wall": float(f"{time.monotonic() - t0:.4g}"), "contention": float(f"{stretch:.4g}")}}
    out: dict[str, CheckResult] = {}
    for check in CHECKS:
        if check not in recorded:
            continue
        res = done.get(check)
        if res is None:
            if ended in _LIMIT_NAMES:
                limit = _LIMIT_NAMES[ended]
                what = f"{cpu_s:g} s CPU" if limit == "CPU limit" else f"{wall_s:g} s wall"
                why = f"not finished within the replay budget of {what} ({limit})"
            else:
                why = f"the replay child failed ({ended})"
            res = core.replay_failure(CheckName(check), why, {"tried": []}, t0)
        res.evidence["replay_budget"] = dict(budget, seconds=dict(budget["seconds"]))
        out[check] = res
    return out


class Session:
    """Certificate handling for one spec: replay when a matching certificate exists, else search.

    ``mode``: "use" (replay or search), "write" (also write the certificate at the end),
    "off" (search only, no certificate read).
    """

    def __init__(self, spec: Spec, mode: str = "use", cpu_limit: float = REPLAY_CPU_S,
                 deriv: Optional[Derivation] = None) -> None:
        self.spec, self.mode, self.cpu_limit, self.deriv = spec, mode, cpu_limit, deriv
        self._replayed: Optional[dict[str, CheckResult]] = None
        self.path = path_for(spec) if mode != "off" else None
        self.key = key(spec) if self.path else None
        doc = load(self.path) if self.path else None
        self.doc = doc
        self.stale = doc is not None and doc.get("key") != self.key
        self.recorded: dict[str, Any] = (doc or {}).get("checks") or {} if not self.stale else {}
        if not isinstance(self.recorded, dict):
            self.recorded = {}
        self.proved: dict[str, dict[str, Any]] = {}   # check -> steps of this run's PROVED result
        self.state: dict[str, str] = {}

    # -- drop-ins for symbolic.prove_* ---------------------------------------------------
    def prove_identity(self, spec: Spec, deriv: Derivation, budget: Budget) -> CheckResult:
        self.deriv = self.deriv if self.deriv is not None else deriv
        return self._run("identity", lambda: symbolic.prove_identity(spec, deriv, budget))

    def prove_sign(self, spec: Spec, deriv: Derivation, budget: Budget) -> CheckResult:
        self.deriv = self.deriv if self.deriv is not None else deriv
        return self._run("sign", lambda: symbolic.prove_sign(spec, deriv, budget))

    def prove_normalisation(self, spec: Spec, budget: Budget) -> CheckResult:
        return self._run("normalisation", lambda: symbolic.prove_normalisation(spec, budget))

    def prove_inverse(self, spec: Spec, budget: Budget) -> Optional[CheckResult]:
        if spec.inverse is None:
            return None
        return self._run("inverse", lambda: symbolic.prove_inverse(spec, budget))

    def prepare(self, deriv: Optional[Derivation] = None) -> None:
        """Replay every recorded check now (once; ``deriv``: the spec's derivation, if known):
        called before a step's search budget starts, so a replay's CPU is never charged to a
        search (with ``--write-proofs`` a check whose replay fails is searched afresh, with its
        whole slice)."""
        self.deriv = self.deriv if self.deriv is not None else deriv
        if self._replayed is None:
            recorded = {k: v for k, v in self.recorded.items() if k in CHECKS and isinstance(v, dict)}
            if self.spec.inverse is None:
                recorded.pop("inverse", None)
            self._replayed = replay_all(self.spec, self.deriv, recorded, self.cpu_limit) if recorded else {}

    def replayed(self, check: str) -> CheckResult:
        """The replay of ``check``'s recorded steps: every recorded check of the spec replays
        at the first request, in one child (:func:`replay_all`)."""
        self.prepare()
        return self._replayed[check]

    def _run(self, check: str, search: Any) -> CheckResult:
        rec = self.recorded.get(check)
        if isinstance(rec, dict):
            res = self.replayed(check)
            self.state[check] = REPLAYED if res.status == Status.PROVED else FAILED
            if res.status != Status.PROVED and self.mode == "write":
                res = search()   # rewriting: the failed certificate is replaced by a fresh search
                self.state[check] = MISSING if res is not None and res.status == Status.PROVED else FAILED
        elif self.mode == "use" and self.path and self.doc is not None and not self.stale:
            res = self._not_recorded(check)
            self.state[check] = NOT_RECORDED
        else:
            res = search()
            if self.path and res is not None and res.status == Status.PROVED:
                self.state[check] = STALE if self.stale else MISSING
        steps = _steps(check, res)
        if steps is not None:
            self.proved[check] = steps
        if res is not None and check in self.state:
            res.evidence["certificate"] = self.state[check]
        return res

    def _not_recorded(self, check: str) -> CheckResult:
        return CheckResult(check=CheckName(check), status=Status.UNKNOWN,
                           method="symbolic (certificate: not proved)",
                           message=("not proved symbolically when this spec's certificate was written, "
                                    "so not searched again (isval prove --write-proofs searches)"),
                           evidence={"certificate": NOT_RECORDED, "assumptions": self.spec.assumptions()})

    # -- end of the spec -------------------------------------------------------------------
    def document(self) -> Optional[dict[str, Any]]:
        """The certificate of this run: the checks proved symbolically (possibly none)."""
        if self.key is None:
            return None
        return {"format": FORMAT, "name": self.spec.name, "key": self.key,
                "checks": {k: self.proved[k] for k in CHECKS if k in self.proved}}

    def finish(self, report: SpecReport) -> SpecReport:
        """Mark each check's certificate state in the report; make a failed replay loud; write if asked."""
        for c in report.checks:
            st = self.state.get(c.check)
            if st is None:
                continue
            c.evidence["certificate"] = st
            if st == FAILED and "certificate failed to replay" not in c.message:
                c.message = "certificate failed to replay (check not proved): " + c.message
        if self.mode == "write" and self.path:
            doc = self.document()
            if doc is not None:
                os.makedirs(os.path.dirname(self.path), exist_ok=True)
                tmp = f"{self.path}.{os.getpid()}.tmp"
                with open(tmp, "w", encoding="utf-8") as fh:
                    fh.write(dumps(doc))
                os.replace(tmp, self.path)   # atomic: a concurrent reader sees the old or the new file
            elif os.path.exists(self.path):
                os.remove(self.path)
        return report


def problems(reports: list[SpecReport], states: tuple[str, ...] = (FAILED, MISSING, STALE)) -> list[str]:
    """One line per spec with a check whose certificate is in ``states`` (default: missing, stale
    or failed to replay, as ``--check-proofs`` needs)."""
    out = []
    for r in reports:
        bad = sorted({f"{c.check}: {c.evidence.get('certificate')}" for c in r.checks
                      if c.evidence.get("certificate") in states})
        if bad:
            out.append(f"{r.path}: " + ", ".join(bad))
    return out
