name: lit_octahedral_equal_area
description: >-
  Clarberg's octahedral equal-area map square -> sphere (Clarberg 2008, "Fast equal-area
  mapping of the (hemi)sphere using SIMD", J. Graphics Tools 13(3); Pharr, Jakob and
  Humphreys, "Physically Based Rendering", 4th ed., sec. 3.8.3, EqualAreaSquareToSphere):
  a = 2 u1 - 1, b = 2 u2 - 1, d = 1 - |a| - |b|, r = 1 - |d|,
  phi = ((|b| - |a|)/r + 1) pi/4, z = sign(d)(1 - r^2),
  (x, y) = (sign(a) cos(phi), sign(b) sin(phi)) r sqrt(2 - r^2); pdf 1/(4 pi).
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - d: 1 - Abs(a) - Abs(b)
  - r: 1 - Abs(d)
  - phi: ((Abs(b) - Abs(a))/r + 1)*pi/4
  - q: r*sqrt(2 - r**2)
output:
  - x: sign(a)*cos(phi)*q
  - y: sign(b)*sin(phi)*q
  - z: sign(d)*(1 - r**2)
measure: surface
pdf: 1/(4*pi)
support:
  domain: sphere
expect: {verdict: VERIFIED}
