name: lit_cosine_cap
description: >-
  Cosine-weighted spherical cap z > cm by Malley's method on a disk of radius
  sin(theta_max) (Dutre, "Global Illumination Compendium", 2003, sec. 35; Malley 1988):
  rho = sqrt(u1 (1 - cm^2)), phi = 2 pi u2, z = sqrt(1 - rho^2); pdf z/(pi (1 - cm^2)) per
  steradian. Inverse: u1 = (1 - z^2)/(1 - cm^2), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  cm: [0.1, 0.9]
let:
  - rho: sqrt(u1*(1 - cm**2))
  - phi: 2*pi*u2
output:
  - x: rho*cos(phi)
  - y: rho*sin(phi)
  - z: sqrt(1 - rho**2)
measure: surface
pdf: z/(pi*(1 - cm**2))
support:
  domain: sphere
  where: ["z > cm"]
inverse:
  u1: (1 - z**2)/(1 - cm**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
