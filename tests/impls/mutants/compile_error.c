/* Not a mutant: does not compile (missing semicolon). */
#include <math.h>
void cosine_hemisphere_sample(const double *u, const double *params, double *w)
{
    w[0] = u[0]
    w[1] = u[1];
    w[2] = 0.0;
}
double cosine_hemisphere_pdf(const double *w, const double *params) { return w[2]; }
