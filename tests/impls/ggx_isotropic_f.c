/* GGX sampling in float32 via tan^2(theta), sin from cos: sin_t = sqrt(1 - cos_t^2)
 * loses precision near the pole (realistic round-off). */
#include <math.h>

#define PI_F 3.14159265f

void ggx_isotropic_sample(const float *u, const float *params, float *m)
{
    const float alpha = params[0];
    const float tan2 = alpha * alpha * u[0] / (1.0f - u[0]);
    const float cos_t = 1.0f / sqrtf(1.0f + tan2);
    const float sin_t = sqrtf(fmaxf(0.0f, 1.0f - cos_t * cos_t));
    const float phi = 2.0f * PI_F * u[1];
    m[0] = sin_t * cosf(phi);
    m[1] = sin_t * sinf(phi);
    m[2] = cos_t;
}

float ggx_isotropic_pdf(const float *m, const float *params)
{
    const float cos_t = m[2];
    if (cos_t <= 0.0f) return 0.0f;
    const float a2 = params[0] * params[0];
    const float d = (a2 - 1.0f) * cos_t * cos_t + 1.0f;
    return a2 * cos_t / (PI_F * d * d);
}
