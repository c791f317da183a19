name: fold_abs_sphere
description: >-
  Uniform sphere by the hat-box theorem with z = |1 - 2 u1| instead of 1 - 2 u1 (an Abs
  left over from a hemisphere sampler). |dz/du1| = 2 everywhere, so the area element is
  still 2 * 2 pi and |det J| * pdf = 1 with pdf 1/(4 pi) at every u; the pdf integrates to
  1 over the whole sphere. But u1 and 1 - u1 give the same point: the upper hemisphere is
  covered twice (2-to-1) and the lower hemisphere z < 0 is never sampled.
inputs: [u1, u2]
let:
  - z0: Abs(1 - 2*u1)
  - r: sqrt(1 - z0**2)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: z0
measure: surface
pdf: 1/(4*pi)
support:
  domain: sphere
expect: {verdict: FAILED, check: coverage, diagnosis: fold}
