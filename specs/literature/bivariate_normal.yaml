name: lit_bivariate_normal
description: >-
  Correlated bivariate normal from the Box-Muller transform (Box and Muller 1958, "A note
  on the generation of random normal deviates", Ann. Math. Stat. 29) and the Cholesky
  factor of [[1, rho], [rho, 1]] (Gentle 2003, "Random Number Generation and Monte Carlo
  Methods", sec. 5.3.1): z1 = R cos(2 pi u2), z2 = R sin(2 pi u2) with R = sqrt(-2 log u1),
  x = z1, y = rho z1 + sqrt(1 - rho^2) z2; pdf exp(-(x^2 - 2 rho x y + y^2)/(2 (1 - rho^2)))/(2 pi sqrt(1 - rho^2)).
inputs: [u1, u2]
params:
  rho: [-0.9, 0.9]
let:
  - R: sqrt(-2*log(u1))
  - z1: R*cos(2*pi*u2)
  - z2: R*sin(2*pi*u2)
output:
  - x: z1
  - y: rho*z1 + sqrt(1 - rho**2)*z2
measure: lebesgue
pdf: exp(-(x**2 - 2*rho*x*y + y**2)/(2*(1 - rho**2)))/(2*pi*sqrt(1 - rho**2))
support:
  domain: box
  box: {x: [-oo, oo], y: [-oo, oo]}
inverse:
  u1: exp(-(x**2 + ((y - rho*x)/sqrt(1 - rho**2))**2)/2)
  u2: where(atan2((y - rho*x)/sqrt(1 - rho**2), x) < 0, atan2((y - rho*x)/sqrt(1 - rho**2), x)/(2*pi) + 1, atan2((y - rho*x)/sqrt(1 - rho**2), x)/(2*pi))
expect: {verdict: PROVED}
