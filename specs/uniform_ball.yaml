name: uniform_ball
description: >-
  Uniform point in the unit ball (3-D volume sampling; pbrt-v4 style spherical coordinates):
  r = u1^(1/3) so that P(r < R) = R^3, z = 1 - 2 u2 uniform on the sphere, phi = 2 pi u3.
  |det J| = (4 pi / 3), so the pdf is 3/(4 pi) per unit volume inside the ball.
inputs: [u1, u2, u3]
let:
  - r: u1**(1/3)
  - zc: 1 - 2*u2
  - s: sqrt(1 - zc**2)
  - phi: 2*pi*u3
output:
  - x: r*s*cos(phi)
  - y: r*s*sin(phi)
  - z: r*zc
measure: lebesgue
pdf: 3/(4*pi)
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1], z: [-1, 1]}
  where: ["x**2 + y**2 + z**2 < 1"]
inverse:
  u1: (x**2 + y**2 + z**2)**(3/2)
  u2: (1 - z/sqrt(x**2 + y**2 + z**2))/2
  u3: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: VERIFIED}
