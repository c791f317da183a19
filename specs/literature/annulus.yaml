name: lit_annulus
description: >-
  Uniform annulus r0 < r < r1 by inverting the radial cdf (Dutre, Bekaert and Bala 2006,
  "Advanced Global Illumination", 2nd ed., and the Global Illumination Compendium,
  sec. 18): r = sqrt(r0^2 + u1 (r1^2 - r0^2)), phi = 2 pi u2; pdf 1/(pi (r1^2 - r0^2)).
  Inverse: u1 = (x^2 + y^2 - r0^2)/(r1^2 - r0^2), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  r0: [0.1, 0.5]
  r1: [0.6, 2]
let:
  - r: sqrt(r0**2 + u1*(r1**2 - r0**2))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/(pi*(r1**2 - r0**2))
support:
  domain: box
  box: {x: [-r1, r1], y: [-r1, r1]}
  where: ["x**2 + y**2 > r0**2", "x**2 + y**2 < r1**2"]
inverse:
  u1: (x**2 + y**2 - r0**2)/(r1**2 - r0**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
