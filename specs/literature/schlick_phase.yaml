name: lit_schlick_phase
description: >-
  Schlick's phase function (Blasi, Le Saec and Schlick 1993, "A rendering algorithm for
  discrete volume density objects", Eurographics), p = (1 - k^2)/(4 pi (1 - k z)^2), sampled
  by inverting the cdf of z = cos(theta): z = (2 u1 + k - 1)/(2 k u1 - k + 1), phi = 2 pi u2.
  Inverse: u1 = (1 - k)(1 + z)/(2 (1 - k z)).
inputs: [u1, u2]
params:
  k: [-0.9, 0.9]
let:
  - ct: (2*u1 + k - 1)/(2*k*u1 - k + 1)
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: (1 - k**2)/(4*pi*(1 - k*z)**2)
support:
  domain: sphere
inverse:
  u1: (1 - k)*(1 + z)/(2*(1 - k*z))
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
