name: lit_rayleigh_phase
description: >-
  Rayleigh phase function p = 3 (1 + z^2)/(16 pi) sampled by solving the cubic cdf
  (Frisvad 2011, "Importance sampling the Rayleigh phase function", JOSA A 28(12)):
  with w = 4 u1 - 2 and A = cbrt(w + sqrt(w^2 + 1)), z = A - 1/A; phi = 2 pi u2.
  Inverse: u1 = (z^3 + 3 z + 4)/8.
inputs: [u1, u2]
let:
  - w: 4*u1 - 2
  - A: cbrt(w + sqrt(w**2 + 1))
  - ct: A - 1/A
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: 3*(1 + z**2)/(16*pi)
support:
  domain: sphere
inverse:
  u1: (z**3 + 3*z + 4)/8
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
