name: uniform_sphere
description: >-
  Uniform sampling of the unit sphere by Archimedes' hat-box theorem (pbrt-v4
  sampling.h, SampleUniformSphere): z = 1 - 2 u1, r = sqrt(1 - z^2) = 2 sqrt(u1 (1 - u1)),
  phi = 2 pi u2. The area element is |dz| dphi = 2 * 2 pi du1 du2, so the pdf is
  1/(4 pi) per steradian. Inverse: u1 = (1 - z)/2, u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
let:
  - r: 2*sqrt(u1*(1 - u1))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: 1 - 2*u1
measure: surface
pdf: 1/(4*pi)
support:
  domain: sphere
inverse:
  u1: (1 - z)/2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
