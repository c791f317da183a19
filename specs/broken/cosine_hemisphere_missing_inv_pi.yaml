name: cosine_hemisphere_missing_inv_pi
description: >-
  BROKEN on purpose. Malley's method (pbrt-v4 sampling.h, SampleCosineHemisphere)
  with the pdf written as cos(theta) instead of cos(theta)/pi: a missing
  normalisation constant. |det J| pdf = pi everywhere, so the identity fails with the
  constant ratio pi (and the pdf integrates to pi over the hemisphere).
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: sqrt(1 - u1)
measure: surface
pdf: z
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: x**2 + y**2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: FAILED, check: identity, diagnosis: constant_ratio, ratio: 3.14159265358979}
