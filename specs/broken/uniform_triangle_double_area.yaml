name: uniform_triangle_double_area
description: >-
  BROKEN on purpose. Square-root barycentric triangle sampling (Turk 1990) is correct,
  but the pdf uses 1/|cross(B - A, C - A)|, forgetting the 1/2 of the triangle area
  formula: pdf = 1/py instead of 2/py for A = (0, 0), B = (1, 0), C = (px, py). The
  pdf is too small by exactly 2 everywhere, for every vertex position, so the identity
  fails with the constant ratio 1/2 (and the pdf integrates to 1/2).
inputs: [u1, u2]
params:
  px: [-1, 2]
  py: [0.25, 2]
let:
  - s: sqrt(u1)
  - b1: u2*s
  - b2: s*(1 - u2)
output:
  - x: b1 + b2*px
  - y: b2*py
measure: lebesgue
pdf: 1/py
support:
  domain: box
  box: {x: ["Min(0, px)", "Max(1, px)"], y: [0, py]}
  where: ["y > 0", "py*x - px*y > 0", "(px - 1)*y - py*(x - 1) > 0"]
inverse:
  u1: (x - px*y/py + y/py)**2
  u2: (x - px*y/py)/(x - px*y/py + y/py)
expect: {verdict: FAILED, check: identity, diagnosis: constant_ratio, ratio: 0.5}
