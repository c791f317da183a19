name: beckmann_missing_cos
description: >-
  BROKEN on purpose. Beckmann normal sampling (Walter et al. 2007, eqs. 28-29:
  tan^2(theta_m) = -alpha^2 log(1 - u1)) is correct, but the pdf returns the NDF D(m)
  itself instead of D(m) cos(theta_m): D(m) is normalised against the projected area
  (integral of D(m) cos(theta_m) d(omega) = 1), not against solid angle. The ratio
  |det J| pdf = 1/cos(theta_m) = 1/z is not constant; it tends to 1 only as u1 -> 0
  and grows without bound at grazing normals (u1 -> 1, most strongly for large alpha).
inputs: [u1, u2]
params:
  alpha: [0.05, 1]
let:
  - t: -alpha**2*log(1 - u1)
  - ct: 1/sqrt(1 + t)
  - st: sqrt(t/(1 + t))
  - phi: 2*pi*u2
output:
  - x: st*cos(phi)
  - y: st*sin(phi)
  - z: ct
measure: surface
pdf: exp(-(1 - z**2)/(alpha**2*z**2))/(pi*alpha**2*z**4)
support:
  domain: sphere
  where: ["z > 0"]
inverse:
  u1: 1 - exp(-(1 - z**2)/(alpha**2*z**2))
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
expect: {verdict: FAILED, check: identity, diagnosis: region}
