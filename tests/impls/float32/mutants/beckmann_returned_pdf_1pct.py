"""float32 Beckmann whose sample() returns a pdf 1% too small alongside x (sanity: returned pdf)."""
import numpy as np
from _ref import load

_ref = load("beckmann")
pdf = _ref.pdf_f32


def sample(u, params):
    x = _ref.sample_f32(u, params)
    return x, _ref.pdf_f32(x, params) * np.float32(0.99)    # BUG: 1% scale error in the returned pdf
