name: fold_quadrant_sign
description: >-
  Polar uniform disk (r = sqrt(u1), phi = 2 pi u2) where sin(phi) is recovered from
  cos(phi) as +-sqrt(1 - cos(phi)^2) with the sign chosen per quadrant, and the sign of
  the fourth quadrant (3 pi/2 < phi < 2 pi) is wrong (+ instead of -). The fourth quadrant
  is mirrored onto the first: a reflection, so |det J| = pi and |det J| * pdf = 1 still
  holds everywhere, and the pdf 1/pi integrates to 1 over the disk, yet the quadrant
  x > 0, y > 0 is sampled twice as often and x > 0, y < 0 never.
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
  - c: cos(phi)
  - s: piecewise(sqrt(1 - c**2), phi < pi, -sqrt(1 - c**2), phi < 3*pi/2, sqrt(1 - c**2))
output:
  - x: r*c
  - y: r*s
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
expect: {verdict: FAILED, check: coverage, diagnosis: fold}
