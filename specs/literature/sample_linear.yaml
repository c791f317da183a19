name: lit_sample_linear
description: >-
  Linear ramp between values a at 0 and b at 1 (Pharr, Jakob and Humphreys 2023, "Physically
  Based Rendering", 4th ed., sec. A.4.3, SampleLinear): x = u1 (a + b)/(a + sqrt(lerp(u1,
  a^2, b^2))), the stable root of the quadratic cdf, with pdf 2 lerp(x, a, b)/(a + b) on
  [0, 1]. Inverse: u1 = x (a (2 - x) + b x)/(a + b).
inputs: [u1]
params:
  a: [0.1, 4]
  b: [0.1, 4]
output:
  - x: u1*(a + b)/(a + sqrt((1 - u1)*a**2 + u1*b**2))
measure: lebesgue
pdf: 2*((1 - x)*a + x*b)/(a + b)
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: x*(a*(2 - x) + b*x)/(a + b)
expect: {verdict: PROVED}
