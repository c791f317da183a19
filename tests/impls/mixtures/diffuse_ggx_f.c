/* Diffuse (1/4) + GGX normal (3/4) lobe selection, float32. */
#include <math.h>

#define PI_F 3.14159265f

void diffuse_ggx_sample(const float *u, const float *params, float *w)
{
    const float a = params[0];
    const float phi = 2.0f * PI_F * u[2];
    float st, ct;
    if (u[0] < 0.25f) {
        st = sqrtf(u[1]);
        ct = sqrtf(fmaxf(0.0f, 1.0f - u[1]));
    } else {
        const float q = 1.0f + (a * a - 1.0f) * u[1];
        ct = sqrtf(fmaxf(0.0f, (1.0f - u[1]) / q));
        st = a * sqrtf(u[1] / q);
    }
    w[0] = st * cosf(phi);
    w[1] = st * sinf(phi);
    w[2] = ct;
}

float diffuse_ggx_pdf(const float *w, const float *params)
{
    const float a2 = params[0] * params[0], z = w[2];
    if (!(z > 0.0f))
        return 0.0f;
    const float d = (a2 - 1.0f) * z * z + 1.0f;
    return 0.25f * z / PI_F + 0.75f * a2 * z / (PI_F * d * d);
}
