/* MUTANT (crash): a lookup table for the near-rim branch that was never initialised. */
#include <math.h>
#include <stddef.h>

#define PI 3.14159265358979323846

static const double *rim_lut = NULL;   /* BUG: never set */

void uniform_cone_sample(const double *u, const double *params, double *w)
{
    const double cos_max = params[0];
    double cos_t;
    if (u[0] > 0.99)
        cos_t = cos_max + rim_lut[(int)((1.0 - u[0]) * 1000.0)];   /* segfault */
    else
        cos_t = (1.0 - u[0]) + u[0] * cos_max;
    const double sin_t = sqrt(fmax(0.0, 1.0 - cos_t * cos_t));
    const double phi = 2.0 * PI * u[1];
    w[0] = sin_t * cos(phi); w[1] = sin_t * sin(phi); w[2] = cos_t;
}

double uniform_cone_pdf(const double *w, const double *params)
{
    if (w[2] < params[0]) return 0.0;
    return 1.0 / (2.0 * PI * (1.0 - params[0]));
}
