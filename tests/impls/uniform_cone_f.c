/* Uniform cone sampling in float32: sin from cos near the pole. */
#include <math.h>

#define PI_F 3.14159265f

void uniform_cone_sample(const float *u, const float *params, float *w)
{
    const float cos_max = params[0];
    const float cos_t = (1.0f - u[0]) + u[0] * cos_max;
    const float sin_t = sqrtf(fmaxf(0.0f, 1.0f - cos_t * cos_t));
    const float phi = 2.0f * PI_F * u[1];
    w[0] = sin_t * cosf(phi);
    w[1] = sin_t * sinf(phi);
    w[2] = cos_t;
}

float uniform_cone_pdf(const float *w, const float *params)
{
    const float cos_max = params[0];
    if (w[2] < cos_max) return 0.0f;
    return 1.0f / (2.0f * PI_F * (1.0f - cos_max));
}
