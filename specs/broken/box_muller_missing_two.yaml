name: box_muller_missing_two
description: >-
  BROKEN on purpose. Box-Muller (Box and Muller 1958) with the radius written
  r = sqrt(-log(u1)) instead of sqrt(-2 log(u1)), while the pdf is still the standard
  bivariate normal exp(-(x^2 + y^2)/2)/(2 pi). The samples are normal with variance
  1/2, so |det J| = pi/u1 and pdf(T(u)) = sqrt(u1)/(2 pi): the ratio is
  1/(2 sqrt(u1)), not constant (1 only at u1 = 1/4), so the identity fails on all of
  u-space except the curve u1 = 1/4.
inputs: [u1, u2]
let:
  - r: sqrt(-log(u1))
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: exp(-(x**2 + y**2)/2)/(2*pi)
support:
  domain: box
  box: {x: [-oo, oo], y: [-oo, oo]}
expect: {verdict: FAILED, check: identity, diagnosis: region}
