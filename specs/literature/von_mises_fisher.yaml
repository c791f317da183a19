name: lit_von_mises_fisher
description: >-
  Von Mises-Fisher distribution on the sphere about +z, Jakob's numerically stable
  inversion (Jakob 2012, "Numerically stable sampling of the von Mises Fisher
  distribution on S^2", tech. note): z = 1 + log(u1 + (1 - u1) exp(-2 kappa))/kappa,
  phi = 2 pi u2; pdf kappa exp(kappa (z - 1))/(2 pi (1 - exp(-2 kappa))).
  Inverse: u1 = (exp(kappa (z - 1)) - exp(-2 kappa))/(1 - exp(-2 kappa)).
inputs: [u1, u2]
params:
  kappa: [0.5, 50]
let:
  - ct: 1 + log(u1 + (1 - u1)*exp(-2*kappa))/kappa
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: kappa*exp(kappa*(z - 1))/(2*pi*(1 - exp(-2*kappa)))
support:
  domain: sphere
inverse:
  u1: (exp(kappa*(z - 1)) - exp(-2*kappa))/(1 - exp(-2*kappa))
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
