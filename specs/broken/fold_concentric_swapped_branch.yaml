name: fold_concentric_swapped_branch
description: >-
  Shirley-Chiu concentric map with a copy-paste bug in the |a| <= |b| branch: it reuses
  the first branch's angle formula with a and b exchanged, phi = (pi/4)(a/b), and drops
  the pi/2 offset (correct: pi/2 - (pi/4)(a/b)). Each branch alone is area preserving up
  to the constant pi (|det d(r,phi)/d(a,b)| = (pi/4)/|r|, polar element |r|), so
  |det J| * pdf = 1 everywhere and the pdf 1/pi integrates to 1 over the disk. But the top
  and bottom wedges now land on the right and left wedges: |x| > |y| is covered twice and
  |y| > |x| is never sampled. Only a global coverage check can see it.
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - r: where(Abs(a) > Abs(b), a, b)
  - phi: where(Abs(a) > Abs(b), pi/4*(b/a), pi/4*(a/b))
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
expect: {verdict: FAILED, check: coverage, diagnosis: fold}
