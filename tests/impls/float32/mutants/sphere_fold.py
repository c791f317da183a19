"""float32 uniform sphere with z = |1 - 2 u1| (fold onto the upper hemisphere; coverage)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    z = np.abs(F(1) - F(2) * u[:, 0])  # BUG: should be 1 - 2 u1
    r = np.sqrt(np.maximum(F(0), F(1) - z * z))
    phi = F(2 * np.pi) * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def pdf(x, params):
    return np.full(len(x), F(1 / (4 * np.pi)))
