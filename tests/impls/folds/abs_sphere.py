"""Uniform sphere with z = |1 - 2 u1| (fold onto the upper hemisphere)."""
import numpy as np


def sample(u, params):
    z = np.abs(1.0 - 2.0 * u[:, 0])  # BUG: should be 1 - 2 u1
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def pdf(x, params):
    return np.full(len(x), 1.0 / (4.0 * np.pi))
