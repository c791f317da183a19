/* Concentric disk map in float32. */
#include <math.h>

#define PI_OVER_2_F 1.57079633f
#define PI_OVER_4_F 0.785398163f
#define INV_PI_F 0.318309886f

void concentric_disk_sample(const float *u, const float *params, float *p)
{
    (void)params;
    const float a = 2.0f * u[0] - 1.0f, b = 2.0f * u[1] - 1.0f;
    if (a == 0.0f && b == 0.0f) { p[0] = p[1] = 0.0f; return; }
    float r, theta;
    if (fabsf(a) > fabsf(b)) { r = a; theta = PI_OVER_4_F * (b / a); }
    else { r = b; theta = PI_OVER_2_F - PI_OVER_4_F * (a / b); }
    p[0] = r * cosf(theta);
    p[1] = r * sinf(theta);
}

float concentric_disk_pdf(const float *p, const float *params)
{
    (void)params;
    return p[0] * p[0] + p[1] * p[1] < 1.0f ? INV_PI_F : 0.0f;
}
