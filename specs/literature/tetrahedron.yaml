name: lit_tetrahedron
description: >-
  Uniform point in the simplex x, y, z >= 0, x + y + z <= 1 by sequential conditional
  inversion (Devroye 1986, "Non-Uniform Random Variate Generation", ch. V.2; the
  marginal of x is 3 (1 - x)^2): x = 1 - cbrt(1 - u1), y = (1 - x)(1 - sqrt(1 - u2)),
  z = (1 - x - y) u3; pdf 6. Inverse: u1 = 1 - (1 - x)^3, u2 = 1 - ((1 - x - y)/(1 - x))^2,
  u3 = z/(1 - x - y).
inputs: [u1, u2, u3]
let:
  - xx: 1 - cbrt(1 - u1)
  - yy: (1 - xx)*(1 - sqrt(1 - u2))
output:
  - x: xx
  - y: yy
  - z: (1 - xx - yy)*u3
measure: lebesgue
pdf: 6
support:
  domain: box
  box: {x: [0, 1], y: [0, 1], z: [0, 1]}
  where: ["x + y + z < 1"]
inverse:
  u1: 1 - (1 - x)**3
  u2: 1 - ((1 - x - y)/(1 - x))**2
  u3: z/(1 - x - y)
expect: {verdict: PROVED}
