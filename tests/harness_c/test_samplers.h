/* Hand-written reference samplers shared by the harness test drivers (samplers.c,
 * points.c) and benchmarks/bench_harness.c.  Each is next to its pdf; all are
 * static inline so a driver that uses only some of them compiles warning-free. */
#ifndef ISVAL_TEST_SAMPLERS_H
#define ISVAL_TEST_SAMPLERS_H

#include <math.h>

#define PI 3.14159265358979323846
#define PI_F 3.14159265f

static inline void cos_hemi(const double *u, const double *p, double *x)
{
    const double r = sqrt(u[0]), phi = 2.0 * PI * u[1];
    (void)p;
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
    x[2] = sqrt(1.0 - u[0]);
}
static inline double cos_hemi_pdf(const double *x, const double *p) { (void)p; return x[2] / PI; }
static inline void cos_hemi_f(const float *u, const float *p, float *x)
{
    const float r = sqrtf(u[0]), phi = 2.0f * PI_F * u[1];
    (void)p;
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
    x[2] = sqrtf(1.0f - u[0]);
}
static inline float cos_hemi_pdf_f(const float *x, const float *p) { (void)p; return x[2] / PI_F; }
static inline void concentric(const double *u, const double *p, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)p;
    if (fabs(a) > fabs(b)) { r = a; phi = PI / 4.0 * (b / a); }
    else { r = b; phi = PI / 2.0 - PI / 4.0 * (a / b); }
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}
static inline double disk_pdf(const double *x, const double *p) { (void)p; return x[0] * x[0] + x[1] * x[1] <= 1.0 ? 1.0 / PI : 0.0; }
static inline void sphere_f(const float *u, const float *p, float *x)
{
    const float z = 1.0f - 2.0f * u[0], r = sqrtf(fmaxf(0.0f, 1.0f - z * z)), phi = 2.0f * PI_F * u[1];
    (void)p;
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
    x[2] = z;
}
static inline float sphere_pdf_f(const float *x, const float *p) { (void)x; (void)p; return 1.0f / (4.0f * PI_F); }
static inline void concentric_branch_bug(const double *u, const double *p, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)p;
    if (fabs(a) > fabs(b)) { r = a; phi = PI / 4.0 * (b / a); }
    else { r = b; phi = PI / 2.0 - PI / 2.0 * (a / b); } /* bug: pi/2 for pi/4 */
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}

#endif
