name: ggx_reflection
description: >-
  GGX reflection direction: a microfacet normal h is sampled from D(h) cos(theta_h) as in
  ggx_isotropic (Walter, Marschner, Li and Torrance 2007, eqs. 33, 35-36) and the fixed
  outgoing direction wo = (sin(theta_o), 0, cos(theta_o)) is reflected about it,
  wi = 2 (wo.h) h - wo. The reflection's Jacobian is |dwi/dh| = 4 |wo.h| (eq. 14), so
  pdf(wi) = D(h) (h.n)/(4 |wo.h|), D(h) = alpha^2/(pi ((alpha^2 - 1) cos^2(theta_h) + 1)^2),
  with h recovered from wi as +-(wo + wi)/|wo + wi| (the sign that puts h in the upper
  hemisphere). With S = wo + wi and L2 = |S|^2 (= 2 (1 + wo.wi), written as a sum of squares, which does not cancel near wi = -wo), |wo.h| = sqrt(L2)/2 and
  cos(theta_h) = |S_z|/sqrt(L2), so pdf = alpha^2 |S_z| L2/(2 pi ((alpha^2 - 1) S_z^2 + L2)^2).
  Every direction of the sphere is reached (h with wo.h < 0 reflects below the horizon);
  the pdf has an integrable 1/|wo + wi| singularity at wi = -wo. Inverse: u1 =
  (L2 - S_z^2)/(L2 + (alpha^2 - 1) S_z^2), u2 = the azimuth of sign(S_z) S over 2 pi, mod 1.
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
  alpha**2*Abs(z + cos(theta_o))*((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2)
  /(2*pi*((alpha**2 - 1)*(z + cos(theta_o))**2 + ((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2))**2)
support:
  domain: sphere
inverse:
  u1: >-
    (((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2) - (z + cos(theta_o))**2)
    /(((x + sin(theta_o))**2 + y**2 + (z + cos(theta_o))**2) + (alpha**2 - 1)*(z + cos(theta_o))**2)
  u2: >-
    Mod(atan2(y, x + sin(theta_o))/(2*pi) + where(z + cos(theta_o) < 0, 1/2, 0) + 1, 1)
expect: {verdict: VERIFIED}
