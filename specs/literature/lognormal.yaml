name: lit_lognormal
description: >-
  Log-normal distribution, the exponential of an erfinv normal (Johnson, Kotz and
  Balakrishnan 1994, "Continuous Univariate Distributions", vol. 1, ch. 14):
  x = exp(mu + sigma sqrt(2) erfinv(2 u1 - 1)); pdf exp(-(log x - mu)^2/(2 sigma^2))/(x sigma
  sqrt(2 pi)) on (0, oo). Inverse: u1 = (1 + erf((log x - mu)/(sigma sqrt 2)))/2.
inputs: [u1]
params:
  mu: [-1, 1]
  sigma: [0.1, 1.5]
output:
  - x: exp(mu + sigma*sqrt(2)*erfinv(2*u1 - 1))
measure: lebesgue
pdf: exp(-(log(x) - mu)**2/(2*sigma**2))/(x*sigma*sqrt(2*pi))
support:
  domain: box
  box: {x: [0, oo]}
inverse:
  u1: (1 + erf((log(x) - mu)/(sigma*sqrt(2))))/2
expect: {verdict: PROVED}
