/* Polar uniform disk (pbrt-v4 SampleUniformDiskPolar): r = sqrt(u1), phi = 2 pi u2. */
#include <math.h>

#define TWO_PI 6.28318530717958647692
#define INV_PI 0.31830988618379067154

void uniform_disk_polar_sample(const double *u, const double *params, double *p)
{
    (void)params;
    const double r = sqrt(u[0]);
    const double phi = TWO_PI * u[1];
    p[0] = r * cos(phi);
    p[1] = r * sin(phi);
}

double uniform_disk_polar_pdf(const double *p, const double *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0 ? INV_PI : 0.0;
}
