name: mix_weights_not_summing
description: >-
  BROKEN on purpose. specs/mixtures/mis_cosine_uniform.yaml with technique weights 3/10
  and 6/10 (a renormalisation forgotten after a technique was made cheaper): the
  selection thresholds end at 9/10, so the inputs above them select no branch (code with
  an `else` hands them to the last branch, whose remapped input then exceeds 1).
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
      weight: 6/10
      spec: ../uniform_hemisphere.yaml
      inputs: [t, u2]
output: [x, y, z]
measure: surface
pdf: 3*z/(10*pi) + 6/(20*pi)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: FAILED, check: weights}
