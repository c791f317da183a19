/* Cosine-weighted hemisphere sampling (Malley's method with the polar disk map),
 * renderer style: local shading frame, z = normal. */
#include <math.h>

#define PI 3.14159265358979323846
#define INV_PI 0.31830988618379067154

void cosine_hemisphere_sample(const double *u, const double *params, double *w)
{
    (void)params;
    const double r = sqrt(u[0]);
    const double phi = 2.0 * PI * u[1];
    w[0] = r * cos(phi);
    w[1] = r * sin(phi);
    w[2] = sqrt(fmax(0.0, 1.0 - u[0]));
}

double cosine_hemisphere_pdf(const double *w, const double *params)
{
    (void)params;
    return w[2] > 0.0 ? w[2] * INV_PI : 0.0;
}

/* Inverse: u1 = x^2 + y^2, u2 = atan2(y, x)/(2 pi) mod 1. */
void cosine_hemisphere_inverse(const double *w, const double *params, double *u)
{
    (void)params;
    u[0] = w[0] * w[0] + w[1] * w[1];
    double phi = atan2(w[1], w[0]);
    if (phi < 0.0) phi += 2.0 * PI;
    u[1] = phi / (2.0 * PI);
}

/* MUTANT inverse (kept here so it can be selected with --inverse): atan instead of
 * atan2, wrong in the half plane x < 0. */
void cosine_hemisphere_inverse_atan(const double *w, const double *params, double *u)
{
    (void)params;
    u[0] = w[0] * w[0] + w[1] * w[1];
    double phi = atan(w[1] / w[0]);
    if (phi < 0.0) phi += 2.0 * PI;
    u[1] = phi / (2.0 * PI);
}
