name: mis_cosine_uniform
description: >-
  One-sample MIS of two techniques (Veach 1997, section 9.2.4): technique 1
  (cosine_hemisphere) is chosen with probability c_1 = 3/10, technique 2
  (uniform_hemisphere) with c_2 = 7/10, by the first input, which is then rescaled
  (t = u1/c_1 or (u1 - c_1)/c_2) and reused as the technique's first input. With the
  balance heuristic the estimator divides by the mixture c_1 p_1 + c_2 p_2, which is
  the pdf declared here.
inputs: [u1, u2]
select:
  input: u1
  remap: t
  branches:
    - label: cosine
      weight: 3/10
      spec: ../cosine_hemisphere.yaml
      inputs: [t, u2]
    - label: uniform
      weight: 7/10
      spec: ../uniform_hemisphere.yaml
      inputs: [t, u2]
output: [x, y, z]
measure: surface
pdf: 3*z/(10*pi) + 7/(20*pi)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: VERIFIED}
