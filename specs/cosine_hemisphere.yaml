name: cosine_hemisphere
description: >-
  Malley's method (pbrt-v4 sampling.h, SampleCosineHemisphere, here with the polar
  disk map): a uniform disk point r = sqrt(u1), phi = 2 pi u2 is lifted to the
  hemisphere with z = sqrt(1 - r^2) = sqrt(1 - u1). det(J^T J) = pi^2/(1 - u1), so the
  pdf is cos(theta)/pi = z/pi per steradian on z > 0. Inverse: u1 = x^2 + y^2,
  u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: sqrt(1 - u1)
measure: surface
pdf: z/pi
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: x**2 + y**2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
