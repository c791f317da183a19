name: fresnel_reflect_transmit
description: >-
  Reflect/transmit selection with a Fresnel weight that depends on a sampled quantity
  (as in a dielectric BSDF, pbrt-v4 DielectricBxDF::Sample_f, simplified): u1, u2 sample
  a cosine-weighted direction with cosine c = sqrt(1 - u1); Schlick's
  F(c) = F0 + (1 - F0)(1 - c)^5 with F0 = 1/25 is the probability of reflecting (keep the
  direction, z = c) and 1 - F(c) that of transmitting (mirror it below, z = -c). The
  selecting input s is compared with F(c) and discarded. Branch contributions:
  q_R = F(z) z/pi on z > 0 and q_T = (1 - F(-z)) (-z)/pi on z < 0; the branches have
  disjoint images and the pdf is their sum on the whole sphere.
inputs: [s, u1, u2]
let:
  - c: sqrt(1 - u1)
  - r: sqrt(u1)
  - phi: 2*pi*u2
  - F: 1/25 + 24*(1 - c)**5/25
select:
  input: s
  branches:
    - label: reflect
      weight: F
      output:
        - x: r*cos(phi)
        - y: r*sin(phi)
        - z: c
      pdf: where(z > 0, (1/25 + 24*(1 - z)**5/25)*z/pi, 0)
      inverse:
        u1: x**2 + y**2
        u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
    - label: transmit
      weight: 1 - F
      output:
        - x: r*cos(phi)
        - y: r*sin(phi)
        - z: -c
      pdf: where(z < 0, (24/25 - 24*(1 + z)**5/25)*(-z)/pi, 0)
      inverse:
        u1: x**2 + y**2
        u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
output: [x, y, z]
measure: surface
pdf: where(z > 0, (1/25 + 24*(1 - z)**5/25)*z/pi, (24/25 - 24*(1 + z)**5/25)*(-z)/pi)
support:
  domain: sphere
expect: {verdict: VERIFIED}
