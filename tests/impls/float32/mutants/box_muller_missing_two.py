"""float32 Box-Muller with r = sqrt(-log u1) (the 2 is missing: self-consistency)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    r = np.sqrt(-np.log(np.maximum(u[:, 0], F(1e-38))))    # BUG: sqrt(-2 log u1)
    phi = F(2 * np.pi) * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def pdf(x, params):
    x = np.asarray(x, dtype=F)
    return np.exp(-(x[:, 0] ** 2 + x[:, 1] ** 2) / F(2)) / F(2 * np.pi)
