/* MUTANT (wrong measure): returns the density of the disk point per unit *area*
 * (1/pi) instead of converting to solid angle (cos(theta)/pi). */
#include <math.h>

#define PI 3.14159265358979323846
#define INV_PI 0.31830988618379067154

void cosine_hemisphere_sample(const double *u, const double *params, double *w)
{
    (void)params;
    const double r = sqrt(u[0]), phi = 2.0 * PI * u[1];
    w[0] = r * cos(phi); w[1] = r * sin(phi); w[2] = sqrt(fmax(0.0, 1.0 - u[0]));
}

double cosine_hemisphere_pdf(const double *w, const double *params)
{
    (void)params;
    return w[2] > 0.0 ? INV_PI : 0.0;   /* BUG: per unit disk area, not per steradian */
}
