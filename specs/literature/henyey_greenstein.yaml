name: lit_henyey_greenstein
description: >-
  Henyey-Greenstein phase function (Henyey and Greenstein 1941, "Diffuse radiation in the
  galaxy", ApJ 93) sampled by inverting the cdf of cos(theta) (Pharr, Jakob and Humphreys 2023,
  "Physically Based Rendering", 4th ed., sec. 11.3.1, SampleHenyeyGreenstein):
  cos(theta) = (1 + g^2 - ((1 - g^2)/(1 - g + 2 g u1))^2)/(2 g), phi = 2 pi u2;
  pdf (1 - g^2)/(4 pi (1 + g^2 - 2 g z)^(3/2)) per steradian.
inputs: [u1, u2]
params:
  g: [0.1, 0.9]
let:
  - ct: (1 + g**2 - ((1 - g**2)/(1 - g + 2*g*u1))**2)/(2*g)
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: (1 - g**2)/(4*pi*(1 + g**2 - 2*g*z)**(3/2))
support:
  domain: sphere
inverse:
  u1: ((1 - g**2)/sqrt(1 + g**2 - 2*g*z) - 1 + g)/(2*g)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
