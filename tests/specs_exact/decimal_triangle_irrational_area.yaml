name: decimal_triangle_irrational_area
description: >-
  Uniform triangle with 20-digit decimal vertices v0 = 0, v1 = (a, 0, 0), v2 = (0, b, c);
  |e1 x e2| = a sqrt(b^2 + c^2), so pdf = 2/(a sqrt(b^2 + c^2)).
inputs: [u1, u2]
let:
  - s: sqrt(u1)
  - b1: u2*s
  - b2: s*(1 - u2)
output:
  - x: 0.12345678901234567891*b1
  - y: 0.98765432109876543211*b2
  - z: 0.55555555555555555557*b2
measure: surface
pdf: 2/(0.12345678901234567891*sqrt(0.98765432109876543211**2 + 0.55555555555555555557**2))
support:
  domain: triangle
  vertices: [[0, 0, 0], [0.12345678901234567891, 0, 0], [0, 0.98765432109876543211, 0.55555555555555555557]]
