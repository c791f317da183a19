/* Polar uniform disk, float32 ABI (GPU-style): r = sqrtf(u1), phi = 2 pi u2. */
#include <math.h>

#define TWO_PI_F 6.28318531f
#define INV_PI_F 0.318309886f

void uniform_disk_polar_sample(const float *u, const float *params, float *p)
{
    (void)params;
    const float r = sqrtf(u[0]);
    const float phi = TWO_PI_F * u[1];
    p[0] = r * cosf(phi);
    p[1] = r * sinf(phi);
}

float uniform_disk_polar_pdf(const float *p, const float *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0f ? INV_PI_F : 0.0f;
}
