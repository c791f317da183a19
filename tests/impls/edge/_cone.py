"""Correct float64 uniform cone, but z lowered by ``offset`` where ``where(u)`` holds:
a sample just off the support (z > cos_theta_max) there."""
import importlib.util
import os

import numpy as np

_p = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "generated", "numpy",
                  "uniform_cone.py")
_s = importlib.util.spec_from_file_location("isval_gen_uniform_cone", _p)
_ref = importlib.util.module_from_spec(_s)
_s.loader.exec_module(_ref)
U_HI = 1.0 - 2.0 ** -53


def make(offset, where):
    def sample(u, params):
        x = _ref.sample(u, params)
        p = np.asarray(params, dtype=float).reshape(len(u), -1)
        hit = where(np.asarray(u))
        x[hit, 2] = p[hit, 0] - offset        # just below the cone's boundary
        return x
    return sample, _ref.pdf
