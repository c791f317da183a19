"""Off the support by 1e-9 for u1 > 0.999 (Sobol points, not only exact edges): FAILED."""
from _cone import make

sample, pdf = make(1e-9, lambda u: u[:, 0] > 0.999)
