"""One-sample MIS of cosine and uniform hemisphere sampling (c = 3/10, 7/10) in float32 numpy,
as GPU-style code computes it; precision is detected from the returned dtype."""
import numpy as np

F = np.float32
C1 = F(0.3)
PI = F(np.pi)


def _pdf(z):
    return np.where(z > 0, C1 * z / PI + (F(1) - C1) / (F(2) * PI), F(0)).astype(F)


def sample(u, params):
    u = u.astype(F)
    s, phi = u[:, 0], F(2) * PI * u[:, 1]
    cos_branch = s < C1
    t = np.where(cos_branch, s / C1, (s - C1) / (F(1) - C1)).astype(F)
    r = np.where(cos_branch, np.sqrt(t), np.sqrt(np.maximum(F(0), t * (F(2) - t))))
    z = np.where(cos_branch, np.sqrt(np.maximum(F(0), F(1) - t)), F(1) - t)
    x = np.column_stack([r * np.cos(phi), r * np.sin(phi), z]).astype(F)
    return x, _pdf(z)


def pdf(x, params):
    return _pdf(x[:, 2].astype(F))
