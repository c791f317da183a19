name: lit_spherical_zone
description: >-
  Uniform spherical zone z0 < z < z1 by Archimedes' cylindrical equal-area projection
  (Archimedes, "On the Sphere and Cylinder"; Snyder 1987, "Map Projections - A Working
  Manual", p. 76): z = z0 + (z1 - z0) u1, phi = 2 pi u2, (x, y) = sqrt(1 - z^2)(cos phi,
  sin phi); pdf 1/(2 pi (z1 - z0)). Inverse: u1 = (z - z0)/(z1 - z0), u2 = atan2 mod 1.
inputs: [u1, u2]
params:
  z0: [-0.9, -0.1]
  z1: [0, 0.9]
let:
  - zz: z0 + (z1 - z0)*u1
  - st: sqrt(1 - zz**2)
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: zz
measure: surface
pdf: 1/(2*pi*(z1 - z0))
support:
  domain: sphere
  where: ["z > z0", "z < z1"]
inverse:
  u1: (z - z0)/(z1 - z0)
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: PROVED}
