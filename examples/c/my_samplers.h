/* my_samplers.h -- hand-written samplers of the kind a renderer ships (the code under
 * test in check_samplers.c).  Same ABI as isval_check.h and the generated headers. */
#ifndef MY_SAMPLERS_H
#define MY_SAMPLERS_H

/* Shirley-Chiu concentric square-to-disk map, pdf 1/pi on the unit disk. */
void my_concentric_disk_sample(const double *u, const double *params, double *x);
double my_concentric_disk_pdf(const double *x, const double *params);
void my_concentric_disk_sample_f(const float *u, const float *params, float *x);
float my_concentric_disk_pdf_f(const float *x, const float *params);

/* Uniform sphere (z = 1 - 2 u1, r = sqrt(1 - z^2), phi = 2 pi u2), float only:
 * r = sqrt(1 - z*z) loses most of its digits near the poles in float -- the
 * harness must neither fail it nor hide a real bug there.  pdf = 1/(4 pi). */
void my_uniform_sphere_sample_f(const float *u, const float *params, float *x);
float my_uniform_sphere_pdf_f(const float *x, const float *params);

/* BROKEN on purpose: concentric disk with a typo in the |a| <= |b| branch only,
 * phi = pi/2 - (pi/2)(a/b) instead of (pi/4)(a/b): |det J| doubles there. */
void buggy_concentric_disk_sample(const double *u, const double *params, double *x);

#endif
