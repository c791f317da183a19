/* Uniform sphere (hat-box) with z = |1 - 2 u1|: upper hemisphere twice, lower never. */
#include <math.h>

#define TWO_PI 6.28318530717958647692
#define INV_4PI 0.07957747154594766788

void uniform_sphere_sample(const double *u, const double *params, double *p)
{
    (void)params;
    const double z = fabs(1.0 - 2.0 * u[0]);   /* BUG: should be 1 - 2 u1 */
    const double r = sqrt(fmax(0.0, 1.0 - z * z));
    const double phi = TWO_PI * u[1];
    p[0] = r * cos(phi);
    p[1] = r * sin(phi);
    p[2] = z;
}

double uniform_sphere_pdf(const double *p, const double *params)
{
    (void)p; (void)params;
    return INV_4PI;
}
