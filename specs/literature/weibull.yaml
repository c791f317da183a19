name: lit_weibull
description: >-
  Weibull distribution by inversion (Devroye 1986, "Non-Uniform Random Variate
  Generation", ch. II.2.1): F(x) = 1 - exp(-(x/lam)^k), so x = lam (-log(1 - u1))^(1/k)
  and the pdf is (k/lam) (x/lam)^(k-1) exp(-(x/lam)^k) on [0, oo). Inverse: u1 = F(x).
inputs: [u1]
params:
  lam: [0.2, 5]
  k: [0.5, 5]
output:
  - x: lam*(-log(1 - u1))**(1/k)
measure: lebesgue
pdf: k/lam*(x/lam)**(k - 1)*exp(-(x/lam)**k)
support:
  domain: box
  box: {x: [0, oo]}
inverse:
  u1: 1 - exp(-(x/lam)**k)
expect: {verdict: PROVED}
