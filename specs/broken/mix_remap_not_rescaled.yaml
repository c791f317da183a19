name: mix_remap_not_rescaled
description: >-
  BROKEN on purpose. specs/mixtures/two_lobe_interval.yaml with the second branch
  reusing the selecting input u as is, x = sqrt(u), instead of the rescaled
  t = (u - 1/2)/(1/2). On that branch u = (1 + t)/2, so |dx/dt| = 1/(4x) and
  |dx/dt| q_2 / w_2 = 1/2: branch 2's identity fails with the constant ratio 1/2 (its
  image is [sqrt(1/2), 1), not [0, 1)).
inputs: [u]
select:
  input: u
  remap: t
  branches:
    - label: linear
      weight: 1/2
      output:
        - x: t
      pdf: 1/2
    - label: sqrt
      weight: 1/2
      output:
        - x: sqrt(u)
      pdf: x
output: [x]
measure: lebesgue
pdf: 1/2 + x
support:
  domain: box
  box: {x: [0, 1]}
expect: {verdict: FAILED, check: identity, diagnosis: constant_ratio, ratio: 0.5}
