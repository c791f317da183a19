name: lit_piecewise_constant3
description: >-
  A 3-bin piecewise-constant density on [0, 1] sampled by inverting its piecewise-linear
  cdf (Pharr, Jakob and Humphreys 2023, "Physically Based Rendering", 4th ed., sec. A.4.6,
  PiecewiseConstant1D::Sample) with bin masses 1/2, 1/3, 1/6 on [0, 1/3), [1/3, 2/3),
  [2/3, 1]: pdf 3/2, 1, 1/2. x = 2 u1/3, u1 - 1/6, or 2/3 + 2 (u1 - 5/6) on the cdf
  intervals [0, 1/2), [1/2, 5/6), [5/6, 1). Inverse: the cdf.
inputs: [u1]
output:
  - x: piecewise(2*u1/3, u1 < 1/2, u1 - 1/6, u1 < 5/6, 2/3 + 2*(u1 - 5/6))
measure: lebesgue
pdf: piecewise(3/2, x < 1/3, 1, x < 2/3, 1/2)
support:
  domain: box
  box: {x: [0, 1]}
inverse:
  u1: piecewise(3*x/2, x < 1/3, x + 1/6, x < 2/3, 5/6 + (x - 2/3)/2)
expect: {verdict: PROVED}
