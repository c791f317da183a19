name: mix_single_lobe_pdf
description: >-
  BROKEN on purpose. specs/mixtures/diffuse_ggx.yaml returning the chosen lobe's pdf
  instead of the mixture: here the diffuse lobe's z/pi, whatever lobe was sampled. The
  per-branch identities hold and z/pi even integrates to 1, so only pdf = Σ q_i (and the
  whole-sampler coverage) can catch it; the report says the pdf is branch 1's lobe
  density alone.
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
pdf: z/pi
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: FAILED, check: mixture-pdf}
