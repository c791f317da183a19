/* Uniform sphere sampling (pbrt-v4 SampleUniformSphere). */
#include <math.h>

#define PI 3.14159265358979323846
#define INV_4PI 0.07957747154594766788

void uniform_sphere_sample(const double *u, const double *params, double *w)
{
    (void)params;
    const double z = 1.0 - 2.0 * u[0];
    const double r = sqrt(fmax(0.0, 1.0 - z * z));
    const double phi = 2.0 * PI * u[1];
    w[0] = r * cos(phi);
    w[1] = r * sin(phi);
    w[2] = z;
}

double uniform_sphere_pdf(const double *w, const double *params)
{
    (void)w; (void)params;
    return INV_4PI;
}
