/* MUTANT of tests/impls/mixtures/mis_cosine_uniform.c. One-sample MIS of cosine and uniform hemisphere sampling (c_1 = 3/10, c_2 = 7/10), double. */
#include <math.h>

#define PI 3.14159265358979323846

void mis_cosine_uniform_sample(const double *u, const double *params, double *w)
{
    (void)params;
    const double phi = 2.0 * PI * u[1];
    if (u[0] < 0.3) {                    /* cosine technique, selector rescaled */
        const double t = u[0];   /* MUTANT: selector reused without (u - c)/w */
        const double r = sqrt(t);
        w[0] = r * cos(phi);
        w[1] = r * sin(phi);
        w[2] = sqrt(1.0 - t);
    } else {                             /* uniform technique */
        const double t = (u[0] - 0.3) / 0.7;
        const double r = sqrt(t * (2.0 - t));
        w[0] = r * cos(phi);
        w[1] = r * sin(phi);
        w[2] = 1.0 - t;
    }
}

double mis_cosine_uniform_pdf(const double *w, const double *params)
{
    (void)params;
    return w[2] > 0.0 ? 0.3 * w[2] / PI + 0.7 / (2.0 * PI) : 0.0;
}
