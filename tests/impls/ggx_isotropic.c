/* GGX (Trowbridge-Reitz) microfacet normal sampling, pdf D(m) cos(theta_m). */
#include <math.h>

#define PI 3.14159265358979323846

static inline double ggx_D(double cos_t, double alpha)
{
    const double a2 = alpha * alpha;
    const double d = (a2 - 1.0) * cos_t * cos_t + 1.0;
    return a2 / (PI * d * d);
}

void ggx_isotropic_sample(const double *u, const double *params, double *m)
{
    const double alpha = params[0], a2 = alpha * alpha;
    const double q = 1.0 + (a2 - 1.0) * u[0];
    const double cos_t = sqrt((1.0 - u[0]) / q);
    const double sin_t = alpha * sqrt(u[0] / q);
    const double phi = 2.0 * PI * u[1];
    m[0] = sin_t * cos(phi);
    m[1] = sin_t * sin(phi);
    m[2] = cos_t;
}

double ggx_isotropic_pdf(const double *m, const double *params)
{
    if (m[2] <= 0.0) return 0.0;
    return ggx_D(m[2], params[0]) * m[2];
}
