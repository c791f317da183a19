name: lit_vndf_ggx_heitz
description: >-
  Visible-normal sampling of anisotropic GGX written as Heitz's listing (Heitz 2018,
  "Sampling the GGX distribution of visible normals", JCGT 7(4), listing 1), for the view
  Ve = (sin th, 0, cos th): Vh = normalize(ax Ve.x, ay Ve.y, Ve.z), T1 = (-Vh.y, Vh.x, 0)/|.|
  (or (1, 0, 0)), T2 = Vh x T1, (t1, t2) = sqrt(u1)(cos, sin)(2 pi u2), s = (1 + Vh.z)/2,
  t2 = (1 - s) sqrt(1 - t1^2) + s t2, Nh = t1 T1 + t2 T2 + sqrt(max(0, 1 - t1^2 - t2^2)) Vh,
  Ne = normalize(ax Nh.x, ay Nh.y, max(0, Nh.z)); pdf D_Ve(N) = G1(Ve) max(0, Ve.N) D(N)/Ve.z
  with D(N) = 1/(pi ax ay (x^2/ax^2 + y^2/ay^2 + z^2)^2) and G1 = 2/(1 + sqrt(1 + ax^2 tan^2 th)).
  The listing's two max(0, .) clamps in the map (no-ops on the exact map: 1 - t1^2 - t2^2 >= 0
  on the disk, Nh.z >= 0 on the hemisphere; they guard float round-off) are left out here
  because `isval gen` cannot print the branches they put into the Jacobian; the one in the
  pdf is kept. Declared in three stages, each its own change of variables: the warped disk
  sample (p1, p2) with density 1/(pi s); the projection onto the hemisphere around Vh, whose
  points Nh have the visible-normal density of the stretched (alpha = 1) configuration,
  2 max(0, Vh.Nh)/(pi (1 + Vh.z)) per solid angle; and the unstretch Ne = normalize(A Nh),
  A = diag(ax, ay, 1), whose area factor on the sphere is ax ay/|A Nh|^3.
inputs: [u1, u2]
params:
  ax: [0.1, 1]
  ay: [0.1, 1]
  th: [0.1, 1.4]
let:
  - vex: sin(th)
  - vey: 0
  - vez: cos(th)
  - hl: sqrt((ax*vex)**2 + (ay*vey)**2 + vez**2)
  - vhx: ax*vex/hl
  - vhy: ay*vey/hl
  - vhz: vez/hl
  - lensq: vhx**2 + vhy**2
  - t1x: where(lensq > 0, -vhy/sqrt(lensq), 1)
  - t1y: where(lensq > 0, vhx/sqrt(lensq), 0)
  - t1z: 0
  - t2x: vhy*t1z - vhz*t1y
  - t2y: vhz*t1x - vhx*t1z
  - t2z: vhx*t1y - vhy*t1x
  - rr: sqrt(u1)
  - ph: 2*pi*u2
  - p1: rr*cos(ph)
  - s: (1 + vhz)/2
  - p2: (1 - s)*sqrt(1 - p1**2) + s*rr*sin(ph)
  - pz: sqrt(1 - p1**2 - p2**2)
  - nhx: p1*t1x + p2*t2x + pz*vhx
  - nhy: p1*t1y + p2*t2y + pz*vhy
  - nhz: p1*t1z + p2*t2z + pz*vhz
  - nl: sqrt((ax*nhx)**2 + (ay*nhy)**2 + nhz**2)
output:
  - x: ax*nhx/nl
  - y: ay*nhy/nl
  - z: nhz/nl
measure: surface
pdf: 2/(1 + sqrt(1 + ax**2*tan(th)**2))*Max(0, sin(th)*x + cos(th)*z)/(pi*ax*ay*(x**2/ax**2 + y**2/ay**2 + z**2)**2*cos(th))
support:
  domain: sphere
  where: ["z > 0"]
stages:
  - coords: [p1, p2]
    box: {p1: [-2, 2], p2: [-2, 2]}
    pdf: 2/(pi*(1 + cos(th)/sqrt((ax*sin(th))**2 + cos(th)**2)))
  - coords: [nhx, nhy, nhz]
    domain: sphere
    pdf: 2*Max(0, ax*sin(th)*nhx + cos(th)*nhz)/(pi*(sqrt((ax*sin(th))**2 + cos(th)**2) + cos(th)))
expect: {verdict: VERIFIED}
