name: ggx_isotropic
description: >-
  GGX (Trowbridge-Reitz) microfacet normal sampled from D(m) cos(theta_m) (Walter,
  Marschner, Li and Torrance 2007, "Microfacet models for refraction through rough
  surfaces", eqs. 33, 35-36): tan^2(theta_m) = alpha^2 u1/(1 - u1), phi = 2 pi u2, i.e.
  cos(theta_m) = sqrt((1 - u1)/(1 + (alpha^2 - 1) u1)) and
  sin(theta_m) = alpha sqrt(u1/(1 + (alpha^2 - 1) u1)). With
  D(m) = alpha^2/(pi ((alpha^2 - 1) cos^2(theta_m) + 1)^2) the pdf per steradian of
  the normal is D(m) cos(theta_m) = alpha^2 z/(pi ((alpha^2 - 1) z^2 + 1)^2).
  Inverse: u1 = (1 - z^2)/(1 + (alpha^2 - 1) z^2), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  alpha: [0.05, 1]
let:
  - q: 1 + (alpha**2 - 1)*u1
  - ct: sqrt(1 - u1)/sqrt(q)
  - st: alpha*sqrt(u1)/sqrt(q)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: alpha**2*z/(pi*((alpha**2 - 1)*z**2 + 1)**2)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: (1 - z**2)/(1 + (alpha**2 - 1)*z**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: VERIFIED}
