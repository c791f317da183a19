name: lit_tent
description: >-
  Tent (triangle) filter on [-r, r] (Pharr, Jakob and Humphreys 2023, "Physically Based
  Rendering", 4th ed., sec. A.4.4, SampleTent): the sample picks a side with u1 < 1/2 and
  inverts the linear ramp on it: x = r(-1 + sqrt(2 u1)) or r(1 - sqrt(2 (1 - u1))); pdf
  (r - |x|)/r^2. Inverse: u1 = (1 + x/r)^2/2 on x < 0, 1 - (1 - x/r)^2/2 on x >= 0.
inputs: [u1]
params:
  r: [0.2, 3]
output:
  - x: where(u1 < 1/2, r*(-1 + sqrt(2*u1)), r*(1 - sqrt(2*(1 - u1))))
measure: lebesgue
pdf: (r - Abs(x))/r**2
support:
  domain: box
  box: {x: [-r, r]}
inverse:
  u1: where(x < 0, (1 + x/r)**2/2, 1 - (1 - x/r)**2/2)
expect: {verdict: PROVED}
