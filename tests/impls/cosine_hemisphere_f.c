/* Cosine-weighted hemisphere, float32 (GPU-style): z from the disk point, clamped. */
#include <math.h>

#define PI_F 3.14159265f
#define INV_PI_F 0.318309886f

void cosine_hemisphere_sample(const float *u, const float *params, float *w)
{
    (void)params;
    const float r = sqrtf(u[0]);
    const float phi = 2.0f * PI_F * u[1];
    const float x = r * cosf(phi), y = r * sinf(phi);
    w[0] = x;
    w[1] = y;
    w[2] = sqrtf(fmaxf(0.0f, 1.0f - x * x - y * y));
}

float cosine_hemisphere_pdf(const float *w, const float *params)
{
    (void)params;
    return w[2] > 0.0f ? w[2] * INV_PI_F : 0.0f;
}
