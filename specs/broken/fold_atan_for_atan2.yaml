name: fold_atan_for_atan2
description: >-
  Uniform sphere direction (hat-box theorem) converted to spherical angles for an
  environment-map lookup, with the azimuth computed as atan(y/x) (wrapped to [0, 2 pi))
  instead of atan2(y, x). atan(tan(t)) has derivative 1 wherever it is smooth, so
  |det J| * sin(theta) * pdf = 1 with pdf 1/(4 pi) at every u, and the pdf integrates to 1
  over theta in [0, pi], phi in [0, 2 pi]. But directions with x < 0 are sent to the
  antipodal azimuth: phi in (0, pi/2) and (3 pi/2, 2 pi) are covered twice and
  phi in (pi/2, 3 pi/2) is never sampled.
inputs: [u1, u2]
let:
  - zc: 1 - 2*u1
  - s: sqrt(1 - zc**2)
  - vx: s*cos(2*pi*u2)
  - vy: s*sin(2*pi*u2)
  - p0: atan(vy/vx)
output:
  - theta: acos(zc)
  - phi: where(p0 < 0, p0 + 2*pi, p0)
measure: {density: sin(theta)}
pdf: 1/(4*pi)
support:
  domain: box
  box: {theta: [0, pi], phi: [0, 2*pi]}
expect: {verdict: FAILED, check: coverage, diagnosis: fold}
