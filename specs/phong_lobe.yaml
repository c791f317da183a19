name: phong_lobe
description: >-
  Sampling of the normalised Phong lobe cos^e(theta) about +z (Lafortune and Willems
  1994, "Using the modified Phong reflectance model for physically based rendering"):
  the cdf of cos(theta) is cos^(e+1)(theta), so z = u1^(1/(e+1)), r = sqrt(1 - z^2),
  phi = 2 pi u2. With |dz/du1| = z/((e+1) u1) the area element is 2 pi z/((e+1) u1)
  du1 du2, so the pdf is (e+1)/(2 pi) z^e per steradian on z > 0. Inverse:
  u1 = z^(e+1), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  e: [1, 100]
let:
  - ct: u1**(1/(e + 1))
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: (e + 1)/(2*pi)*z**e
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: z**(e + 1)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: VERIFIED}
