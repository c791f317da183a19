name: disk_from_linear_radius
description: >-
  Second stage of a two-stage disk sampler: the radial input u1 already carries the
  linear density 2 u1 on [0, 1) (e.g. produced as the maximum of two uniforms, or by
  an upstream sqrt warp), so the polar map x = u1 cos(2 pi u2), y = u1 sin(2 pi u2)
  with |det J| = 2 pi u1 yields the uniform disk pdf 1/pi (pbrt-v4 sampling.h,
  SampleUniformDiskPolar, with the square root moved upstream). The identity checked
  is |det J| pdf = p_in(u) = 2 u1. Inverse: u1 = sqrt(x^2 + y^2),
  u2 = atan2(y, x)/(2 pi) mod 1.
inputs: [u1, u2]
input_pdf: 2*u1
output:
  - x: u1*cos(2*pi*u2)
  - y: u1*sin(2*pi*u2)
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
inverse:
  u1: sqrt(x**2 + y**2)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
