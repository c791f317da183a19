name: box_muller
description: >-
  Box-Muller transform (Box and Muller 1958, "A note on the generation of random normal
  deviates"): r = sqrt(-2 log(u1)), phi = 2 pi u2, (x, y) = r (cos phi, sin phi) is a
  pair of independent standard normals. |det J| = |dr/du1| r 2 pi = 2 pi/u1 and
  u1 = exp(-(x^2 + y^2)/2), so the pdf is exp(-(x^2 + y^2)/2)/(2 pi) on R^2.
  Inverse: u1 = exp(-(x^2 + y^2)/2), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
let:
  - r: sqrt(-2*log(u1))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: exp(-(x**2 + y**2)/2)/(2*pi)
support:
  domain: box
  box: {x: [-oo, oo], y: [-oo, oo]}
inverse:
  u1: exp(-(x**2 + y**2)/2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
