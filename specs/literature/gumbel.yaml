name: lit_gumbel
description: >-
  Gumbel (type I extreme value) distribution by inversion (Gumbel 1958, "Statistics of
  Extremes"; Devroye 1986, ch. II.2.1): F(x) = exp(-exp(-(x - mu)/beta)), so
  x = mu - beta log(-log(u1)) and the pdf is exp(-(z + exp(-z)))/beta with
  z = (x - mu)/beta. Inverse: u1 = exp(-exp(-(x - mu)/beta)).
inputs: [u1]
params:
  mu: [-2, 2]
  beta: [0.2, 3]
output:
  - x: mu - beta*log(-log(u1))
measure: lebesgue
pdf: exp(-((x - mu)/beta + exp(-(x - mu)/beta)))/beta
support:
  domain: box
  box: {x: [-oo, oo]}
inverse:
  u1: exp(-exp(-(x - mu)/beta))
expect: {verdict: PROVED}
