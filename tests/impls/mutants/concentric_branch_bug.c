/* MUTANT (bug in one branch): the |b| >= |a| wedge uses pi/2 instead of pi/4 for the
 * angle slope, so the map is stretched there (and folds). */
#include <math.h>

#define PI_OVER_2 1.57079632679489661923
#define PI_OVER_4 0.78539816339744830962
#define INV_PI 0.31830988618379067154

void concentric_disk_sample(const double *u, const double *params, double *p)
{
    (void)params;
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    if (a == 0.0 && b == 0.0) { p[0] = p[1] = 0.0; return; }
    double r, theta;
    if (fabs(a) > fabs(b)) {
        r = a;
        theta = PI_OVER_4 * (b / a);
    } else {
        r = b;
        theta = PI_OVER_2 - PI_OVER_2 * (a / b);   /* BUG: should be PI_OVER_4 */
    }
    p[0] = r * cos(theta);
    p[1] = r * sin(theta);
}

double concentric_disk_pdf(const double *p, const double *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0 ? INV_PI : 0.0;
}
