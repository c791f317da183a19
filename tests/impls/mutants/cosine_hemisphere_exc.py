"""MUTANT (exception): pdf() uses math.sqrt, which fails on arrays."""
import math

import numpy as np


def sample(u, params):
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1.0 - u[:, 0])])


def pdf(x, params):
    z = math.sqrt(1.0 - x[:, 0] ** 2 - x[:, 1] ** 2)   # BUG: TypeError on arrays
    return z / math.pi
