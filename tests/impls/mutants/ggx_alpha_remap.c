/* MUTANT (bug only for alpha > 0.5): the sampler applies a "roughness remap" for rough
 * surfaces that the pdf does not know about. */
#include <math.h>

#define PI 3.14159265358979323846

void ggx_isotropic_sample(const double *u, const double *params, double *m)
{
    double alpha = params[0];
    if (alpha > 0.5) alpha = 0.5 + 0.8 * (alpha - 0.5);   /* BUG: remap only here */
    const double a2 = alpha * alpha;
    const double q = 1.0 + (a2 - 1.0) * u[0];
    const double cos_t = sqrt((1.0 - u[0]) / q);
    const double sin_t = alpha * sqrt(u[0] / q);
    const double phi = 2.0 * PI * u[1];
    m[0] = sin_t * cos(phi); m[1] = sin_t * sin(phi); m[2] = cos_t;
}

double ggx_isotropic_pdf(const double *m, const double *params)
{
    if (m[2] <= 0.0) return 0.0;
    const double a2 = params[0] * params[0];
    const double d = (a2 - 1.0) * m[2] * m[2] + 1.0;
    return a2 * m[2] / (PI * d * d);
}
