name: lit_power
description: >-
  Power-function distribution on [0, 1] (the maximum of n+1 uniforms; Devroye 1986,
  "Non-Uniform Random Variate Generation", ch. II.2.1): F(x) = x^(n+1), so
  x = u1^(1/(n+1)) and the pdf is (n+1) x^n. n = 1 is the linear ramp 2x. Inverse: u1 = x^(n+1).
inputs: [u1]
params:
  n: [0, 8]
output:
  - x: u1**(1/(n + 1))
measure: lebesgue
pdf: (n + 1)*x**n
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: x**(n + 1)
expect: {verdict: PROVED}
