name: ggx_alpha_squared_confusion
description: >-
  BROKEN on purpose. GGX normal sampling (Walter et al. 2007, eq. 35:
  tan^2(theta_m) = alpha^2 u1/(1 - u1)) is correct, but the pdf confuses alpha with
  alpha^2 in the denominator of D(m): it uses ((alpha - 1) cos^2 + 1)^2 where
  D(m) = alpha^2/(pi ((alpha^2 - 1) cos^2(theta_m) + 1)^2) has alpha^2 - 1. The two agree
  only at alpha = 1 (the top edge of the param box) or at z = 0, so the ratio
  |det J| pdf = (((alpha^2 - 1) z^2 + 1)/((alpha - 1) z^2 + 1))^2 differs from 1 over
  the whole param box alpha < 1, increasingly as alpha -> 0.05 and z -> 1 (u1 -> 0).
inputs: [u1, u2]
params:
  alpha: [0.05, 1]
let:
  - q: 1 + (alpha**2 - 1)*u1
  - ct: sqrt((1 - u1)/q)
  - st: alpha*sqrt(u1/q)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: alpha**2*z/(pi*((alpha - 1)*z**2 + 1)**2)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: (1 - z**2)/(1 + (alpha**2 - 1)*z**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: FAILED, check: identity, diagnosis: region}
