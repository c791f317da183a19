name: uniform_hemisphere
description: >-
  Uniform sampling of the upper unit hemisphere (pbrt-v4 sampling.h,
  SampleUniformHemisphere, written here with z = 1 - u1): r = sqrt(1 - z^2) =
  sqrt(u1 (2 - u1)), phi = 2 pi u2. The area element is |dz| dphi = 2 pi du1 du2, so the
  pdf is 1/(2 pi) per steradian on z > 0. Inverse: u1 = 1 - z, u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
let:
  - r: sqrt(u1*(2 - u1))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: 1 - u1
measure: surface
pdf: 1/(2*pi)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: 1 - z
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
