"""Polar uniform disk, vectorised numpy: sample(u (N, 2), params) -> (N, 2), pdf(x, params) -> (N,)."""
import numpy as np


def sample(u, params):
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def pdf(x, params):
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1.0, 1.0 / np.pi, 0.0)
