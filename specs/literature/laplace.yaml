name: lit_laplace
description: >-
  Laplace (double exponential) distribution by inversion (Devroye 1986, "Non-Uniform
  Random Variate Generation", ch. II.2.1): x = mu + b log(2 u1) for u1 < 1/2 and
  mu - b log(2 (1 - u1)) otherwise; pdf exp(-|x - mu|/b)/(2b). Inverse: u1 =
  exp((x - mu)/b)/2 on x < mu, 1 - exp(-(x - mu)/b)/2 on x >= mu.
inputs: [u1]
params:
  mu: [-2, 2]
  b: [0.1, 3]
output:
  - x: where(u1 < 1/2, mu + b*log(2*u1), mu - b*log(2*(1 - u1)))
measure: lebesgue
pdf: exp(-Abs(x - mu)/b)/(2*b)
support:
  domain: box
  box: {x: [-oo, oo]}
inverse:
  u1: where(x < mu, exp((x - mu)/b)/2, 1 - exp(-(x - mu)/b)/2)
expect: {verdict: PROVED}
