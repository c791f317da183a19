/* Polar uniform disk, sin(phi) rebuilt from cos(phi) with a per-quadrant sign; the
 * fourth quadrant's sign is wrong, mirroring it onto the first (2-to-1 there). */
#include <math.h>

#define TWO_PI 6.28318530717958647692
#define PI 3.14159265358979323846
#define INV_PI 0.31830988618379067154

void uniform_disk_polar_sample(const double *u, const double *params, double *p)
{
    (void)params;
    const double r = sqrt(u[0]);
    const double phi = TWO_PI * u[1];
    const double c = cos(phi);
    double s = sqrt(fmax(0.0, 1.0 - c * c));
    if (phi >= PI && phi < 1.5 * PI) s = -s;   /* BUG: phi >= 1.5*PI needs -s too */
    p[0] = r * c;
    p[1] = r * s;
}

double uniform_disk_polar_pdf(const double *p, const double *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0 ? INV_PI : 0.0;
}
