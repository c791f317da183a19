"""MUTANT (returned pdf != pdf(x)): sample() returns D(m) but forgets the cos(theta_m)
factor that pdf() has; a renderer using the returned value is biased."""
import numpy as np


def _D(z, alpha):
    a2 = alpha * alpha
    d = (a2 - 1.0) * z * z + 1.0
    return a2 / (np.pi * d * d)


def sample(u, params):
    alpha = params[:, 0]
    q = 1.0 + (alpha ** 2 - 1.0) * u[:, 0]
    ct = np.sqrt((1.0 - u[:, 0]) / q)
    st = alpha * np.sqrt(u[:, 0] / q)
    phi = 2.0 * np.pi * u[:, 1]
    x = np.column_stack([st * np.cos(phi), st * np.sin(phi), ct])
    return x, _D(ct, alpha)          # BUG: should be _D(ct, alpha) * ct


def pdf(x, params):
    z = x[:, 2]
    return np.where(z > 0, _D(z, params[:, 0]) * z, 0.0)
