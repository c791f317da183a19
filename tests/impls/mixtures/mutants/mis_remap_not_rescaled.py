"""MUTANT of tests/impls/mixtures/mis_cosine_uniform.py."""
"""One-sample MIS of cosine and uniform hemisphere sampling (c = 3/10, 7/10), numpy; sample returns (x, pdf)."""
import numpy as np

C1 = 0.3


def _pdf(z):
    return np.where(z > 0, C1 * z / np.pi + (1 - C1) / (2 * np.pi), 0.0)


def sample(u, params):
    s, phi = u[:, 0], 2.0 * np.pi * u[:, 1]
    cos_branch = s < C1
    t = np.where(cos_branch, s, (s - C1) / (1 - C1))  # MUTANT: cosine branch reuses s
    r = np.where(cos_branch, np.sqrt(t), np.sqrt(np.maximum(0.0, t * (2 - t))))
    z = np.where(cos_branch, np.sqrt(np.maximum(0.0, 1 - t)), 1 - t)
    x = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    return x, _pdf(z)


def pdf(x, params):
    return _pdf(x[:, 2])
