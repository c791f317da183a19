name: truncated_exponential
description: >-
  Inversion sampling of the exponential distribution truncated to [0, b] (the inverse
  cdf method of pbrt-v4 sampling.h, SampleExponential, with the cdf rescaled to the
  interval): F(x) = (1 - exp(-lam x))/(1 - exp(-lam b)), so
  x = -log(1 - u1 (1 - exp(-lam b)))/lam and the pdf is lam exp(-lam x)/(1 - exp(-lam b))
  on [0, b]. Inverse: u1 = F(x).
inputs: [u1]
params:
  lam: [0.1, 10]
  b: [0.5, 4]
output:
  - x: -log(1 - u1*(1 - exp(-lam*b)))/lam
measure: lebesgue
pdf: lam*exp(-lam*x)/(1 - exp(-lam*b))
support:
  domain: box
  box: {x: [0, b]}
inverse:
  u1: (1 - exp(-lam*x))/(1 - exp(-lam*b))
expect: {verdict: VERIFIED}
