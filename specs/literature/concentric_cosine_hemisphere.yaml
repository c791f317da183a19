name: lit_concentric_cosine_hemisphere
description: >-
  Cosine-weighted hemisphere by Malley's method on the Shirley-Chiu concentric disk
  (Shirley and Chiu 1997, "A low distortion map between disk and square"; Pharr, Jakob and
  Humphreys, "Physically Based Rendering", 4th ed., sec. A.5.3, SampleCosineHemisphere):
  (x, y) = the concentric disk point, z = sqrt(1 - x^2 - y^2); pdf z/pi per steradian.
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - r: where(Abs(a) > Abs(b), a, b)
  - phi: where(Abs(a) > Abs(b), pi/4*(b/a), pi/2 - pi/4*(a/b))
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: sqrt(1 - r**2)
measure: surface
pdf: z/pi
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: where(Abs(x) > Abs(y), (sign(x)*sqrt(x**2 + y**2) + 1)/2, (sign(y)*sqrt(x**2 + y**2)*(4/pi)*atan(x/y) + 1)/2)
  u2: where(Abs(x) > Abs(y), (sign(x)*sqrt(x**2 + y**2)*(4/pi)*atan(y/x) + 1)/2, (sign(y)*sqrt(x**2 + y**2) + 1)/2)
expect: {verdict: VERIFIED}
