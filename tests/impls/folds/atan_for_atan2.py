"""Uniform sphere in (theta, phi) with phi = atan(y/x) instead of atan2 (fold in phi)."""
import numpy as np


def sample(u, params):
    z = 1.0 - 2.0 * u[:, 0]
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    x, y = r * np.cos(2 * np.pi * u[:, 1]), r * np.sin(2 * np.pi * u[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.arctan(y / x)  # BUG: should be arctan2(y, x)
    phi = np.where(phi < 0, phi + 2 * np.pi, phi)
    return np.column_stack([np.arccos(z), phi])


def pdf(x, params):
    return np.full(len(x), 1.0 / (4.0 * np.pi))
