"""float32 cosine hemisphere whose pdf is 1% too large (pdf-vs-reference)."""
import numpy as np
from _ref import load

_ref = load("cosine_hemisphere")
sample = _ref.sample_f32


def pdf(x, params):
    return _ref.pdf_f32(x, params) * np.float32(1.01)    # BUG: 1% scale error
