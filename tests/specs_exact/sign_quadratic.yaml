name: signed_quadratic
description: >-
  x = sign(a)(|a| + a^2)/2 with a = 2 u1 - 1 maps [-1, 1] onto itself monotonically;
  dx/du1 = 1 + 2|a| = sqrt(1 + 8|x|), so pdf = 1/sqrt(1 + 8|x|); y = u2.
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
output:
  - x: sign(a)*(Abs(a) + a**2)/2
  - y: u2
measure: lebesgue
pdf: 1/sqrt(1 + 8*Abs(x))
support:
  domain: box
  box: {x: [-1, 1], y: [0, 1]}
