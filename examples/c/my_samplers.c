/* my_samplers.c -- see my_samplers.h. */
#include "my_samplers.h"

#include <math.h>

#define MY_PI 3.14159265358979323846
#define MY_PI_F 3.14159265f

void my_concentric_disk_sample(const double *u, const double *params, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)params;
    if (a == 0.0 && b == 0.0) {
        x[0] = x[1] = 0.0;
        return;
    }
    if (fabs(a) > fabs(b)) {
        r = a;
        phi = (MY_PI / 4.0) * (b / a);
    } else {
        r = b;
        phi = MY_PI / 2.0 - (MY_PI / 4.0) * (a / b);
    }
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}

double my_concentric_disk_pdf(const double *x, const double *params)
{
    (void)params;
    return (x[0] * x[0] + x[1] * x[1] <= 1.0) ? 1.0 / MY_PI : 0.0;
}

void my_concentric_disk_sample_f(const float *u, const float *params, float *x)
{
    const float a = 2.0f * u[0] - 1.0f, b = 2.0f * u[1] - 1.0f;
    float r, phi;
    (void)params;
    if (a == 0.0f && b == 0.0f) {
        x[0] = x[1] = 0.0f;
        return;
    }
    if (fabsf(a) > fabsf(b)) {
        r = a;
        phi = (MY_PI_F / 4.0f) * (b / a);
    } else {
        r = b;
        phi = MY_PI_F / 2.0f - (MY_PI_F / 4.0f) * (a / b);
    }
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
}

float my_concentric_disk_pdf_f(const float *x, const float *params)
{
    (void)params;
    return (x[0] * x[0] + x[1] * x[1] <= 1.0f) ? 1.0f / MY_PI_F : 0.0f;
}

void my_uniform_sphere_sample_f(const float *u, const float *params, float *x)
{
    const float z = 1.0f - 2.0f * u[0];
    const float r = sqrtf(fmaxf(0.0f, 1.0f - z * z));
    const float phi = 2.0f * MY_PI_F * u[1];
    (void)params;
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
    x[2] = z;
}

float my_uniform_sphere_pdf_f(const float *x, const float *params)
{
    (void)x;
    (void)params;
    return 1.0f / (4.0f * MY_PI_F);
}

void buggy_concentric_disk_sample(const double *u, const double *params, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)params;
    if (fabs(a) > fabs(b)) {
        r = a;
        phi = (MY_PI / 4.0) * (b / a);
    } else {
        r = b;
        phi = MY_PI / 2.0 - (MY_PI / 2.0) * (a / b); /* the bug: pi/2 for pi/4 */
    }
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}
