name: vndf_ggx_many_lets
description: >-
  GGX visible-normal sampling (Heitz 2018, "Sampling the GGX distribution of visible
  normals", JCGT 7(4)), isotropic, view V = (sin(tv), 0, cos(tv)), written step by step with
  28 lets: Vh = normalize(alpha Vx, alpha Vy, Vz), T1 = (0, 1, 0) (Vy = 0), T2 = Vh x T1,
  a disk point (t1, t2) warped by s = (1 + Vh_z)/2, Nh on the hemisphere of Vh, and
  Ne = normalize(alpha Nh_x, alpha Nh_y, Nh_z). The pdf of Ne is the distribution of visible
  normals D_V(N) = G1(V) max(0, V.N) D(N)/V_z with D(N) = 1/(pi alpha^2 ((x^2 + y^2)/alpha^2
  + z^2)^2) and G1 = 2/(1 + sqrt(1 + alpha^2 tan^2(tv))).
inputs: [u1, u2]
params:
  alpha: [0.1, 1]
  tv: [0.1, 1.4]
let:
  - vx: sin(tv)
  - vz: cos(tv)
  - hx0: alpha*vx
  - hz0: vz
  - hn: sqrt(hx0**2 + hz0**2)
  - hx: hx0/hn
  - hz: hz0/hn
  - t2x: -hz
  - t2z: hx
  - r: sqrt(u1)
  - phi: 2*pi*u2
  - c: cos(phi)
  - sn: sin(phi)
  - t1: r*c
  - t2a: r*sn
  - s: (1 + hz)/2
  - k: sqrt(1 - t1**2)
  - t2: (1 - s)*k + s*t2a
  - w2: 1 - t1**2 - t2**2
  - w: sqrt(w2)
  - nx: t2*t2x + w*hx
  - ny: t1
  - nz: t2*t2z + w*hz
  - ex: alpha*nx
  - ey: alpha*ny
  - ez: nz
  - en2: ex**2 + ey**2 + ez**2
  - en: sqrt(en2)
output:
  - x: ex/en
  - y: ey/en
  - z: ez/en
measure: surface
pdf: >-
  2/(1 + sqrt(1 + alpha**2*tan(tv)**2))*(sin(tv)*x + cos(tv)*z)
  /(pi*alpha**2*((x**2 + y**2)/alpha**2 + z**2)**2*cos(tv))
support:
  domain: sphere
  where: ["z > 0", "sin(tv)*x + cos(tv)*z > 0"]
expect: {verdict: VERIFIED}
