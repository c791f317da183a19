/* MUTANT (infinite loop): "rejection sampling" of the disk from a single sample; the
 * retry reuses the same candidate, so points outside the disk spin forever. */
#include <math.h>

#define INV_PI 0.31830988618379067154

void uniform_disk_polar_sample(const double *u, const double *params, double *p)
{
    (void)params;
    volatile double x, y;
    do {
        x = 2.0 * u[0] - 1.0;
        y = 2.0 * u[1] - 1.0;
    } while (x * x + y * y >= 1.0);   /* BUG: never advances */
    p[0] = x; p[1] = y;
}

double uniform_disk_polar_pdf(const double *p, const double *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0 ? INV_PI : 0.0;
}
