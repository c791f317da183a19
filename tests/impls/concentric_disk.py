"""Concentric square-to-disk map, vectorised numpy; sample returns x only."""
import numpy as np


def sample(u, params):
    a = 2.0 * u[:, 0] - 1.0
    b = 2.0 * u[:, 1] - 1.0
    wide = np.abs(a) > np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(wide, a, b)
        theta = np.where(wide, np.pi / 4 * (b / a), np.pi / 2 - np.pi / 4 * (a / b))
    theta = np.where((a == 0) & (b == 0), 0.0, theta)
    return np.column_stack([r * np.cos(theta), r * np.sin(theta)])


def pdf(x, params):
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1.0, 1.0 / np.pi, 0.0)
