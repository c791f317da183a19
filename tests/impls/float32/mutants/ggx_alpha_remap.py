"""float32 GGX normal sampled with alpha^2 where the pdf uses alpha (roughness remapped in one
place only: self-consistency)."""
import numpy as np
from _ref import load

_ref = load("ggx_isotropic")
pdf = _ref.pdf_f32


def sample(u, params):
    p = np.asarray(params, dtype=np.float32).reshape(len(u), -1)
    return _ref.sample_f32(u, p * p)     # BUG: sampled with alpha^2
