name: lit_visible_hemisphere_heitz
description: >-
  The stretched-configuration core of visible-normal sampling (Heitz 2018, "Sampling the GGX
  distribution of visible normals", JCGT 7(4), listing 1, with alpha_x = alpha_y = 1, where
  D = 1/pi on the upper hemisphere and G1 = 2 cos th/(1 + cos th)), for the view
  Vh = (sin th, 0, cos th): T1 = (0, 1, 0), T2 = Vh x T1 = (-cos th, 0, sin th),
  (t1, t2) = sqrt(u1)(cos, sin)(2 pi u2), s = (1 + Vh.z)/2, t2 = (1 - s) sqrt(1 - t1^2) + s t2,
  Nh = t1 T1 + t2 T2 + sqrt(1 - t1^2 - t2^2) Vh; pdf D_V(N) = G1 max(0, Vh.N) D/Vh.z
  = 2 max(0, Vh.N)/(pi (1 + cos th)). Declared in two stages, each its own change of
  variables: the warped disk sample (t1, t2) with density 1/(pi s) (the warp scales t2 by s),
  then the projection onto the hemisphere around Vh (area factor 1/sqrt(1 - t1^2 - t2^2)).
inputs: [u1, u2]
params:
  th: [0.1, 1.4]
let:
  - vhx: sin(th)
  - vhz: cos(th)
  - s: (1 + vhz)/2
  - rr: sqrt(u1)
  - ph: 2*pi*u2
  - t1: rr*cos(ph)
  - t2: (1 - s)*sqrt(1 - t1**2) + s*rr*sin(ph)
  - tz: sqrt(1 - t1**2 - t2**2)
output:
  - x: -t2*vhz + tz*vhx
  - y: t1
  - z: t2*vhx + tz*vhz
measure: surface
pdf: 2*Max(0, sin(th)*x + cos(th)*z)/(pi*(1 + cos(th)))
support:
  domain: sphere
  where: ["z > 0"]
stages:
  - coords: [t1, t2]
    box: {t1: [-2, 2], t2: [-2, 2]}
    pdf: 2/(pi*(1 + cos(th)))
expect: {verdict: VERIFIED}
