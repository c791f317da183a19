name: mix_selection_probability_forgotten
description: >-
  BROKEN on purpose. specs/mixtures/mis_cosine_uniform.yaml with the selection
  probabilities forgotten: each branch's contribution is its technique's pdf p_i instead
  of c_i p_i, and the pdf is p_1 + p_2. Branch i's identity fails with the constant
  ratio 1/c_i (10/3 for the cosine branch, 10/7 for the uniform one), and the pdf
  integrates to 2.
inputs: [u1, u2]
select:
  input: u1
  remap: t
  branches:
    - label: cosine
      weight: 3/10
      spec: ../cosine_hemisphere.yaml
      inputs: [t, u2]
      pdf: z/pi
    - label: uniform
      weight: 7/10
      spec: ../uniform_hemisphere.yaml
      inputs: [t, u2]
      pdf: 1/(2*pi)
output: [x, y, z]
measure: surface
pdf: z/pi + 1/(2*pi)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: FAILED, check: identity, diagnosis: constant_ratio, ratio: 3.3333333333333335}
