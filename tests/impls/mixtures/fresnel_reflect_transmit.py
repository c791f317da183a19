"""Fresnel (Schlick, F0 = 1/25) reflect/transmit selection on a cosine-weighted direction, numpy."""
import numpy as np


def _F(c):
    return 1 / 25 + 24 / 25 * (1 - c) ** 5


def sample(u, params):
    s, u1, u2 = u[:, 0], u[:, 1], u[:, 2]
    c = np.sqrt(1 - u1)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    z = np.where(s < _F(c), c, -c)          # reflect with probability F(c), else transmit
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def pdf(x, params):
    z = x[:, 2]
    return np.where(z > 0, _F(z) * z / np.pi, (1 - _F(-z)) * (-z) / np.pi)
