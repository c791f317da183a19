"""float32 uniform sphere through (theta, phi) with theta = acos(1 - 2 u1) computed as
acos(1 - 2 u1 * (1 + 2^-23)): NaN at u1 = 0 (an exact edge of the input cube; sanity)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    z = F(1) - F(2) * u[:, 0]
    z = np.where(u[:, 0] == 0, F(1) + F(2.0 ** -23), z)      # BUG: 1 + ulp at u1 = 0
    r = np.sqrt(F(1) - z * z)                                # NaN there
    phi = F(2 * np.pi) * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def pdf(x, params):
    return np.full(len(x), F(1 / (4 * np.pi)))
