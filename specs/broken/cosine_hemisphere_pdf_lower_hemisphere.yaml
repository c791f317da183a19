name: cosine_hemisphere_pdf_lower_hemisphere
description: >-
  BROKEN on purpose. Malley's method (pbrt-v4 sampling.h, SampleCosineHemisphere) with
  a "two-sided" pdf |cos(theta)|/pi declared over the whole sphere. On the image of T
  (the upper hemisphere) |z| = z, so the pointwise identity holds exactly; but the pdf
  is also positive on the lower hemisphere, which T never reaches, and it integrates
  to 2 over the sphere instead of 1. Only the normalisation (and coverage) checks can
  catch it.
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: sqrt(1 - u1)
measure: surface
pdf: Abs(z)/pi
support:
  domain: sphere
inverse:
  u1: x**2 + y**2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: FAILED, check: normalisation, diagnosis: integral, ratio: 2}
