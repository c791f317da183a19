/* Uniform sampling of the triangle (0,0,0), (1,0,0), (0,1,h) in space
 * (square-root barycentric warp, pbrt-v3 UniformSampleTriangle); pdf per unit area. */
#include <math.h>

void uniform_triangle_3d_sample(const double *u, const double *params, double *p)
{
    const double h = params[0];
    const double su = sqrt(u[0]);
    const double b1 = u[1] * su, b2 = su * (1.0 - u[1]);
    p[0] = b1;              /* b0*v0 + b1*v1 + b2*v2 */
    p[1] = b2;
    p[2] = h * b2;
}

double uniform_triangle_3d_pdf(const double *p, const double *params)
{
    const double h = params[0];
    /* e1 = (1,0,0), e2 = (0,1,h): |e1 x e2| = sqrt(1 + h^2), area = |e1 x e2| / 2 */
    const double g22 = 1.0 + h * h;
    const double b1 = p[0], b2 = (p[1] + h * p[2]) / g22;
    const double off = p[2] - h * p[1];            /* normal (0, -h, 1), unnormalised */
    if (b1 < 0.0 || b2 < 0.0 || b1 + b2 > 1.0 || fabs(off) > 1e-9 * sqrt(g22)) return 0.0;
    return 2.0 / sqrt(g22);
}
