name: lit_concentric_lambert_sphere
description: >-
  Uniform sphere from the Shirley-Chiu concentric disk through Lambert's azimuthal
  equal-area projection (Shirley and Chiu 1997; Lambert 1772; Snyder 1987, "Map
  Projections - A Working Manual", p. 185): with (dx, dy) the concentric point and
  q = dx^2 + dy^2, z = 1 - 2 q and (x, y) = 2 sqrt(1 - q) (dx, dy); pdf 1/(4 pi).
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - r: where(Abs(a) > Abs(b), a, b)
  - phi: where(Abs(a) > Abs(b), pi/4*(b/a), pi/2 - pi/4*(a/b))
  - s: 2*sqrt(1 - r**2)
output:
  - x: s*r*cos(phi)
  - y: s*r*sin(phi)
  - z: 1 - 2*r**2
measure: surface
pdf: 1/(4*pi)
support:
  domain: sphere
expect: {verdict: VERIFIED}
