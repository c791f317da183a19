name: diffuse_ggx
description: >-
  A two-lobe BSDF sampler (pbrt-style lobe selection with a constant weight): the first
  input picks the diffuse lobe with probability 1/4 and the GGX lobe with probability
  3/4 and is then discarded; the two remaining inputs sample the chosen lobe, each lobe
  being a library spec (cosine_hemisphere, ggx_isotropic with its alpha bound to this
  spec's alpha). The returned pdf is the mixture 1/4 z/pi + 3/4 D(m) cos(theta_m).
inputs: [s, u1, u2]
params:
  alpha: [0.05, 1]
select:
  input: s
  branches:
    - label: diffuse
      weight: 1/4
      spec: ../cosine_hemisphere.yaml
    - label: ggx
      weight: 3/4
      spec: ../ggx_isotropic.yaml
      bind: {alpha: alpha}
output: [x, y, z]
measure: surface
pdf: z/(4*pi) + 3*alpha**2*z/(4*pi*((alpha**2 - 1)*z**2 + 1)**2)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: VERIFIED}
