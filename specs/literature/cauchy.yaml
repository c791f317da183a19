name: lit_cauchy
description: >-
  Cauchy distribution by inversion (Devroye 1986, "Non-Uniform Random Variate
  Generation", ch. II.2.1, example 2.1): x = x0 + g tan(pi (u1 - 1/2)), pdf
  1/(pi g (1 + ((x - x0)/g)^2)) on the real line. Inverse: u1 = 1/2 + atan((x - x0)/g)/pi.
inputs: [u1]
params:
  x0: [-2, 2]
  g: [0.1, 5]
output:
  - x: x0 + g*tan(pi*(u1 - 1/2))
measure: lebesgue
pdf: 1/(pi*g*(1 + ((x - x0)/g)**2))
support:
  domain: box
  box: {x: [-oo, oo]}
inverse:
  u1: 1/2 + atan((x - x0)/g)/pi
expect: {verdict: PROVED}
