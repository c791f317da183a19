name: uniform_cone_sign_flip
description: >-
  BROKEN on purpose. Uniform cone sampling (pbrt-v4 sampling.h, SampleUniformCone) with
  the pdf written 1/(2 pi (cos_theta_max - 1)): the subtraction is reversed, so the pdf
  is negative everywhere while its magnitude is exactly right. The squared identity
  det(J^T J) pdf^2 = 1 holds; |det J| pdf = -1, so only a sign check catches it.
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
pdf: 1/(2*pi*(cos_theta_max - 1))
support:
  domain: sphere
  where: ["z > cos_theta_max"]
inverse:
  u1: (1 - z)/(1 - cos_theta_max)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: FAILED, check: sign, diagnosis: region}
