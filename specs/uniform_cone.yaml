name: uniform_cone
description: >-
  Uniform sampling of the directions inside a cone of half-angle theta_max about +z
  (pbrt-v4 sampling.h, SampleUniformCone): cos(theta) = (1 - u1) + u1 cos_theta_max,
  phi = 2 pi u2. The cap has solid angle 2 pi (1 - cos_theta_max) and |dz| dphi =
  2 pi (1 - cos_theta_max) du1 du2, so the pdf is 1/(2 pi (1 - cos_theta_max)) on
  z > cos_theta_max. Inverse: u1 = (1 - z)/(1 - cos_theta_max), u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  cos_theta_max: [0.05, 0.95]
let:
  - ct: (1 - u1) + u1*cos_theta_max
  - st: sqrt(1 - ct**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: 1/(2*pi*(1 - cos_theta_max))
support:
  domain: sphere
  where: ["z > cos_theta_max"]
inverse:
  u1: (1 - z)/(1 - cos_theta_max)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
