name: uniform_triangle_3d
description: >-
  Uniform sampling of a triangle in space, a 2-manifold in R^3 with its area measure:
  vertices v0 = (0, 0, 0), v1 = (1, 0, 0), v2 = (0, 1, h), tilted out of the xy-plane
  by the parameter h. The square-root barycentric warp (Turk 1990; pbrt-v3
  UniformSampleTriangle, the pre-2019 pbrt SampleUniformTriangle): b0 = 1 - sqrt(u1),
  b1 = u2 sqrt(u1), b2 = 1 - b0 - b1 = sqrt(u1)(1 - u2), P = b0 v0 + b1 v1 + b2 v2.
  |d(b1, b2)/d(u1, u2)| = 1/2 and the Gram determinant of P(b1, b2) is
  |e1 x e2|^2 = 1 + h^2 (e1 = v1 - v0, e2 = v2 - v0), so sqrt(det(J^T J)) =
  sqrt(1 + h^2)/2 = area and the pdf per unit area is 1/area = 2/sqrt(1 + h^2).
  Inverse: b1 = x, b2 = y, u1 = (b1 + b2)^2, u2 = b1/(b1 + b2).
inputs: [u1, u2]
params:
  h: [0, 2]
let:
  - s: sqrt(u1)
  - b1: u2*s
  - b2: s*(1 - u2)
output:
  - x: b1
  - y: b2
  - z: h*b2
measure: surface
pdf: 2/sqrt(1 + h**2)
support:
  domain: triangle
  vertices: [[0, 0, 0], [1, 0, 0], [0, 1, h]]
inverse:
  u1: (x + y)**2
  u2: x/(x + y)
expect: {verdict: PROVED}
