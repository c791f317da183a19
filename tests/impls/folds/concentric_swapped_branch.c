/* Concentric square-to-disk map with a copy-paste bug (fold): the |a| <= |b| branch
 * reuses the first branch's angle with a and b exchanged but keeps no pi/2 offset,
 * so the top/bottom wedges land on the right/left wedges (2-to-1 onto |x| > |y|). */
#include <math.h>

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
        theta = PI_OVER_4 * (a / b);   /* BUG: should be PI_OVER_2 - PI_OVER_4 * (a / b) */
    }
    p[0] = r * cos(theta);
    p[1] = r * sin(theta);
}

double concentric_disk_pdf(const double *p, const double *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0 ? INV_PI : 0.0;
}
