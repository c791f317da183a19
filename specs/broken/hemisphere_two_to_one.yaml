name: hemisphere_two_to_one
description: >-
  BROKEN on purpose. Uniform hemisphere sampling (pbrt-v4 sampling.h,
  SampleUniformHemisphere, z = 1 - u1) with the azimuth written phi = 4 pi u2 instead
  of 2 pi u2, so T wraps around the hemisphere twice (a 2-to-1 map). The pdf 1/(2 pi)
  is correctly normalised over the image, but the density actually produced is still
  1/(2 pi) while |det J| doubled: the identity fails with the constant ratio 2, the
  signature of a k-to-1 map with a pdf normalised over its image.
inputs: [u1, u2]
let:
  - r: sqrt(u1*(2 - u1))
  - phi: 4*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: 1 - u1
measure: surface
pdf: 1/(2*pi)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: FAILED, check: identity, diagnosis: constant_ratio, ratio: 2}
