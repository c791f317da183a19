"""Implementation manifests: which hand-written samplers to check against which spec.

A manifest is a YAML file with one top-level key, ``implementations``, a list of
entries (paths are relative to the manifest file)::

    implementations:
      - spec: specs/cosine_hemisphere.yaml      # required
        c: impls/cosine_hemisphere.c            # exactly one of c: (C file) or py: (file or module)
        name: cosine_c                          # optional; default "<spec stem>[<file name>]"
        sample: cosine_hemisphere_sample        # optional symbol names (defaults as check-impl)
        pdf: cosine_hemisphere_pdf
        inverse: cosine_hemisphere_inverse      # optional; checked as T⁻¹(T(u)) = u
        precision: float32                      # float32, float64 or auto (default; C: the double ABI,
                                                #   Python: the dtype the implementation returns)
        compare_samples: false
        cflags: [-O2]
        points: 16384
        seed: 0
        timeout: 30
        expect: {verdict: FAILED, check: coverage}   # a known-bad implementation passes when it fails so

``check_entry`` runs one entry through the public ``isval_sym.check_impl``;
``batch.Batch`` runs many (``isval check-impl --manifest``, the pytest plugin) with the
same verdicts, sharing each spec's reference work.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, Optional

from . import strict_yaml
from .errors import SpecError
from .model import Expect, SpecReport

FIELDS = ("spec", "c", "py", "name", "sample", "pdf", "inverse", "precision", "compare_samples",
          "cflags", "points", "seed", "timeout", "expect")
EXPECT_FIELDS = ("verdict", "check")
VERDICTS = ("VERIFIED", "FAILED")


@dataclass(frozen=True)
class Entry:
    """One implementation to check (paths absolute)."""

    name: str
    spec: str
    c: Optional[str] = None
    py: Optional[str] = None
    sample: Optional[str] = None
    pdf: Optional[str] = None
    inverse: Optional[str] = None
    precision: str = "auto"
    compare_samples: bool = False
    cflags: tuple[str, ...] = ()
    points: int = 2 ** 14
    seed: int = 0
    timeout: float = 30.0
    expect: Optional[Expect] = None


def _resolve(base: str, value: str) -> str:
    return value if os.path.isabs(value) else os.path.normpath(os.path.join(base, value))


def _py_target(base: str, value: str) -> str:
    """A ``py:`` value is a file (resolved against the manifest) or an importable module name."""
    return _resolve(base, value) if value.endswith(".py") or os.sep in value else value


def _typed(path: str, field: str, value: Any, kind: type) -> Any:
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise SpecError(path, field, f"expected {kind.__name__}, found {type(value).__name__}")
    return value


def _expect(path: str, field: str, value: Any) -> Expect:
    if isinstance(value, str):
        value = {"verdict": value}
    if not isinstance(value, dict):
        raise SpecError(path, field, "expected {verdict: FAILED, check: NAME} or a verdict")
    for key in value:
        if key not in EXPECT_FIELDS:
            raise SpecError(path, f"{field}.{key}", f"unknown field (known: {', '.join(EXPECT_FIELDS)})")
    verdict = value.get("verdict")
    if verdict not in VERDICTS:
        raise SpecError(path, f"{field}.verdict", f"expected one of {', '.join(VERDICTS)}")
    check = value.get("check")
    if check is not None and not isinstance(check, str):
        raise SpecError(path, f"{field}.check", "expected a check name")
    return Expect(verdict=verdict, check=check)


def _entry(path: str, k: int, doc: Any) -> Entry:
    where = f"implementations[{k}]"
    if not isinstance(doc, dict):
        raise SpecError(path, where, "expected a map with spec: and c: or py:")
    for key in doc:
        if key not in FIELDS:
            raise SpecError(path, f"{where}.{key}", f"unknown field (known: {', '.join(FIELDS)})")
    if "spec" not in doc:
        raise SpecError(path, f"{where}.spec", "missing")
    if ("c" in doc) == ("py" in doc):
        raise SpecError(path, where, "give exactly one of c: (C file) or py: (Python file or module)")
    base = os.path.dirname(os.path.abspath(path))
    s = {key: _typed(path, f"{where}.{key}", doc[key], str)
         for key in ("spec", "c", "py", "name", "sample", "pdf", "inverse", "precision") if key in doc}
    precision = s.get("precision", "auto")
    if precision not in ("float64", "float32", "auto"):
        raise SpecError(path, f"{where}.precision", "expected float64, float32 or auto")
    cflags = doc.get("cflags", [])
    if not isinstance(cflags, list) or not all(isinstance(f, str) for f in cflags):
        raise SpecError(path, f"{where}.cflags", "expected a list of compiler flags")
    spec = _resolve(base, s["spec"])
    c = _resolve(base, s["c"]) if "c" in s else None
    py = _py_target(base, s["py"]) if "py" in s else None
    stem = os.path.splitext(os.path.basename(spec))[0]
    name = s.get("name") or f"{stem}[{os.path.basename(c or py or '')}]"
    return Entry(name=name, spec=spec, c=c, py=py, sample=s.get("sample"), pdf=s.get("pdf"),
                 inverse=s.get("inverse"), precision=precision,
                 compare_samples=_typed(path, f"{where}.compare_samples", doc.get("compare_samples", False), bool),
                 cflags=tuple(cflags),
                 points=_typed(path, f"{where}.points", doc.get("points", 2 ** 14), int),
                 seed=_typed(path, f"{where}.seed", doc.get("seed", 0), int),
                 timeout=_typed(path, f"{where}.timeout", doc.get("timeout", 30.0), float),
                 expect=_expect(path, f"{where}.expect", doc["expect"]) if "expect" in doc else None)


def is_manifest(doc: Any) -> bool:
    """Whether a loaded YAML document is a manifest (rather than a spec)."""
    return isinstance(doc, dict) and "implementations" in doc


def load_manifest(path: str) -> list[Entry]:
    """Parse and validate a manifest; bad input raises SpecError naming file and field."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as err:
        raise SpecError(path, "path", err.strerror or str(err)) from None
    except UnicodeDecodeError as err:
        raise SpecError(path, "yaml", f"not UTF-8 text ({err.reason} at byte {err.start})") from None
    # repeated keys (which safe_load lets the last one win), merge keys, anchors: refused
    doc = strict_yaml.load(text, path)
    if not is_manifest(doc):
        raise SpecError(path, "implementations", "missing: a manifest is a map with an implementations: list")
    extra = [k for k in doc if k != "implementations"]
    if extra:
        raise SpecError(path, str(extra[0]), "unknown field (known: implementations)")
    items = doc["implementations"]
    if not isinstance(items, list) or not items:
        raise SpecError(path, "implementations", "expected a non-empty list")
    entries = [_entry(path, k, d) for k, d in enumerate(items)]
    seen: set[str] = set()
    for k, e in enumerate(entries):
        if e.name in seen:
            raise SpecError(path, f"implementations[{k}].name", f"duplicate name {e.name!r}")
        seen.add(e.name)
    return entries


def check_entry(entry: Entry) -> SpecReport:
    """Check one implementation (one ``check_impl`` call); the report carries the entry's expect."""
    from . import check_impl
    report = check_impl(entry.spec, c=entry.c, py=entry.py, sample=entry.sample, pdf=entry.pdf,
                        inverse=entry.inverse, precision=entry.precision,
                        compare_samples=entry.compare_samples, cflags=list(entry.cflags),
                        points=entry.points, seed=entry.seed, timeout=entry.timeout)
    return dataclasses.replace(report, name=entry.name, expect=entry.expect)
