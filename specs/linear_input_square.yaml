name: linear_input_square
description: >-
  A 1D warp fed by a non-uniform input: u1 carries the linear density 2 u1 on [0, 1)
  (its cdf is u1^2), so x = u1^2 is uniform on [0, 1) by the probability integral
  transform (pbrt-v4 sampling.h, SampleLinear, read backwards). |dx/du1| = 2 u1 equals
  p_in(u1), so the pdf is 1. Inverse: u1 = sqrt(x).
inputs: [u1]
input_pdf: 2*u1
output:
  - x: u1**2
measure: lebesgue
pdf: 1
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: sqrt(x)
expect: {verdict: PROVED}
