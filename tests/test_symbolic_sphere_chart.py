"""The inverse side on the sphere ((ζ, φ) chart, symbolic/inverse_sphere.py), the square-root
rule of the normalisation value (symbolic/normalisation.py) and the even-power rule of the
inverse's a.e. positivity: each proves what it should and refuses a near miss, and a
tampered record does not replay."""
from __future__ import annotations

import json

import sympy as sp

from isval_sym.derive import derive
from isval_sym.spec import load_spec, load_spec_text
from isval_sym.symbolic import identity, inverse, inverse_sphere, sphere_chart
from isval_sym.symbolic.core import make_context
from isval_sym.symbolic.interval import initial_box
from isval_sym.symbolic.normalisation import _norm_value_job

_SPHERE = """
name: t_sphere
description: uniform sphere (hat box) with its inverse
inputs: [u1, u2]
let:
  - r: 2*sqrt(u1*(1 - u1))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: 1 - 2*u1
measure: surface
pdf: {pdf}
support:
  domain: sphere
inverse:
  u1: (1 - z)/2
  u2: where({at} < 0, {at}/(2*pi) + 1, {at}/(2*pi))
"""


def _spec(pdf: str = "1/(4*pi)", at: str = "atan2(y, x)"):
    return load_spec_text(_SPHERE.format(pdf=pdf, at=at), "<t_sphere>")


def test_chart_residual_proves_the_uniform_sphere_and_replays() -> None:
    spec = _spec()
    ctx = make_context(spec)
    why, rec = inverse_sphere.x_job(spec, ctx)
    assert why is None and rec["chart"] == sphere_chart.CHART and rec["unit"] == "raw"
    assert inverse_sphere.replay_x_job(spec, ctx, rec) is None


def test_chart_residual_refuses_a_pdf_off_by_1e_20() -> None:
    spec = _spec(pdf="(1 + 10**-20)/(4*pi)")
    why, rec = inverse_sphere.x_job(spec, make_context(spec))
    assert rec is None and "not 0" in why


def test_chart_residual_refuses_an_azimuth_it_cannot_resolve() -> None:
    # atan2(x, y) is pi/2 - phi (mod 2 pi): not of the form atan2(c sin t, c cos t) with t linear in phi
    # that the rule accepts on (-pi, pi), so the chart route must not claim the identity
    spec = _spec(at="atan2(x, y)")
    why, rec = inverse_sphere.x_job(spec, make_context(spec))
    assert rec is None and "atan2" in why


def test_angle_rule_refuses_an_angle_that_wraps() -> None:
    phi = sp.Symbol("phi", real=True)
    assert sphere_chart._angle_on_chart(phi, phi) == phi
    assert sphere_chart._angle_on_chart(phi + 2 * sp.pi, phi) == phi
    assert sphere_chart._angle_on_chart(phi + sp.pi / 2, phi) is None      # crosses pi inside (-pi, pi)
    assert sphere_chart._angle_on_chart(2 * phi, phi) is None


def test_tampered_chart_record_does_not_replay() -> None:
    spec = _spec()
    ctx = make_context(spec)
    _, rec = inverse_sphere.x_job(spec, ctx)
    for key, val in (("steps", [["vacuous"]]), ("chart", "other"), ("unit", "interval_all")):
        bad = json.loads(json.dumps(rec))
        bad[key] = val
        assert inverse_sphere.replay_x_job(spec, ctx, bad) is not None


def test_henyey_greenstein_identity_on_the_sphere_chart_replays_its_certificate() -> None:
    spec = load_spec("specs/literature/henyey_greenstein.yaml")
    doc = json.load(open("specs/literature/.proofs/henyey_greenstein.json"))
    rec = doc["checks"]["identity"]
    assert rec["inverse_side"]["chart"] == sphere_chart.CHART
    assert identity.replay_identity(spec, derive(spec), rec, 120).status == "PROVED"


def test_root_of_squares_decides_by_the_param_box_and_refuses_otherwise() -> None:
    g = sp.Symbol("g", positive=True)
    # the Henyey-Greenstein normalisation integral as sympy returns it
    v = (-(sp.S(1) / 2 - g ** 2 / 2) / (g * sp.sqrt(g ** 2 + 2 * g + 1))
         + (sp.S(1) / 2 - g ** 2 / 2) / (g * sp.sqrt(g ** 2 - 2 * g + 1)))
    inside = initial_box((), {g: (sp.Rational(1, 10), sp.Rational(9, 10))})
    across = initial_box((), {g: (sp.Rational(1, 10), sp.Rational(11, 10))})   # sign of g - 1 undecided
    assert _norm_value_job(v, {}, inside) == 1
    assert _norm_value_job(v, {}, across) != 1
    assert _norm_value_job(v * (1 + sp.Rational(1, 10 ** 20)), {}, inside) != 1


def test_even_power_of_a_negative_factor_is_positive_ae() -> None:
    g, u = sp.Symbol("g", positive=True), sp.Symbol("u1", positive=True)
    box = initial_box((u,), {g: (sp.Rational(1, 10), sp.Rational(9, 10))})
    assert inverse._positive_ae((g - 1) ** 2, box)
    assert not inverse._positive_ae((g - 1) ** 3, box)                       # negative on the box


def test_positive_ae_resolves_abs_and_sign_decided_on_the_box_only() -> None:
    u = sp.Symbol("u1", positive=True)
    box = initial_box((u,), {})
    # the real cube root of a positive radicand, as in Frisvad's Rayleigh sampler
    assert inverse._positive_ae(sp.sign(u + 1) * sp.Abs(u + 1) ** sp.Rational(1, 3) * u, box)
    # |u - 1/2| - (u - 1/2) vanishes on all of (1/2, 1): not positive a.e., and its |.| is undecided
    assert not inverse._positive_ae(sp.Abs(u - sp.Rational(1, 2)) - (u - sp.Rational(1, 2)), box)


def test_rayleigh_inverse_certificate_replays() -> None:
    spec = load_spec("specs/literature/rayleigh_phase.yaml")
    doc = json.load(open("specs/literature/.proofs/rayleigh_phase.json"))
    assert inverse.replay_inverse(spec, doc["checks"]["inverse"], 120).status == "PROVED"


def test_sphere_arc_of_half_planes_and_its_refusals() -> None:
    from isval_sym.symbolic.normalisation import _arc, _sphere_job
    x, y, z = sp.symbols("x y z", real=True)
    assert _arc([x > 0, y > 0], x, y) == (0, sp.pi / 2)
    assert _arc([x > 0, x < 0], x, y)[0] == _arc([x > 0, x < 0], x, y)[1]          # empty
    assert _arc([x > 0, x ** 2 + y > 0], x, y) is None                            # not a half plane
    assert _arc([x > z, y > 0], x, y) is None                                     # not homogeneous in (x, y)
    octant = (x > 0, y > 0, z > 0)
    assert _sphere_job(2 / sp.pi, (x, y, z), octant, {})[0] == 1
    assert _sphere_job(2 / sp.pi * (1 + sp.Rational(1, 10 ** 20)), (x, y, z), octant, {})[0] != 1
    assert _sphere_job(1 / (4 * sp.pi), (x, y, z), (x > 0, y > 0, x < 0), {})[0] == 0


def test_atan2_angle_resolves_abs_only_where_the_box_decides_it() -> None:
    u = sp.Symbol("u1", positive=True)
    box = initial_box((u,), {})
    t = sp.pi * u / 2
    # (cos t, sqrt(1 - cos² t)) = (cos t, |sin t|) = (cos t, sin t) for t in [0, pi/2]
    assert inverse._atan2_angle(sp.atan2(sp.sqrt(1 - sp.cos(t) ** 2), sp.cos(t)), (u,), {}, box) is not None
    # for t = 2 pi u1 |sin t| != sin t on (1/2, 1): the angle must not be claimed
    t2 = 2 * sp.pi * u
    assert inverse._atan2_angle(sp.atan2(sp.sqrt(1 - sp.cos(t2) ** 2), sp.cos(t2)), (u,), {}, box) is None


def test_arvo_certificate_replays_its_inverse_and_octant_normalisation() -> None:
    from isval_sym.symbolic import replay_normalisation
    spec = load_spec("specs/literature/arvo_spherical_triangle.yaml")
    doc = json.load(open("specs/literature/.proofs/arvo_spherical_triangle.json"))
    assert "phi in (0, pi/2)" in doc["checks"]["normalisation"]["coordinates"]
    assert replay_normalisation(spec, doc["checks"]["normalisation"], 120).status == "PROVED"
    assert inverse.replay_inverse(spec, doc["checks"]["inverse"], 120).status == "PROVED"
