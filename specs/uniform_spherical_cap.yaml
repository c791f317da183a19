name: uniform_spherical_cap
description: >-
  Uniform sampling of a spherical cap of height h (0 < h < 2) centred on the +x axis,
  parameterised by height rather than by a cosine: by Archimedes' theorem the cap
  {x > 1 - h} has area 2 pi h and x is uniform on (1 - h, 1), so x = 1 - h u1,
  s = sqrt(1 - x^2) = sqrt(h u1 (2 - h u1)), (y, z) = s (cos phi, sin phi) with
  phi = 2 pi u2 (pbrt-v4 sampling.h, SampleUniformCone, with the axis moved to +x).
  The area element is |dx| dphi = 2 pi h du1 du2, so the pdf is 1/(2 pi h).
  For h > 1 the cap is larger than a hemisphere. Inverse: u1 = (1 - x)/h,
  u2 = atan2(z, y)/(2 pi) mod 1.
inputs: [u1, u2]
params:
  h: [0.05, 1.9]
let:
  - s: sqrt(h*u1*(2 - h*u1))
  - phi: 2*pi*u2
output:
  - x: 1 - h*u1
  - y: s*cos(phi)
  - z: s*sin(phi)
measure: surface
pdf: 1/(2*pi*h)
support:
  domain: sphere
  where: ["x > 1 - h"]
inverse:
  u1: (1 - x)/h
  u2: where(atan2(z, y) < 0, atan2(z, y)/(2*pi) + 1, atan2(z, y)/(2*pi))
expect: {verdict: PROVED}
