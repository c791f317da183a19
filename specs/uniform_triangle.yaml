name: uniform_triangle
description: >-
  Uniform sampling of the triangle with vertices A = (0, 0), B = (1, 0), C = (px, py)
  by the square-root barycentric warp (Turk 1990, "Generating random points in
  triangles", Graphics Gems; the pre-2019 pbrt SampleUniformTriangle): b0 = 1 - sqrt(u1),
  b1 = u2 sqrt(u1), b2 = 1 - b0 - b1 = sqrt(u1)(1 - u2), P = b0 A + b1 B + b2 C.
  |d(b1, b2)/d(u1, u2)| = 1/2 and |d(x, y)/d(b1, b2)| = py, so |det J| = py/2 = area and the
  pdf is 1/area = 2/py. Inverse: b2 = y/py, b1 = x - px y/py, u1 = (b1 + b2)^2,
  u2 = b1/(b1 + b2).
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
pdf: 2/py
support:
  domain: box
  box: {x: ["Min(0, px)", "Max(1, px)"], y: [0, py]}
  where: ["y > 0", "py*x - px*y > 0", "(px - 1)*y - py*(x - 1) > 0"]
inverse:
  u1: (x - px*y/py + y/py)**2
  u2: (x - px*y/py)/(x - px*y/py + y/py)
expect: {verdict: VERIFIED}
