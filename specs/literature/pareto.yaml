name: lit_pareto
description: >-
  Pareto distribution by inversion (Devroye 1986, "Non-Uniform Random Variate
  Generation", ch. II.2.1): F(x) = 1 - (xm/x)^a on [xm, oo), so x = xm (1 - u1)^(-1/a)
  and the pdf is a xm^a/x^(a+1). Inverse: u1 = 1 - (xm/x)^a.
inputs: [u1]
params:
  xm: [0.5, 3]
  a: [0.5, 5]
output:
  - x: xm*(1 - u1)**(-1/a)
measure: lebesgue
pdf: a*xm**a/x**(a + 1)
support:
  domain: box
  box: {x: [xm, oo]}
inverse:
  u1: 1 - (xm/x)**a
expect: {verdict: PROVED}
