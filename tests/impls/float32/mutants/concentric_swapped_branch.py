"""float32 concentric disk with the |a| <= |b| branch copy-pasted (fold; coverage)."""
import numpy as np

F = np.float32


def sample(u, params):
    u = np.asarray(u, dtype=F)
    a = F(2) * u[:, 0] - F(1)
    b = F(2) * u[:, 1] - F(1)
    wide = np.abs(a) > np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(wide, a, b)
        theta = np.where(wide, F(np.pi / 4) * (b / a), F(np.pi / 4) * (a / b))  # BUG: pi/2 - ... missing
    theta = np.where((a == 0) & (b == 0), F(0), theta).astype(F)
    return np.column_stack([r * np.cos(theta), r * np.sin(theta)])


def pdf(x, params):
    x = np.asarray(x, dtype=F)
    return np.where(x[:, 0] ** 2 + x[:, 1] ** 2 < 1, F(1 / np.pi), F(0))
