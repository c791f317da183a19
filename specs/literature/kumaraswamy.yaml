name: lit_kumaraswamy
description: >-
  Kumaraswamy distribution by inversion (Kumaraswamy 1980, "A generalized probability
  density function for double-bounded random processes", J. Hydrology 46): F(x) =
  1 - (1 - x^a)^b on [0, 1], so x = (1 - (1 - u1)^(1/b))^(1/a) and the pdf is
  a b x^(a-1) (1 - x^a)^(b-1). Inverse: u1 = F(x).
inputs: [u1]
params:
  a: [0.5, 5]
  b: [0.5, 5]
output:
  - x: (1 - (1 - u1)**(1/b))**(1/a)
measure: lebesgue
pdf: a*b*x**(a - 1)*(1 - x**a)**(b - 1)
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: 1 - (1 - x**a)**b
expect: {verdict: PROVED}
