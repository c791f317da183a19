name: ggx_anisotropic_swapped_alphas
description: >-
  BROKEN on purpose. Anisotropic GGX normal sampling by slope stretching (Walter et
  al. 2007; Heitz 2014) is correct, but the pdf evaluates D(m) with alpha_x and
  alpha_y swapped: (x^2/alpha_y^2 + y^2/alpha_x^2 + z^2) instead of
  (x^2/alpha_x^2 + y^2/alpha_y^2 + z^2). The identity holds on the diagonal
  alpha_x = alpha_y of the param box (and on the planes y = 0 / x = 0 only where the
  terms coincide) and fails wherever the roughness is anisotropic, most strongly when
  alpha_x/alpha_y is far from 1.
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
pdf: z/(pi*alpha_x*alpha_y*(x**2/alpha_y**2 + y**2/alpha_x**2 + z**2)**2)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: (x**2/alpha_x**2 + y**2/alpha_y**2)/(x**2/alpha_x**2 + y**2/alpha_y**2 + z**2)
  u2: where(atan2(y/alpha_y, x/alpha_x) < 0, atan2(y/alpha_y, x/alpha_x)/(2*pi) + 1, atan2(y/alpha_y, x/alpha_x)/(2*pi))
expect: {verdict: FAILED, check: identity, diagnosis: region}
