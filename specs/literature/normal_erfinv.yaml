name: lit_normal_erfinv
description: >-
  Normal distribution by inversion with the inverse error function (Devroye 1986,
  "Non-Uniform Random Variate Generation", ch. II.2.1; Giles 2012, "Approximating the
  erfinv function", GPU Computing Gems): x = mu + sigma sqrt(2) erfinv(2 u1 - 1); pdf
  exp(-(x - mu)^2/(2 sigma^2))/(sigma sqrt(2 pi)). Inverse: u1 = (1 + erf((x - mu)/(sigma sqrt 2)))/2.
inputs: [u1]
params:
  mu: [-2, 2]
  sigma: [0.1, 3]
output:
  - x: mu + sigma*sqrt(2)*erfinv(2*u1 - 1)
measure: lebesgue
pdf: exp(-(x - mu)**2/(2*sigma**2))/(sigma*sqrt(2*pi))
support:
  domain: box
  box: {x: [-oo, oo]}
inverse:
  u1: (1 + erf((x - mu)/(sigma*sqrt(2))))/2
expect: {verdict: PROVED}
