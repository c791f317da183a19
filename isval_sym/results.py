"""Typed results: statuses, check names, localisations and check results.

A check returns a :class:`CheckResult`; ``verdict.combine`` folds a list of them
into a :class:`Status`; ``report`` prints :class:`SpecReport` records.  The enums
are ``str``-valued, so a status or check name compares equal to, prints as and
serialises to its JSON string.

A :class:`Localisation` says where a check failed: failing count out of total,
u-cells and param cells (boxes with their failing fractions), the bounding box of
the failing set, the worst points, a constant ratio ``|det J|·pdf/p_in`` (or
``pdf_impl/pdf_ref``) when one holds, over- and under-covered support regions,
preimage pairs ``T(u) = T(u')`` and, for checks with several sub-tests, one nested
localisation per part.  It renders itself to table lines and to JSON.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Iterator, Optional


NOT_RECORDED = "not proved when the certificate was written"
"""``evidence["certificate"]`` of a check a valid certificate does not record (it was not
PROVED when the certificate was written, so it is not searched again); set by
``certificate.Session``, read by ``report.not_proved_because``."""


class Status(StrEnum):
    """The outcome of one check, or the verdict of a whole report."""

    PROVED = "PROVED"
    VERIFIED = "VERIFIED"
    FAILED = "FAILED"
    SKIPPED = "SKIPPED"
    UNKNOWN = "UNKNOWN"
    ERROR = "ERROR"
    INFO = "INFO"

    @property
    def holds(self) -> bool:
        return self in (Status.PROVED, Status.VERIFIED)


class CheckName(StrEnum):
    """Every check, in the order the table prints them."""

    IDENTITY = "identity"
    SIGN = "sign"
    SELF_CONSISTENCY = "self-consistency"
    PDF_VS_REFERENCE = "pdf-vs-reference"
    SAMPLE_VS_REFERENCE = "sample-vs-reference"
    NORMALISATION = "normalisation"
    SANITY = "sanity"
    INVERSE = "inverse"
    COVERAGE = "coverage"
    CHI2 = "chi2"
    WEIGHTS = "weights"            # multi-lobe: selection weights >= 0, summing to 1
    MIXTURE_PDF = "mixture-pdf"    # multi-lobe: pdf = Σ_i q_i on the support


def _fmt_box(box: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}∈[{v[0]:.4g}, {v[1]:.4g}]" for k, v in box.items())


def _ratio_suffix(row: Any) -> str:
    if isinstance(row, Mapping) and isinstance(row.get("ratio"), (int, float)):
        return f" (sample/pdf = {row['ratio']:.3g})"
    return ""


class Localisation(Mapping):
    """Where a check failed: ``fields`` (the keys of ``localise.localise`` and the
    checks' own additions) plus named nested ``parts``.

    Read-only mapping over its JSON form, so ``loc["u_cells"]`` works as on a dict.
    """

    def __init__(self, fields: Optional[Mapping[str, Any]] = None,
                 parts: Optional[Mapping[str, "Localisation"]] = None) -> None:
        self.fields: dict[str, Any] = dict(fields or {})
        self.parts: dict[str, Localisation] = {k: v if isinstance(v, Localisation) else Localisation(v)
                                               for k, v in (parts or {}).items()}

    @classmethod
    def nested(cls, parts: Mapping[str, Any]) -> "Localisation":
        """A localisation made only of named parts (one per sub-test of a check)."""
        return cls(parts=parts)

    @classmethod
    def of(cls, value: Any) -> Optional["Localisation"]:
        """``value`` as a Localisation (None stays None)."""
        if value is None or isinstance(value, Localisation):
            return value
        return cls(value)

    def merged(self, extra: Mapping[str, Any]) -> "Localisation":
        """A copy with ``extra`` added to the fields."""
        return Localisation(dict(self.fields, **extra), self.parts)

    # -- Mapping over the JSON form
    def to_json(self) -> dict[str, Any]:
        out = dict(self.fields)
        out.update({k: p.to_json() for k, p in self.parts.items()})
        return out

    def __getitem__(self, key: str) -> Any:
        if key in self.parts:
            return self.parts[key]
        return self.fields[key]

    def __iter__(self) -> Iterator[str]:
        yield from self.fields
        yield from (k for k in self.parts if k not in self.fields)

    def __len__(self) -> int:
        return len(set(self.fields) | set(self.parts))

    def __repr__(self) -> str:
        return f"Localisation({self.to_json()!r})"

    # -- rendering
    def lines(self, indent: str = "    ") -> list[str]:
        """Table lines: constant ratio, failing count, cells, bounding box, regions, preimage
        pairs and worst points; then each nested part under its name."""
        w = self.fields
        out: list[str] = []
        for key in ("branch", "diagnosis"):   # a multi-lobe spec's failing branch, and what the failure means
            if isinstance(w.get(key), str):
                out.append(f"{indent}{key}: {w[key]}")
        cr = w.get("constant_ratio")
        if cr:
            named = f" (= {cr['named']})" if cr.get("named") else ""
            out.append(f"{indent}constant ratio |det J|·pdf/p_in = {cr['ratio']}{named}: {cr['meaning']}")
        if "failing" in w and "total" in w:
            out.append(f"{indent}failing points: {w['failing']} of {w['total']}")
        for cell in (w.get("u_cells") or [])[:4]:
            out.append(f"{indent}u-cell {_fmt_box(cell['cell'])}: {cell['fail_fraction']:.0%} failing "
                       f"({cell['failing']}/{cell['count']})")
        for cell in (w.get("param_cells") or [])[:4]:
            out.append(f"{indent}param cell {_fmt_box(cell['cell'])}: {cell['fail_fraction']:.0%} failing")
        if w.get("bbox"):
            out.append(f"{indent}bounding box of failures: {_fmt_box(w['bbox'])}")
        if w.get("x_bbox"):
            out.append(f"{indent}bounding box of failing outputs: {_fmt_box(w['x_bbox'])}")
        for cell in (w.get("support_cells") or [])[:4]:
            out.append(f"{indent}support cell {cell['cell']}: {cell['fail_fraction']:.0%} failing "
                       f"({cell['failing']}/{cell['count']})")
        off = w.get("outside_support")
        if isinstance(off, Mapping) and "of" in off:
            out.append(f"{indent}off the support: {off['failing']} of {off['of']} failing: {off['meaning']}")
        for name in ("over_covered", "under_covered"):
            for cell in (w.get(name) or [])[:4]:
                label = cell.get("name") or cell.get("cell") or cell if isinstance(cell, Mapping) else cell
                out.append(f"{indent}{name.replace('_', '-')}: {label}{_ratio_suffix(cell)}")
        reg = w.get("regions") if isinstance(w.get("regions"), Mapping) else {}
        for name in ("over_covered", "under_covered"):
            if w.get(name):
                continue                       # cells already say it
            for row in (reg.get(name) or [])[:2]:
                out.append(f"{indent}{name.replace('_', '-')} region: {row['name']}{_ratio_suffix(row)}")
        for pair in (w.get("fold_pairs") or [])[:2]:
            out.append(f"{indent}fold: u={pair.get('u')} and u'={pair.get('u_prime')} both map to x={pair.get('x')}")
        for pt in (w.get("worst") or [])[:3]:
            extra = ", ".join(f"{k}={v}" for k, v in pt.items() if k not in ("u", "params"))
            params = f" params={pt['params']}" if pt.get("params") else ""
            at = f"u={pt['u']}" if pt.get("u") else ""
            out.append(f"{indent}worst: {at}{params} {extra}".replace("worst:  ", "worst: "))
        for name, part in self.parts.items():
            out.append(f"{indent}{name.replace('_', ' ')}:")
            out += part.lines(indent + "  ")
        return out


@dataclass
class CheckResult:
    """One check's verdict and the evidence behind it (all JSON-serialisable).

    ``evidence`` names how the verdict was reached: for symbolic checks the
    strategy and assumptions; for numeric ones the point set, count, seed,
    tolerance and precision.  ``where`` localises a failure.
    """

    check: str
    status: Status
    method: str
    message: str = ""
    evidence: dict[str, Any] = field(default_factory=dict)
    where: Optional[Localisation] = None
    seconds: float = 0.0

    def __post_init__(self) -> None:
        self.status = Status(self.status)
        if self.check in CheckName._value2member_map_:
            self.check = CheckName(self.check)
        self.where = Localisation.of(self.where)

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "where":
            value = Localisation.of(value)
        elif name == "status" and value is not None:
            value = Status(value)
        object.__setattr__(self, name, value)

    def to_json(self) -> dict[str, Any]:
        return {
            "check": str(self.check),
            "status": str(self.status),
            "method": self.method,
            "message": self.message,
            "evidence": self.evidence,
            "where": None if self.where is None else self.where.to_json(),
            "seconds": round(self.seconds, 3),
        }


@dataclass
class SpecReport:
    """All checks for one spec (or one implementation) and the overall verdict."""

    path: str
    name: str
    verdict: Status
    assumptions: list[str]
    checks: list[CheckResult]
    seconds: float = 0.0
    error: Optional[str] = None
    expect: Optional[Any] = None          # model.Expect
    explain: Optional[dict[str, str]] = None
    precision: Optional[dict[str, Any]] = None   # check-impl: the precision model (precision.Tolerance)

    def __post_init__(self) -> None:
        self.verdict = Status(self.verdict)

    def to_json(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "name": self.name,
            "verdict": str(self.verdict),
            "assumptions": self.assumptions,
            "checks": [c.to_json() for c in self.checks],
            "seconds": round(self.seconds, 3),
            "error": self.error,
            "explain": self.explain,
            **({"precision": self.precision} if self.precision is not None else {}),
        }
