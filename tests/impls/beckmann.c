/* Beckmann microfacet normal sampling, pdf D(m) cos(theta_m). */
#include <math.h>

#define PI 3.14159265358979323846

void beckmann_sample(const double *u, const double *params, double *m)
{
    const double a2 = params[0] * params[0];
    const double tan2 = -a2 * log1p(-u[0]);
    const double cos_t = 1.0 / sqrt(1.0 + tan2);
    const double sin_t = sqrt(tan2 / (1.0 + tan2));
    const double phi = 2.0 * PI * u[1];
    m[0] = sin_t * cos(phi);
    m[1] = sin_t * sin(phi);
    m[2] = cos_t;
}

double beckmann_pdf(const double *m, const double *params)
{
    const double c = m[2];
    if (c <= 0.0) return 0.0;
    const double a2 = params[0] * params[0], c2 = c * c;
    const double tan2 = (1.0 - c2) / c2;
    return exp(-tan2 / a2) / (PI * a2 * c2 * c);
}
