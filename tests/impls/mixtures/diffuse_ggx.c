/* Diffuse (1/4) + GGX normal (3/4) lobe selection; the selecting input is consumed. double. */
#include <math.h>

#define PI 3.14159265358979323846

void diffuse_ggx_sample(const double *u, const double *params, double *w)
{
    const double a = params[0];
    const double phi = 2.0 * PI * u[2];
    double st, ct;
    if (u[0] < 0.25) {
        st = sqrt(u[1]);
        ct = sqrt(1.0 - u[1]);
    } else {
        const double q = 1.0 + (a * a - 1.0) * u[1];
        ct = sqrt((1.0 - u[1]) / q);
        st = a * sqrt(u[1] / q);
    }
    w[0] = st * cos(phi);
    w[1] = st * sin(phi);
    w[2] = ct;
}

double diffuse_ggx_pdf(const double *w, const double *params)
{
    const double a2 = params[0] * params[0], z = w[2];
    if (!(z > 0.0))
        return 0.0;
    const double d = (a2 - 1.0) * z * z + 1.0;
    return 0.25 * z / PI + 0.75 * a2 * z / (PI * d * d);
}
