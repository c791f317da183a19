"""The literature library (specs/literature, issue 13): every spec cites its source, and the
certificates of the new strategies replay (interval-arithmetic sign, per-cell resolution,
inverse side, atan(tan t) reduction)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from isval_sym import certificate, symbolic
from isval_sym.derive import derive
from isval_sym.spec import find_specs, load_spec

ROOT = Path(__file__).resolve().parents[1]
LIT = ROOT / "specs" / "literature"
SPECS = find_specs(str(LIT))


def test_library_has_30_cited_samplers() -> None:
    assert len(SPECS) >= 30
    names = set()
    for p in SPECS:
        s = load_spec(p)
        names.add(s.name)
        assert re.search(r"\b(1[6-9]\d\d|20\d\d)\b", s.description), f"{p}: no year cited"
        assert s.expect is not None and s.expect.verdict in ("PROVED", "VERIFIED")
    assert len(names) == len(SPECS)


def _record(stem: str) -> tuple:
    path = str(LIT / f"{stem}.yaml")
    spec = load_spec(path)
    doc = certificate.load(str(LIT / ".proofs" / f"{stem}.json"))
    # (the key itself is compared by test_certificates; in a process where other tests made
    # symbols of the same names with other assumptions, srepr-based spec hashes differ)
    assert doc is not None and doc["name"] == spec.name
    return spec, doc["checks"]


@pytest.mark.parametrize("stem, check, marker", [
    ("normal_erfinv", "sign", "interval arithmetic"),       # erfinv: sign by arb branch-and-bound
    ("tent", "identity", "resolved"),                       # |x| resolved per branch cell
    ("kumaraswamy", "identity", "inverse_side"),            # identity in x-coordinates (S∘T = id a premise)
    ("cauchy", "inverse", None),                            # atan(tan t) = t on the box
    ("gumbel", "normalisation", '"kind": "image"'),         # normalisation by the image
    ("tent", "inverse", "linear_cuts"),                     # cells cut at u1 = 1/2
    ("laplace", "inverse", "linear_cuts"),
    ("lognormal", "inverse", "interval_rewrite"),           # log(exp(a)) = a, a real by interval arithmetic
])
def test_new_strategy_certificates_replay(stem: str, check: str, marker) -> None:
    spec, checks = _record(stem)
    rec = checks[check]
    if marker:
        assert marker in json.dumps(rec)
    if check == "identity":
        res = symbolic.replay_identity(spec, derive(spec), rec, 120)
    elif check == "sign":
        res = symbolic.replay_sign(spec, derive(spec), rec, 120)
    elif check == "normalisation":
        res = symbolic.replay_normalisation(spec, rec, 120)
    else:
        res = symbolic.replay_inverse(spec, rec, 120)
    assert res.status == "PROVED", res.message


def test_tampered_inverse_side_certificate_does_not_replay() -> None:
    spec, checks = _record("kumaraswamy")
    rec = json.loads(json.dumps(checks["identity"]))
    rec["inverse_side"]["steps"] = [["vacuous"]]          # claim the only branch is empty
    res = symbolic.replay_identity(spec, derive(spec), rec, 120)
    assert res.status != "PROVED"


def test_tampered_image_normalisation_certificate_does_not_replay() -> None:
    spec, checks = _record("gumbel")
    rec = json.loads(json.dumps(checks["normalisation"]))
    rec["cube"] = ["atan2 generalised"]                  # a step that was not taken (no atan2 to generalise)
    assert symbolic.replay_normalisation(spec, rec, 120).status != "PROVED"
