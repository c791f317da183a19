"""Off the support by 1e-9 at the exact edge u1 = 1 - 2^-53 only: an edge warning."""
from _cone import U_HI, make

sample, pdf = make(1e-9, lambda u: u[:, 0] == U_HI)
