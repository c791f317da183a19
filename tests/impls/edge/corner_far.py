"""Off the support by 1e-3 at the exact edge u1 = 1 - 2^-53: beyond the edge bound, FAILED."""
from _cone import U_HI, make

sample, pdf = make(1e-3, lambda u: u[:, 0] == U_HI)
