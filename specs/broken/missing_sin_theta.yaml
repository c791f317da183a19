name: missing_sin_theta
description: >-
  BROKEN on purpose. Uniform sphere sampling reported in spherical angles
  theta = acos(1 - 2 u1), phi = 2 pi u2, with the pdf 1/(4 pi) "per steradian" declared
  against plain Lebesgue measure in (theta, phi): the sin(theta) of
  d(omega) = sin(theta) dtheta dphi is missing. The correct density in (theta, phi)
  is sin(theta)/(4 pi) (pbrt-v4 sampling.h, SampleUniformSphere; change of variables
  to spherical coordinates). The ratio |det J| pdf / p_in = 1/sin(theta) is not
  constant: 1 only on the equator theta = pi/2 and unbounded at the poles, so the
  identity fails locally everywhere except one curve (and the pdf integrates to pi/2).
inputs: [u1, u2]
output:
  - theta: acos(1 - 2*u1)
  - phi: 2*pi*u2
measure: lebesgue
pdf: 1/(4*pi)
support:
  domain: box
  box: {theta: [0, pi], phi: [0, 2*pi]}
inverse:
  u1: (1 - cos(theta))/2
  u2: phi/(2*pi)
expect: {verdict: FAILED, check: identity, diagnosis: region}
