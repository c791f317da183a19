"""Normalisation by the change of variables (prove) and by importance sampling with the
spec's own sampler (check-impl): exact for a correct pdf, and a pdf with mass where the
sampler never goes, or off by a constant, still fails."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from isval_sym import image_normalisation, impl_normalisation, stray_mass
from isval_sym.compiled import compiled
from isval_sym.prove import ProveOptions, prove_spec
from isval_sym.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


def spec(name: str):
    return load_spec(str(SPECS / f"{name}.yaml"))


def test_image_method_is_exact_for_a_correct_spec() -> None:
    r = image_normalisation.check(spec("cosine_hemisphere"), points=1024, replicates=4)
    assert r.status == "VERIFIED", r.message
    row = r.evidence["param_sets"][0]
    assert row["integral"] == 1.0 and row["se"] == 0.0          # no stray, no lost mass: zero variance
    assert r.evidence["points"] == 1024 and "change of variables" in r.evidence["estimator"]


def test_image_method_finds_pdf_mass_where_the_sampler_never_goes() -> None:
    r = image_normalisation.check(spec("broken/cosine_hemisphere_pdf_lower_hemisphere"), points=1024,
                                  replicates=4)
    assert r.status == "FAILED"
    worst = r.where["param_sets"][0]
    assert worst["stray"]["mass"] == pytest.approx(1.0, abs=0.05)
    assert worst["stray"]["points_outside_image"] > 0 and "where T never goes" in r.message


def test_image_method_needs_an_inverse() -> None:
    with pytest.raises(ValueError):
        image_normalisation.check(spec("broken/box_muller_missing_two"))


def test_outside_image_uses_the_inverse_round_trip() -> None:
    s = spec("cosine_hemisphere")
    x = np.array([[0.6, 0.0, 0.8], [0.6, 0.0, -0.8]])      # upper: T's image; lower: not
    assert list(stray_mass.outside_image(s, x, np.zeros(0))) == [False, True]


def _pdf(s, scale=1.0, fn=None):
    c = compiled(s)
    return lambda x, P: scale * (fn(x) if fn is not None else c.pdf(x, P))


def test_impl_importance_sampling_resolves_a_singular_pdf() -> None:
    """GGX reflection: pdf ~ 1/|wo + wi| near wi = -wo; the reference ratio is 1 exactly."""
    s = spec("ggx_reflection")
    r = impl_normalisation.check(s, _pdf(s), points=1024, replicates=4, param_sets=2)
    assert r.status == "VERIFIED", r.message
    assert r.evidence["max_se"] < 1e-12
    assert all(row["stray"]["mass"] == 0 for row in r.evidence["param_sets"])


def test_impl_importance_sampling_catches_a_scale_error() -> None:
    s = spec("spherical_triangle")
    r = impl_normalisation.check(s, _pdf(s, 1.01), points=1024, replicates=4)
    assert r.status == "FAILED" and r.where["param_sets"][0]["integral"] == pytest.approx(1.01)


HEMISPHERE_ON_SPHERE = """\
name: cosine_on_sphere
description: Malley's method with the whole sphere as support; the pdf is 0 below the horizon.
inputs: [u1, u2]
output:
  - x: sqrt(u1)*cos(2*pi*u2)
  - y: sqrt(u1)*sin(2*pi*u2)
  - z: sqrt(1 - u1)
measure: surface
pdf: Max(z, 0)/pi
support:
  domain: sphere
"""


def test_impl_importance_sampling_catches_mass_off_the_reference_image(tmp_path) -> None:
    """A cosine pdf |z|/pi on the whole sphere: right on the hemisphere the sampler covers,
    wrong below it (the reference pdf is 0 there)."""
    path = tmp_path / "cosine_on_sphere.yaml"
    path.write_text(HEMISPHERE_ON_SPHERE)
    s = load_spec(str(path))
    r = impl_normalisation.check(s, _pdf(s, fn=lambda x: np.abs(x[:, 2]) / np.pi), points=1024, replicates=4)
    assert r.status == "FAILED"
    row = r.where["param_sets"][0]
    assert row["image"]["integral"] == pytest.approx(1.0, abs=1e-12)
    assert row["stray"]["mass"] == pytest.approx(1.0, abs=0.05)
    assert "outside the reference sampler's image" in r.message
    assert impl_normalisation.check(s, _pdf(s), points=1024, replicates=4).status == "VERIFIED"


def test_impl_uses_plain_rqmc_for_a_broken_reference() -> None:
    assert not impl_normalisation.is_reference(spec("broken/cosine_hemisphere_pdf_lower_hemisphere"))
    assert impl_normalisation.is_reference(spec("cosine_hemisphere"))


@pytest.fixture
def no_symbolic_normalisation(monkeypatch):
    """The symbolic integral does not finish (as for a peaky pdf)."""
    from isval_sym import certificate
    from isval_sym.results import CheckResult

    def unknown(self, spec, budget):
        return CheckResult(check="normalisation", status="UNKNOWN", method="symbolic", message="(test) no integral")
    monkeypatch.setattr(certificate.Session, "prove_normalisation", unknown)


def test_prove_reaches_the_image_method_with_its_point_count(no_symbolic_normalisation) -> None:
    """When the integral is not found symbolically, the normalisation of a spec with a proved
    identity and inverse is the change of variables, at --normalisation-points."""
    opts = ProveOptions(points=1024, normalisation_points=512, inverse_points=512, coverage_points=256)
    rep = prove_spec(spec("cosine_hemisphere"), opts)
    norm = next(c for c in rep.checks if c.check == "normalisation")
    assert norm.status == "VERIFIED" and norm.method.startswith("change of variables"), norm.message
    assert norm.evidence["points"] == 512
    assert [c.check for c in rep.checks][:3] == ["identity", "sign", "normalisation"]


def test_prove_image_method_fails_the_lower_hemisphere_pdf(no_symbolic_normalisation) -> None:
    opts = ProveOptions(points=1024, normalisation_points=512, inverse_points=512, coverage_points=256,
                        mass_points=256)
    rep = prove_spec(spec("broken/cosine_hemisphere_pdf_lower_hemisphere"), opts)
    norm = next(c for c in rep.checks if c.check == "normalisation")
    assert rep.verdict == "FAILED" and norm.status == "FAILED", norm.message
