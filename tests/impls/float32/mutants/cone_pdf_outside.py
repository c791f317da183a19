"""float32 uniform cone whose pdf is the cone's constant on the whole sphere (pdf outside the
image: pdf-vs-reference, over the support)."""
import numpy as np
from _ref import load

_ref = load("uniform_cone")
sample = _ref.sample_f32


def pdf(x, params):
    p = np.asarray(params, dtype=np.float32).reshape(len(x), -1)
    return np.float32(1) / (np.float32(2 * np.pi) * (np.float32(1) - p[:, 0]))   # BUG: no z > cos_max test
