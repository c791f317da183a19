"""Quadrature over supports: known integrals to error bars, cells, masks, bad combos."""
import math

import numpy as np
import pytest
import sympy as sp

from isval_sym.domains import cell_of, sample_support, where_mask
from isval_sym.errors import SpecError
from isval_sym.model import Param
from isval_sym.qmc import replicate_seeds
from isval_sym.spec import load_spec_text

from specbuild import mk

U1, U2, U3 = sp.symbols("u1 u2 u3", positive=True)
X, Y, Z = sp.symbols("x y z", real=True)


def sphere_spec(where=()):
    z = 1 - 2 * U1
    phi = 2 * sp.pi * U2
    r = sp.sqrt(1 - z ** 2)
    return mk((U1, U2), (X, Y, Z), (r * sp.cos(phi), r * sp.sin(phi), z), 1 / (4 * sp.pi), where=where)


def rqmc(spec, f, params=np.zeros(0), n=2 ** 12, r=8, warp=False):
    """Mean and standard error of sum(weight * f(x) * inside) over r scrambles."""
    vals = []
    for s in replicate_seeds(11, r):
        S = sample_support(spec, params, n, s, warp=warp)
        vals.append(np.sum(S.weight * np.where(S.inside, f(S.x), 0.0)))
    return float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(r))


def test_sphere_area_and_second_moment():
    spec = sphere_spec()
    S = sample_support(spec, np.zeros(0), 1000, 0)
    assert S.x.shape == (1024, 3)
    assert np.allclose(np.linalg.norm(S.x, axis=1), 1.0)
    assert np.isclose(np.sum(S.weight * S.inside), 4 * np.pi, rtol=1e-13)
    I, se = rqmc(spec, lambda x: x[:, 2] ** 2)
    assert abs(I - 4 * np.pi / 3) <= 5 * se + 1e-12 and se < 1e-4
    I, se = rqmc(spec, lambda x: x[:, 0] ** 2 * x[:, 1] ** 2)       # ∫x²y² = 4π/15
    assert abs(I - 4 * np.pi / 15) <= 5 * se + 1e-12 and se < 1e-3


def test_warp_keeps_boundary_singularity_error_bars_honest():
    spec = mk((U1,), (X,), (U1 ** 2,), sp.Integer(1), measure="lebesgue", domain="box", box=((X, 0, 1),))
    f = lambda x: 1 / (2 * np.sqrt(x[:, 0]))                        # ∫_0^1 = 1, infinite variance plain
    I, se = rqmc(spec, f, warp=True)
    assert abs(I - 1) <= 5 * se + 1e-12 and se < 1e-5
    I, se = rqmc(spec, lambda x: x[:, 0] ** 2, warp=True)           # smooth: still right, less exact
    assert abs(I - 1 / 3) <= 5 * se + 1e-12 and se < 1e-4
    S = sample_support(spec, np.zeros(0), 1024, 0, warp=True)
    assert np.array_equal(cell_of(spec, S.x, np.zeros(0)), S.cell) and S.x.min() > 0


def test_sphere_where_hemisphere():
    spec = sphere_spec(where=(Z > 0,))
    I, se = rqmc(spec, lambda x: x[:, 2] / np.pi)                    # cosine lobe
    assert abs(I - 1.0) <= 5 * se + 1e-12 and se < 1e-4
    assert np.array_equal(where_mask(spec, np.array([[0, 0, 1.0], [0, 0, -1.0]]), np.zeros(0)),
                          [True, False])


def test_sphere_cells_equal_area_and_named():
    spec = sphere_spec()
    S = sample_support(spec, np.zeros(0), 4096, 3)
    assert S.n_cells == 16 and len(S.cell_names) == 16
    assert np.array_equal(np.bincount(S.cell, minlength=16), np.full(16, 256))   # net property
    assert np.array_equal(cell_of(spec, S.x, np.zeros(0)), S.cell)
    assert S.cell_names[0] == "z∈[-1,-0.5), φ∈[0,π/2)"
    assert S.cell_names[15] == "z∈[0.5,1), φ∈[3π/2,2π)"
    pts = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.1], [np.nan, 0, 0]])
    # z=1 -> top band, φ=0 -> sector 0; (0,-1,0): z band 2, φ=3π/2 -> sector 3
    assert cell_of(spec, pts, np.zeros(0)).tolist() == [12, 8, 11, -1, -1]


def test_box_infinite_bounds_gaussian_and_exponential():
    spec = mk((U1,), (X,), (sp.sqrt(2) * sp.erfinv(2 * U1 - 1),), sp.Integer(1),
              measure="lebesgue", domain="box", box=((X, -sp.oo, sp.oo),))
    I, se = rqmc(spec, lambda x: np.exp(-x[:, 0] ** 2), n=2 ** 14)
    assert abs(I - math.sqrt(math.pi)) <= 5 * se + 1e-12 and se < 1e-8
    half = mk((U1,), (X,), (-sp.log(U1),), sp.Integer(1), measure="lebesgue", domain="box",
              box=((X, sp.Integer(2), sp.oo),))
    I, se = rqmc(half, lambda x: np.exp(-x[:, 0]))
    assert abs(I - math.exp(-2)) <= 5 * se + 1e-12 and se < 1e-5
    low = mk((U1,), (X,), (sp.log(U1),), sp.Integer(1), measure="lebesgue", domain="box",
             box=((X, -sp.oo, sp.Integer(0)),))
    I, se = rqmc(low, lambda x: np.exp(x[:, 0]))
    assert abs(I - 1.0) <= 5 * se + 1e-12 and se < 1e-5
    S = sample_support(spec, np.zeros(0), 1024, 0)
    # cells are quartiles in t; the scale comes from T, so each holds a quarter of the points
    assert np.array_equal(np.bincount(S.cell, minlength=4), np.full(4, 256))
    # c, s are T's median and half IQR (from 256 points): each cell holds ~ a quarter of the mass
    S = sample_support(spec, np.zeros(0), 2 ** 14, 0)
    mass = np.bincount(S.cell, weights=S.weight * np.exp(-S.x[:, 0] ** 2 / 2) / math.sqrt(2 * math.pi),
                       minlength=4)
    assert np.allclose(mass, 0.25, atol=5e-3)
    assert S.cell_names[0].startswith("x∈[-∞,") and S.cell_names[3].endswith(",∞)")


def test_box_bounds_in_params_and_density_measure():
    a = sp.Symbol("a", positive=True)
    spec = mk((U1, U2), (X, Y), (a * U1, U2), 1 / a, measure="lebesgue", domain="box",
              box=((X, sp.Integer(0), a), (Y, sp.Integer(-1), sp.Integer(1))),
              params=(Param("a", a, sp.Rational(1, 2), sp.Integer(3)),))
    S = sample_support(spec, np.array([2.5]), 256, 0)
    assert np.isclose(S.weight.sum(), 5.0, rtol=1e-13)
    assert S.x[:, 0].max() <= 2.5 and S.x[:, 1].min() >= -1
    assert S.n_cells == 16 and S.cell_names[0] == "x∈[0,0.625), y∈[-1,-0.5)"
    assert cell_of(spec, np.array([[2.6, 0.0], [2.4, 0.9], [0.1, -0.9]]), np.array([2.5])).tolist() == [-1, 15, 0]
    th, ph = sp.symbols("theta phi", real=True)
    dens = mk((U1, U2), (th, ph), (sp.acos(1 - 2 * U1), 2 * sp.pi * U2), 1 / (4 * sp.pi),
              measure="density", density=sp.sin(th), domain="box",
              box=((th, sp.Integer(0), sp.pi), (ph, sp.Integer(0), 2 * sp.pi)))
    I, se = rqmc(dens, lambda x: np.ones(len(x)))
    assert abs(I - 4 * np.pi) <= 5 * se + 1e-12 and se < 1e-3


def test_unsupported_combinations_raise_spec_error():
    """The support is validated once, when the spec is loaded (``Domain.check_layout``)."""
    head = "name: t\ndescription: t\ninputs: [u1, u2]\n"
    cases = [
        ("output: [{x: u1}, {y: u2}, {z: u1}]\nmeasure: surface\npdf: 1\n"
         "support: {domain: box, box: {x: [0, 1], y: [0, 1], z: [0, 1]}}\n", "measure surface needs"),
        ("output: [{x: u1}, {y: u2}]\nmeasure: lebesgue\npdf: 1\nsupport: {domain: sphere}\n", "sphere needs"),
        ("output: [{x: u1}, {y: u2}]\nmeasure: lebesgue\npdf: 1\nsupport: {domain: box, box: {x: [0, 1]}}\n",
         "support.box.y"),
        ("output: [{x: u1}, {y: u2}, {z: u1}]\nmeasure: surface\npdf: 1\n"
         "support: {domain: sphere, box: {x: [0, 1]}}\n", "a sphere domain takes no box"),
    ]
    for body, msg in cases:
        with pytest.raises(SpecError, match="support") as err:
            load_spec_text(head + body, "bad.yaml")
        assert msg in str(err.value), (msg, str(err.value))


