name: two_lobe_interval
description: >-
  The smallest one-sample mixture: x = where(u < 1/2, 2u, sqrt(2u - 1)) on [0, 1).
  With probability 1/2 the remapped input t = 2u (resp. 2u - 1) is used as is (density
  1) or through sqrt (density 2x), so branch contributions are q_1 = 1/2 and
  q_2 = x and the pdf is their sum 1/2 + x. As a single map the identity fails (the map
  is 2-to-1); per branch |dT_i/dt| q_i(T_i(t)) = w_i holds.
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
      inverse: {t: x}
    - label: sqrt
      weight: 1/2
      output:
        - x: sqrt(t)
      pdf: x
      inverse: {t: x**2}
output: [x]
measure: lebesgue
pdf: 1/2 + x
support:
  domain: box
  box: {x: [0, 1]}
expect: {verdict: VERIFIED}
