name: lit_exponential
description: >-
  Exponential distribution by inversion of its cdf (Devroye 1986, "Non-Uniform Random
  Variate Generation", ch. II.2.1): F(x) = 1 - exp(-lam x), so x = -log(1 - u1)/lam and
  the pdf is lam exp(-lam x) on [0, oo). Inverse: u1 = 1 - exp(-lam x).
inputs: [u1]
params:
  lam: [0.1, 10]
output:
  - x: -log(1 - u1)/lam
measure: lebesgue
pdf: lam*exp(-lam*x)
support:
  domain: box
  box: {x: [0, oo]}
inverse:
  u1: 1 - exp(-lam*x)
expect: {verdict: PROVED}
