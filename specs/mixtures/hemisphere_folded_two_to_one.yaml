name: hemisphere_folded_two_to_one
description: >-
  specs/broken/hemisphere_two_to_one.yaml with the fold declared: phi = 4 pi u2 wraps the
  uniform hemisphere map around twice, so T is 2-to-1 with preimage branches
  u2 < 1/2 and u2 >= 1/2. Each branch, on its own local input (u2 = t/2 or (1 + t)/2),
  is the uniform hemisphere map with |det J| = 4 pi, i.e. contributes
  q_i = p_in/|det J| = 1/(4 pi); the density of T(u) is the sum over preimages,
  2/(4 pi) = 1/(2 pi): the pdf normalised over the image is correct once the map is
  declared 2-to-1.
inputs: [u1, u2]
let:
  - r: sqrt(u1*(2 - u1))
  - phi: 4*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
  - z: 1 - u1
preimages:
  input: u2
  remap: t
  branches:
    - label: first_turn
      below: 1/2
      pdf: 1/(4*pi)
      inverse:
        u1: 1 - z
        t: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
    - label: second_turn
      pdf: 1/(4*pi)
      inverse:
        u1: 1 - z
        t: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
measure: surface
pdf: 1/(2*pi)
support:
  domain: sphere
  where: ["z > 0"]
expect: {verdict: VERIFIED}
