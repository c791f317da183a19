"""Cosine-weighted hemisphere (Malley, polar disk map), vectorised numpy; sample returns (x, pdf)."""
import numpy as np


def sample(u, params):
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    z = np.sqrt(np.maximum(0.0, 1.0 - u[:, 0]))
    x = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    return x, z / np.pi


def pdf(x, params):
    return np.where(x[:, 2] > 0, x[:, 2] / np.pi, 0.0)
