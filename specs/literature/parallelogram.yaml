name: lit_parallelogram
description: >-
  Uniform parallelogram spanned by (1, 0) and (s, h), the affine image of the unit square
  (Arvo 2001, "Stratified sampling of 2-manifolds", SIGGRAPH course notes, sec. 2;
  Pharr, Jakob and Humphreys 2023, "Physically Based Rendering", 4th ed., sec. A.5):
  (x, y) = (u1 + s u2, h u2), |det J| = h, pdf 1/h. Inverse: u2 = y/h, u1 = x - s y/h.
inputs: [u1, u2]
params:
  s: [0, 1]
  h: [0.5, 2]
output:
  - x: u1 + s*u2
  - y: h*u2
measure: lebesgue
pdf: 1/h
support:
  domain: box
  box: {x: [0, 1 + s], y: [0, h]}
  where: ["x - s*y/h > 0", "x - s*y/h < 1"]
inverse:
  u1: x - s*y/h
  u2: y/h
expect: {verdict: PROVED}
