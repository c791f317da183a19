/* MUTANT (NaN at a boundary): uses log(u) instead of log(1 - u) -- a valid variant in
 * distribution, but u = 0 (the first sample of an unscrambled sequence) gives
 * tan2 = inf and sin_t = sqrt(inf/inf) = NaN. */
#include <math.h>

#define PI 3.14159265358979323846

void beckmann_sample(const double *u, const double *params, double *m)
{
    const double a2 = params[0] * params[0];
    const double tan2 = -a2 * log(u[0]);          /* BUG at u[0] == 0 */
    const double cos_t = 1.0 / sqrt(1.0 + tan2);
    const double sin_t = sqrt(tan2 / (1.0 + tan2));
    const double phi = 2.0 * PI * u[1];
    m[0] = sin_t * cos(phi); m[1] = sin_t * sin(phi); m[2] = cos_t;
}

double beckmann_pdf(const double *m, const double *params)
{
    const double c = m[2];
    if (c <= 0.0) return 0.0;
    const double a2 = params[0] * params[0], c2 = c * c;
    return exp(-(1.0 - c2) / (c2 * a2)) / (PI * a2 * c2 * c);
}
