name: lit_gtr1_berry
description: >-
  GTR with gamma = 1 (Berry) normal distribution of the Disney clearcoat (Burley 2012,
  "Physically based shading at Disney", SIGGRAPH course notes, appendix B):
  D(m) = (alpha^2 - 1)/(pi log(alpha^2) (1 + (alpha^2 - 1) cos^2)), sampled with
  cos^2(theta) = (1 - alpha^(2 (1 - u1)))/(1 - alpha^2), phi = 2 pi u2; pdf D(m) cos(theta)
  per steradian. Inverse: u1 = 1 - log(1 + (alpha^2 - 1) z^2)/log(alpha^2).
inputs: [u1, u2]
params:
  alpha: [0.05, 0.95]
let:
  - c2: (1 - alpha**(2*(1 - u1)))/(1 - alpha**2)
  - ct: sqrt(c2)
  - st: sqrt(1 - c2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: (alpha**2 - 1)*z/(pi*log(alpha**2)*(1 + (alpha**2 - 1)*z**2))
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: 1 - log(1 + (alpha**2 - 1)*z**2)/log(alpha**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
