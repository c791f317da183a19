name: triangle_3d_projected_area
description: >-
  BROKEN on purpose. Uniform sampling of the triangle v0 = (0, 0, 0), v1 = (1, 0, 0),
  v2 = (0, 1, h) in space by the square-root barycentric warp (correct), but the pdf is
  1/(area of the triangle projected onto the xy-plane) = 1/(1/2) = 2 instead of
  1/(true area) = 2/sqrt(1 + h^2): the z-component of the cross product is used for its
  length, a common bug when a 2-D triangle routine is reused in 3-D. The ratio
  sqrt(det(J^T J)) pdf = sqrt(1 + h^2) is 1 only for the flat triangle h = 0 and grows
  with h (to sqrt(5) at h = 2): the identity fails over the whole u square, increasingly
  with h (the param cells show it), and the pdf integrates to sqrt(1 + h^2).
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
pdf: "2"
support:
  domain: triangle
  vertices: [[0, 0, 0], [1, 0, 0], [0, 1, h]]
inverse:
  u1: (x + y)**2
  u2: x/(x + y)
expect: {verdict: FAILED, check: identity, diagnosis: region}
