name: concentric_disk_branch_bug
description: >-
  BROKEN on purpose. Shirley-Chiu concentric disk map (Shirley and Chiu 1997; pbrt-v4
  sampling.h, SampleUniformDiskConcentric) with a typo in the second wedge only:
  phi = pi/2 - (pi/2)(a/b) instead of pi/2 - (pi/4)(a/b). In the |a| > |b| wedges the
  map is correct (ratio 1); in the |a| <= |b| wedges, i.e. |2 u1 - 1| <= |2 u2 - 1|
  (the bottom and top triangles of the unit square), |det J| = 2 pi and the ratio is 2,
  and the images of the two wedge families overlap. The failing region is exactly that
  branch's part of u-space; the ratio is not one constant over the whole square.
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - r: where(Abs(a) > Abs(b), a, b)
  - phi: where(Abs(a) > Abs(b), pi/4*(b/a), pi/2 - pi/2*(a/b))
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
expect: {verdict: FAILED, check: identity, diagnosis: region}
