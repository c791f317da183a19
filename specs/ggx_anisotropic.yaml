name: ggx_anisotropic
description: >-
  Anisotropic GGX microfacet normal sampled from D(m) cos(theta_m) by stretching the
  slopes of the unit-roughness distribution (Walter et al. 2007; the slope-space
  stretch of Heitz 2014, "Understanding the masking-shadowing function", sec. 5):
  unit-roughness slopes have tan^2(theta) = u1/(1 - u1) and azimuth phi = 2 pi u2;
  the slopes are scaled by (alpha_x, alpha_y) and the normal is
  m = (alpha_x sqrt(u1) cos phi, alpha_y sqrt(u1) sin phi, sqrt(1 - u1))/Q with
  Q = sqrt(1 - u1 + u1 (alpha_x^2 cos^2 phi + alpha_y^2 sin^2 phi)). The anisotropic
  NDF is D(m) = 1/(pi alpha_x alpha_y (x^2/alpha_x^2 + y^2/alpha_y^2 + z^2)^2) and the
  pdf per steradian is D(m) z. Inverse: with t = x^2/alpha_x^2 + y^2/alpha_y^2,
  u1 = t/(t + z^2), u2 = atan2(y/alpha_y, x/alpha_x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  alpha_x: [0.05, 1]
  alpha_y: [0.05, 1]
let:
  - phi: 2*pi*u2
  - q: sqrt(1 - u1 + u1*(alpha_x**2*cos(phi)**2 + alpha_y**2*sin(phi)**2))
output:
  - x: alpha_x*sqrt(u1)*cos(phi)/q
  - y: alpha_y*sqrt(u1)*sin(phi)/q
  - z: sqrt(1 - u1)/q
measure: surface
pdf: z/(pi*alpha_x*alpha_y*(x**2/alpha_x**2 + y**2/alpha_y**2 + z**2)**2)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: (x**2/alpha_x**2 + y**2/alpha_y**2)/(x**2/alpha_x**2 + y**2/alpha_y**2 + z**2)
  u2: where(atan2(y/alpha_y, x/alpha_x) < 0, atan2(y/alpha_y, x/alpha_x)/(2*pi) + 1, atan2(y/alpha_y, x/alpha_x)/(2*pi))
expect: {verdict: VERIFIED}
