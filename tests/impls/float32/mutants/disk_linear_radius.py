"""float32 polar disk with r = u1 instead of sqrt(u1), pdf still 1/pi (self-consistency)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    r = u[:, 0]                              # BUG: sqrt(u1)
    phi = F(2 * np.pi) * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def pdf(x, params):
    x = np.asarray(x, dtype=F)
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1, F(1 / np.pi), F(0))
