name: ggx_reflection_missing_jacobian
description: >-
  Showcase bug: the GGX reflection-direction sampler of ggx_reflection with the pdf of the
  half vector, D(h) cos(theta_h), used as the pdf of the reflected direction: the
  reflection's Jacobian 1/(4 |wo.h|) is missing, so the identity fails with a ratio
  4 |wo.h| that is not constant (with L2 = |wo + wi|^2, |wo.h| = sqrt(L2)/2).
inputs: [u1, u2]
params:
  alpha: [0.1, 1]
  theta_o: [0, 1.4]
let:
  - q: 1 + (alpha**2 - 1)*u1
  - ct: sqrt(1 - u1)/sqrt(q)
  - st: alpha*sqrt(u1)/sqrt(q)
  - phi: 2*pi*u2
  - hx: st*cos(phi)
  - hy: st*sin(phi)
  - d: sin(theta_o)*hx + cos(theta_o)*ct
output:
  - x: 2*d*hx - sin(theta_o)
  - y: 2*d*hy
  - z: 2*d*ct - cos(theta_o)
measure: surface
pdf: >-
  alpha**2*Abs(z + cos(theta_o))*((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2)**(3/2)
  /(pi*((alpha**2 - 1)*(z + cos(theta_o))**2 + ((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2))**2)
support:
  domain: sphere
inverse:
  u1: >-
    (((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2) - (z + cos(theta_o))**2)
    /(((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2) + (alpha**2 - 1)*(z + cos(theta_o))**2)
  u2: >-
    Mod(atan2(y, x + sin(theta_o))/(2*pi) + where(z + cos(theta_o) < 0, 1/2, 0) + 1, 1)
expect: {verdict: FAILED, check: identity, diagnosis: region}
