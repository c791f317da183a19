name: lit_arvo_spherical_triangle
description: >-
  Arvo's area-preserving map onto a spherical triangle (Arvo 1995, "Stratified sampling of
  spherical triangles", SIGGRAPH), for the octant triangle A = (1, 0, 0), B = (0, 1, 0),
  C = (0, 0, 1) (angles alpha = beta = gamma = pi/2, area pi/2, cos c = A.B = 0), written as
  his algorithm: area' = u1 area, s = sin(area' - alpha), t = cos(area' - alpha),
  u = t - cos(alpha), v = s + sin(alpha) cos(c), q = ((v t - u s) cos(alpha) - v)/((v s + u t) sin(alpha)),
  C' = q A + sqrt(1 - q^2) normalize(C - (C.A) A), z = 1 - u2 (1 - C'.B),
  P = z B + sqrt(1 - z^2) normalize(C' - (C'.B) B); pdf 1/area = 2/pi.
  Inverse (pbrt-v4, Pharr, Jakob and Humphreys 2023, sec. A.5.5, InvertSphericalTriangleSample,
  for this triangle): C' = normalize(P - (P.B) B) = (cos(pi u1/2), 0, sin(pi u1/2)), so
  u1 = 2 atan2(z, x)/pi, and P.B = 1 - u2 (1 - C'.B) with C'.B = 0, so u2 = 1 - y.
inputs: [u1, u2]
let:
  - alpha: pi/2
  - cosc: 0
  - area: pi/2
  - ap: u1*area
  - s: sin(ap - alpha)
  - t: cos(ap - alpha)
  - uu: t - cos(alpha)
  - vv: s + sin(alpha)*cosc
  - q: ((vv*t - uu*s)*cos(alpha) - vv)/((vv*s + uu*t)*sin(alpha))
  - cpx: q
  - cpy: 0
  - cpz: sqrt(1 - q**2)
  - zz: 1 - u2*(1 - cpy)
  - wn: sqrt(cpx**2 + cpz**2)
output:
  - x: sqrt(1 - zz**2)*cpx/wn
  - y: zz
  - z: sqrt(1 - zz**2)*cpz/wn
measure: surface
pdf: 2/pi
support:
  domain: sphere
  where: ["x > 0", "y > 0", "z > 0"]
inverse:
  u1: 2*atan2(z, x)/pi
  u2: 1 - y
expect: {verdict: PROVED}
