/* Uniform sphere direction converted to (theta, phi) with atan(y/x) for atan2(y, x):
 * directions with x < 0 get the antipodal azimuth, phi in (pi/2, 3pi/2) is never hit. */
#include <math.h>

#define TWO_PI 6.28318530717958647692
#define INV_4PI 0.07957747154594766788

void uniform_sphere_angles_sample(const double *u, const double *params, double *p)
{
    (void)params;
    const double z = 1.0 - 2.0 * u[0];
    const double r = sqrt(fmax(0.0, 1.0 - z * z));
    const double x = r * cos(TWO_PI * u[1]), y = r * sin(TWO_PI * u[1]);
    double phi = atan(y / x);                   /* BUG: should be atan2(y, x) */
    if (phi < 0.0) phi += TWO_PI;
    p[0] = acos(z);
    p[1] = phi;
}

double uniform_sphere_angles_pdf(const double *p, const double *params)
{
    (void)p; (void)params;
    return INV_4PI;
}
