/* Uniform cone sampling (pbrt-v4 SampleUniformCone). */
#include <math.h>

#define PI 3.14159265358979323846

void uniform_cone_sample(const double *u, const double *params, double *w)
{
    const double cos_max = params[0];
    const double cos_t = (1.0 - u[0]) + u[0] * cos_max;
    const double sin_t = sqrt(fmax(0.0, 1.0 - cos_t * cos_t));
    const double phi = 2.0 * PI * u[1];
    w[0] = sin_t * cos(phi);
    w[1] = sin_t * sin(phi);
    w[2] = cos_t;
}

double uniform_cone_pdf(const double *w, const double *params)
{
    const double cos_max = params[0];
    if (w[2] < cos_max) return 0.0;
    return 1.0 / (2.0 * PI * (1.0 - cos_max));
}
