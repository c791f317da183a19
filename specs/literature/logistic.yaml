name: lit_logistic
description: >-
  Logistic distribution by inversion (Devroye 1986, "Non-Uniform Random Variate
  Generation", ch. II.2.1): F(x) = 1/(1 + exp(-(x - mu)/s)), so x = mu + s log(u1/(1 - u1))
  and the pdf is exp(-(x - mu)/s)/(s (1 + exp(-(x - mu)/s))^2), written in the equivalent
  even form exp(-|x - mu|/s)/(s (1 + exp(-|x - mu|/s))^2) that does not overflow in
  float64 in the far tails.
  Inverse: u1 = F(x).
inputs: [u1]
params:
  mu: [-2, 2]
  s: [0.1, 3]
output:
  - x: mu + s*log(u1/(1 - u1))
measure: lebesgue
pdf: exp(-Abs(x - mu)/s)/(s*(1 + exp(-Abs(x - mu)/s))**2)
support:
  domain: box
  box: {x: [-oo, oo]}
inverse:
  u1: 1/(1 + exp(-(x - mu)/s))
expect: {verdict: PROVED}
