"""GGX microfacet normal sampling, vectorised numpy (params[:, 0] = alpha)."""
import numpy as np


def _D_cos(z, alpha):
    a2 = alpha * alpha
    d = (a2 - 1.0) * z * z + 1.0
    return np.where(z > 0, a2 * z / (np.pi * d * d), 0.0)


def sample(u, params):
    alpha = params[:, 0]
    q = 1.0 + (alpha ** 2 - 1.0) * u[:, 0]
    ct = np.sqrt((1.0 - u[:, 0]) / q)
    st = alpha * np.sqrt(u[:, 0] / q)
    phi = 2.0 * np.pi * u[:, 1]
    x = np.column_stack([st * np.cos(phi), st * np.sin(phi), ct])
    return x, _D_cos(ct, alpha)


def pdf(x, params):
    return _D_cos(x[:, 2], params[:, 0])
