"""float32 uniform hemisphere with the sphere's constant 1/(4 pi) (wrong constant: pdf-vs-reference)."""
import numpy as np
from _ref import load

_ref = load("uniform_hemisphere")
sample = _ref.sample_f32


def pdf(x, params):
    x = np.asarray(x, dtype=np.float32)
    return np.where(x[:, 2] > 0, np.float32(1 / (4 * np.pi)), np.float32(0))   # BUG: 1/(2 pi)
