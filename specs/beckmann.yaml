name: beckmann
description: >-
  Beckmann microfacet normal sampled from D(m) cos(theta_m) (Walter et al. 2007,
  eqs. 25, 28-29): tan^2(theta_m) = -alpha^2 log(1 - u1), phi = 2 pi u2, so
  cos(theta_m) = 1/sqrt(1 + t) with t = tan^2(theta_m). The NDF is
  D(m) = exp(-tan^2(theta_m)/alpha^2)/(pi alpha^2 cos^4(theta_m)), and the pdf per
  steradian is D(m) cos(theta_m) = exp(-(1 - z^2)/(alpha^2 z^2))/(pi alpha^2 z^3) on z > 0.
  Inverse: u1 = 1 - exp(-(1 - z^2)/(alpha^2 z^2)), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  alpha: [0.05, 1]
let:
  - t: -alpha**2*log(1 - u1)
  - ct: 1/sqrt(1 + t)
  - st: sqrt(t/(1 + t))
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: exp(-(1 - z**2)/(alpha**2*z**2))/(pi*alpha**2*z**3)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: 1 - exp(-(1 - z**2)/(alpha**2*z**2))
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: VERIFIED}
