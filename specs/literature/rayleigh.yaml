name: lit_rayleigh
description: >-
  Rayleigh distribution by inversion (Devroye 1986, "Non-Uniform Random Variate
  Generation", ch. II.2.1): F(x) = 1 - exp(-x^2/(2 sigma^2)), so
  x = sigma sqrt(-2 log(1 - u1)) and the pdf is x/sigma^2 exp(-x^2/(2 sigma^2)) on [0, oo).
  Inverse: u1 = F(x).
inputs: [u1]
params:
  sigma: [0.1, 5]
output:
  - x: sigma*sqrt(-2*log(1 - u1))
measure: lebesgue
pdf: x/sigma**2*exp(-x**2/(2*sigma**2))
support:
  domain: box
  box: {x: [0, oo]}
inverse:
  u1: 1 - exp(-x**2/(2*sigma**2))
expect: {verdict: PROVED}
