name: spherical_triangle
description: >-
  Uniform sampling of a spherical triangle by area (Arvo 1995, "Stratified sampling of
  spherical triangles", SIGGRAPH '95): with alpha the angle at vertex A, c the arc AB and
  Omega the solid angle, a sub-triangle of area u1*Omega fixes C' on the arc AC,
  s = sin(u1 Omega - alpha), t = cos(u1 Omega - alpha), u = t - cos(alpha),
  v = s + sin(alpha) cos(c), q = ((v t - u s) cos(alpha) - v)/((v s + u t) sin(alpha)),
  C' = q A + sqrt(1 - q^2) normalize(C - (C.A) A); then z = 1 - u2 (1 - C'.B) and
  P = z B + sqrt(1 - z^2) normalize(C' - (C'.B) B). The pdf is 1/Omega per steradian on the
  triangle. Here A = (2/3, -1/3, 2/3), B = (0, 0, 1), C = (2/7, 3/7, 6/7), so
  Omega = 2 atan2(|A.(B x C)|, 1 + A.B + B.C + C.A) = 2 atan(4/33) (0.2412 sr). Inverse: B is
  the pole, so C' is the point of the arc AC with the longitude of P: with g = -(12x + 8y)/21
  and R = sqrt(g^2 + (8/21)^2 (x^2 + y^2)), C'.B = -g/R; u2 = (1 - z)/(1 - C'.B) and
  u1 = area(A, B, C')/Omega, the area by the formula of Van Oosterom and Strackee.
  Written without cancellation: with h = sin(u1 Omega/2), u = 2 h sin(alpha - u1 Omega/2) and
  1 - q = (2 v h^2 + 2 h sin(alpha - u1 Omega/2) sin(u1 Omega))/((v s + u t) sin(alpha)),
  sqrt(1 - q^2) = sqrt((1 - q)(1 + q)); likewise 1 - z = u2 (1 - C'.B) (q -> 1 as u1 -> 0, where
  1 - q^2 computed directly loses half the digits, and a float32 twin returned NaN).
inputs: [u1, u2]
let:
  - Ax: 2/3
  - Ay: -1/3
  - Az: 2/3
  - Cx: 2/7
  - Cy: 3/7
  - Cz: 6/7
  - Omega: 2*atan(4/33)
  - AC: Ax*Cx + Ay*Cy + Az*Cz
  - cosc: Az
  - q1x: -Az*Ax
  - q1y: -Az*Ay
  - q1z: 1 - Az**2
  - q2x: Cx - AC*Ax
  - q2y: Cy - AC*Ay
  - q2z: Cz - AC*Az
  - n2: sqrt(q2x**2 + q2y**2 + q2z**2)
  - ca: (q1x*q2x + q1y*q2y + q1z*q2z)/(sqrt(q1x**2 + q1y**2 + q1z**2)*n2)
  - sa: sqrt(1 - ca**2)
  - alpha: acos(ca)
  - s: sin(u1*Omega - alpha)
  - t: cos(u1*Omega - alpha)
  - h: sin(u1*Omega/2)
  - uu: 2*h*sin(alpha - u1*Omega/2)
  - vv: s + sa*cosc
  - omq: (2*vv*h**2 + 2*h*sin(alpha - u1*Omega/2)*sin(u1*Omega))/((vv*s + uu*t)*sa)
  - q: 1 - omq
  - r: sqrt(omq*(2 - omq))
  - Chx: q*Ax + r*q2x/n2
  - Chy: q*Ay + r*q2y/n2
  - Chz: q*Az + r*q2z/n2
  - omz: u2*(1 - Chz)
  - zz: 1 - omz
  - w: sqrt(omz*(2 - omz))/sqrt(Chx**2 + Chy**2)
output:
  - x: w*Chx
  - y: w*Chy
  - z: zz
measure: surface
pdf: 1/(2*atan(4/33))
support:
  domain: sphere
  where: ["x + 2*y > 0", "3*x - 2*y > 0", "2*z - 3*x - 2*y > 0"]
inverse:
  u1: 2*atan2(8*(x + 2*y), 5*(sqrt((12*x + 8*y)**2 + 64*(x**2 + y**2)) + 12*x + 8*y) + 8*(2*x - y))/(2*atan(4/33))
  u2: (1 - z)*sqrt((12*x + 8*y)**2 + 64*(x**2 + y**2))/(sqrt((12*x + 8*y)**2 + 64*(x**2 + y**2)) - 12*x - 8*y)
expect: {verdict: VERIFIED}
