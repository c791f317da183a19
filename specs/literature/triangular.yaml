name: lit_triangular
description: >-
  Triangular distribution on [0, 1] with mode c by piecewise inversion (Devroye 1986,
  "Non-Uniform Random Variate Generation", ch. II.2.1; Kotz and van Dorp 2004, "Beyond
  Beta", ch. 1): x = sqrt(c u1) if u1 < c, else 1 - sqrt((1 - c)(1 - u1)); pdf 2x/c on
  x < c and 2(1 - x)/(1 - c) on x >= c. Inverse: u1 = x^2/c, resp. 1 - (1 - x)^2/(1 - c).
inputs: [u1]
params:
  c: [0.1, 0.9]
output:
  - x: where(u1 < c, sqrt(c*u1), 1 - sqrt((1 - c)*(1 - u1)))
measure: lebesgue
pdf: where(x < c, 2*x/c, 2*(1 - x)/(1 - c))
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: where(x < c, x**2/c, 1 - (1 - x)**2/(1 - c))
expect: {verdict: PROVED}
