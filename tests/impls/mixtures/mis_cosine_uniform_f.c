/* One-sample MIS of cosine and uniform hemisphere sampling, float32 (GPU-style). */
#include <math.h>

#define PI_F 3.14159265f

void mis_cosine_uniform_sample(const float *u, const float *params, float *w)
{
    (void)params;
    const float phi = 2.0f * PI_F * u[1];
    if (u[0] < 0.3f) {
        const float t = u[0] / 0.3f;
        const float r = sqrtf(t);
        w[0] = r * cosf(phi);
        w[1] = r * sinf(phi);
        w[2] = sqrtf(fmaxf(0.0f, 1.0f - t));
    } else {
        const float t = (u[0] - 0.3f) / 0.7f;
        const float r = sqrtf(fmaxf(0.0f, t * (2.0f - t)));
        w[0] = r * cosf(phi);
        w[1] = r * sinf(phi);
        w[2] = 1.0f - t;
    }
}

float mis_cosine_uniform_pdf(const float *w, const float *params)
{
    (void)params;
    return w[2] > 0.0f ? 0.3f * w[2] / PI_F + 0.7f / (2.0f * PI_F) : 0.0f;
}
