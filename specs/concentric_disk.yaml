name: concentric_disk
description: >-
  Shirley-Chiu concentric square-to-disk map (Shirley and Chiu 1997, "A low distortion
  map between disk and square"; pbrt-v4 sampling.h, SampleUniformDiskConcentric).
  With a = 2 u1 - 1, b = 2 u2 - 1: if |a| > |b| then r = a, phi = (pi/4)(b/a), else
  r = b, phi = pi/2 - (pi/4)(a/b); (x, y) = r (cos phi, sin phi). In either wedge
  d(r, phi)/d(a, b) has determinant (pi/4)/r and the polar element contributes |r|,
  so |det J| = 4 * pi/4 = pi and the pdf is 1/pi. The inverse is piecewise on
  |x| > |y| (the image of the |a| > |b| wedges): a = sign(x) sqrt(x^2+y^2),
  b = a (4/pi) atan(y/x), and symmetrically with x and y exchanged.
inputs: [u1, u2]
let:
  - a: 2*u1 - 1
  - b: 2*u2 - 1
  - r: where(Abs(a) > Abs(b), a, b)
  - phi: where(Abs(a) > Abs(b), pi/4*(b/a), pi/2 - pi/4*(a/b))
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/pi
support:
  domain: box
  box: {x: [-1, 1], y: [-1, 1]}
  where: ["x**2 + y**2 < 1"]
inverse:
  u1: where(Abs(x) > Abs(y), (sign(x)*sqrt(x**2 + y**2) + 1)/2, (sign(y)*sqrt(x**2 + y**2)*(4/pi)*atan(x/y) + 1)/2)
  u2: where(Abs(x) > Abs(y), (sign(x)*sqrt(x**2 + y**2)*(4/pi)*atan(y/x) + 1)/2, (sign(y)*sqrt(x**2 + y**2) + 1)/2)
expect: {verdict: VERIFIED}
