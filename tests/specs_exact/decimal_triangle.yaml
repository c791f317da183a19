name: decimal_triangle
description: >-
  Uniform triangle with 20-digit decimal vertices v0 = 0, v1 = (a, 0, 0), v2 = (0, b, c) where
  (b, c) = (0.6 k, 0.8 k): |e1 x e2| = a sqrt(b^2 + c^2) = a k, so pdf = 2/(a k) exactly.
inputs: [u1, u2]
let:
  - s: sqrt(u1)
  - b1: u2*s
  - b2: s*(1 - u2)
output:
  - x: 0.12345678901234567891*b1
  - y: 0.592592592659259259266*b2
  - z: 0.790123456879012345688*b2
measure: surface
pdf: 2/(0.12345678901234567891*0.98765432109876543211)
support:
  domain: triangle
  vertices: [[0, 0, 0], [0.12345678901234567891, 0, 0], [0, 0.592592592659259259266, 0.790123456879012345688]]
