name: uniform_sphere_angles
description: >-
  Uniform sphere sampling reported in spherical angles (theta, phi) with the solid-angle
  measure written as an explicit density, d(omega) = sin(theta) dtheta dphi (pbrt-v4
  sampling.h, SampleUniformSphere, with theta = acos(1 - 2 u1)). |dtheta/du1| =
  2/sin(theta) and dphi/du2 = 2 pi, so |det J| sin(theta) = 4 pi and the pdf per
  steradian is 1/(4 pi) on theta in [0, pi], phi in [0, 2 pi]. Inverse:
  u1 = (1 - cos(theta))/2, u2 = phi/(2 pi).
inputs: [u1, u2]
output:
  - theta: acos(1 - 2*u1)
  - phi: 2*pi*u2
measure: {density: sin(theta)}
pdf: 1/(4*pi)
support:
  domain: box
  box: {theta: [0, pi], phi: [0, 2*pi]}
inverse:
  u1: (1 - cos(theta))/2
  u2: phi/(2*pi)
expect: {verdict: PROVED}
