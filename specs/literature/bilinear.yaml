name: lit_bilinear
description: >-
  Bilinear patch density on [0, 1]^2 with corner weights w0..w3 (Pharr, Jakob and
  Humphreys 2023, "Physically Based Rendering", 4th ed., sec. A.5.1, SampleBilinear): y is
  sampled from the linear marginal between w0 + w1 and w2 + w3, then x from the linear
  conditional between lerp(y, w0, w2) and lerp(y, w1, w3) (SampleLinear, the stable
  root); pdf 4 bilerp(x, y)/(w0 + w1 + w2 + w3). Inverse: the two linear cdfs.
inputs: [u1, u2]
params:
  w0: [0.2, 2]
  w1: [0.2, 2]
  w2: [0.2, 2]
  w3: [0.2, 2]
let:
  - a2: w0 + w1
  - b2: w2 + w3
  - yy: u2*(a2 + b2)/(a2 + sqrt((1 - u2)*a2**2 + u2*b2**2))
  - a1: (1 - yy)*w0 + yy*w2
  - b1: (1 - yy)*w1 + yy*w3
output:
  - x: u1*(a1 + b1)/(a1 + sqrt((1 - u1)*a1**2 + u1*b1**2))
  - y: yy
measure: lebesgue
pdf: 4*((1 - x)*(1 - y)*w0 + x*(1 - y)*w1 + (1 - x)*y*w2 + x*y*w3)/(w0 + w1 + w2 + w3)
support:
  domain: box
  box: {x: [0, 1], y: [0, 1]}
inverse:
  u1: x*(((1 - y)*w0 + y*w2)*(2 - x) + ((1 - y)*w1 + y*w3)*x)/((1 - y)*(w0 + w1) + y*(w2 + w3))
  u2: y*((w0 + w1)*(2 - y) + (w2 + w3)*y)/(w0 + w1 + w2 + w3)
expect: {verdict: VERIFIED}
