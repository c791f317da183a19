name: uniform_disk_polar
description: >-
  Uniform sampling of the unit disk by polar inversion (pbrt-v4 sampling.h,
  SampleUniformDiskPolar): r = sqrt(u1), phi = 2*pi*u2, (x, y) = r (cos phi, sin phi).
  The polar area element r dr dphi gives |det J| = (1/(2 sqrt u1)) * sqrt(u1) * 2*pi = pi,
  so the pdf is 1/pi per unit area. Inverse: u1 = x^2 + y^2, u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
inverse:
  u1: x**2 + y**2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
