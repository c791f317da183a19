"""float32 polar disk with u1 clamped to <= 0.9 (a constant map on 10% of the cube: the
FD Jacobian is exactly degenerate there, and it is a bug, not round-off: self-consistency)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    r = np.sqrt(np.minimum(u[:, 0], F(0.9)))          # BUG: clamp
    phi = F(2 * np.pi) * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def pdf(x, params):
    x = np.asarray(x, dtype=F)
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1, F(1 / np.pi), F(0))
