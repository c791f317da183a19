"""Seeded Sobol point sets: shapes, ranges, determinism, independence of replicates."""
import numpy as np
import sympy as sp

from isval_sym.model import Measure, Param, Spec, Support
from isval_sym.qmc import (input_param_points, param_grid, pow2_at_least, replicate_seeds,
                           replicates, sobol)


def _spec(params):
    u1, u2 = sp.symbols("u1 u2", positive=True)
    x, y = sp.symbols("x y", real=True)
    return Spec(path="<test>", source_sha256="0" * 64, name="t", description="t",
                inputs=(u1, u2), input_pdf=sp.Integer(1), params=tuple(params), lets=(),
                outputs=(x, y), transform_raw=(u1, u2), transform=(u1, u2),
                measure=Measure("lebesgue"), pdf=sp.Integer(1),
                support=Support("box", ((x, sp.Integer(0), sp.Integer(1)), (y, sp.Integer(0), sp.Integer(1)))))


def _param(name, lo, hi):
    sym = sp.Symbol(name, positive=True) if lo > 0 else sp.Symbol(name, real=True)
    return Param(name, sym, sp.sympify(lo), sp.sympify(hi))


def test_sobol_power_of_two_open_unit_cube_and_deterministic():
    assert pow2_at_least(1000) == 1024 and pow2_at_least(1024) == 1024 and pow2_at_least(0) == 1
    a = sobol(3, 1000, 7)
    assert a.shape == (1024, 3)
    assert a.min() > 0.0 and a.max() < 1.0
    assert np.array_equal(a, sobol(3, 1000, 7))
    assert not np.array_equal(a, sobol(3, 1000, 8))
    # a (0, m, d)-net: every dyadic interval of length 1/1024 of each axis holds one point
    for k in range(3):
        assert np.array_equal(np.sort(np.floor(a[:, k] * 1024)), np.arange(1024))
    # 53-bit digits: not stuck on scipy's default 2**-30 grid (a bias shared by all scrambles)
    assert len(np.unique(np.round(a[:, 0] * 2 ** 30) - a[:, 0] * 2 ** 30)) > 1000



def test_kept_sets_are_scipys_points_and_each_call_owns_its_array():
    """A kept set (sobol keeps small ones) is scipy's scrambled Sobol set, exactly, and a
    caller changing its array changes no other call's; a set too large to keep is the same."""
    from scipy.stats import qmc
    for dim, n in ((2, 256), (3, 2 ** 16)):            # kept, and over KEPT_VALUES
        want = np.clip(qmc.Sobol(d=dim, scramble=True, bits=53, seed=11).random_base2(int(np.log2(n))),
                       2.0 ** -40, 1 - 2.0 ** -40)
        a = sobol(dim, n, 11)
        assert np.array_equal(a, want) and a.flags.writeable
        a[:] = 0.5
        assert np.array_equal(sobol(dim, n, 11), want)

def test_replicates_are_independent_scrambles():
    seeds = replicate_seeds(3, 5)
    assert len(set(seeds)) == 5 and seeds == replicate_seeds(3, 5)
    reps = replicates(2, 256, 3, 5)
    assert len(reps) == 5 and all(r.shape == (256, 2) for r in reps)
    means = [r[:, 0] ** 2 for r in reps]
    ests = np.array([m.mean() for m in means])
    assert len(np.unique(ests)) == 5                      # different scrambles
    assert abs(ests.mean() - 1 / 3) < 5 * ests.std(ddof=1) / np.sqrt(5) + 1e-12


def test_input_param_points_map_params_to_box():
    spec = _spec([_param("a", -2, 3), _param("b", sp.pi / 2, sp.pi)])
    u, P = input_param_points(spec, 500, 1)
    assert u.shape == (512, 2) and P.shape == (512, 2)
    assert 0 < u.min() and u.max() < 1
    assert -2 <= P[:, 0].min() and P[:, 0].max() <= 3 and P[:, 0].max() - P[:, 0].min() > 4.9
    assert np.pi / 2 <= P[:, 1].min() and P[:, 1].max() <= np.pi


def test_param_grid_has_centre_and_points_in_box():
    spec = _spec([_param("a", -2, 3), _param("b", 1, 2)])
    g = param_grid(spec, 4, 0)
    assert g.shape == (4, 2)
    assert np.allclose(g[0], [0.5, 1.5])
    assert np.all(g[:, 0] >= -2) and np.all(g[:, 0] <= 3) and np.all(g[:, 1] >= 1) and np.all(g[:, 1] <= 2)
    assert len({tuple(r) for r in g}) == 4
    assert np.array_equal(g, param_grid(spec, 4, 0))
    assert param_grid(_spec([]), 4, 0).shape == (1, 0)
