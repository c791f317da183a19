"""Polar uniform disk with the wrong sin(phi) sign in the fourth quadrant (fold onto the first)."""
import numpy as np


def sample(u, params):
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    c = np.cos(phi)
    s = np.sqrt(np.maximum(0.0, 1.0 - c * c))
    s = np.where((phi >= np.pi) & (phi < 1.5 * np.pi), -s, s)  # BUG: phi >= 1.5 pi needs -s too
    return np.column_stack([r * c, r * s])


def pdf(x, params):
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1.0, 1.0 / np.pi, 0.0)
