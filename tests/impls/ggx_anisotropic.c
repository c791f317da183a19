/* Anisotropic GGX normal sampling by slope stretching; pdf D(m) cos(theta_m). */
#include <math.h>

#define PI 3.14159265358979323846

void ggx_anisotropic_sample(const double *u, const double *params, double *m)
{
    const double ax = params[0], ay = params[1];
    const double phi = 2.0 * PI * u[1];
    const double s = sqrt(u[0]);
    double h[3] = {ax * s * cos(phi), ay * s * sin(phi), sqrt(1.0 - u[0])};
    const double len = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    m[0] = h[0] / len; m[1] = h[1] / len; m[2] = h[2] / len;
}

static inline double ggx_aniso_D(const double *m, double ax, double ay)
{
    const double t = m[0] * m[0] / (ax * ax) + m[1] * m[1] / (ay * ay) + m[2] * m[2];
    return 1.0 / (PI * ax * ay * t * t);
}

double ggx_anisotropic_pdf(const double *m, const double *params)
{
    if (m[2] <= 0.0) return 0.0;
    return ggx_aniso_D(m, params[0], params[1]) * m[2];
}
