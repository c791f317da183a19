/* Overhead of isval_check(): time to check N points / time of N plain sample+pdf calls.
 * Prints one JSON object per sampler.  Usage: bench_harness [N] [repeats] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "isval_check.h"
#include "test_samplers.h"


/* GGX (Trowbridge-Reitz) normal sampling, pdf D(m) cos(theta_m) per steradian; p[0] = alpha */
static void ggx(const double *u, const double *p, double *x)
{
    const double a2 = p[0] * p[0], q = 1.0 + (a2 - 1.0) * u[0];
    const double cos_t = sqrt((1.0 - u[0]) / q), sin_t = p[0] * sqrt(u[0] / q), phi = 2.0 * PI * u[1];
    x[0] = sin_t * cos(phi);
    x[1] = sin_t * sin(phi);
    x[2] = cos_t;
}
static double ggx_pdf(const double *x, const double *p)
{
    const double a2 = p[0] * p[0], d = (a2 - 1.0) * x[2] * x[2] + 1.0;
    return x[2] > 0.0 ? a2 / (PI * d * d) * x[2] : 0.0;
}
static void ggx_f(const float *u, const float *p, float *x)
{
    const float a2 = p[0] * p[0], q = 1.0f + (a2 - 1.0f) * u[0];
    const float cos_t = sqrtf((1.0f - u[0]) / q), sin_t = p[0] * sqrtf(u[0] / q), phi = 6.28318531f * u[1];
    x[0] = sin_t * cosf(phi);
    x[1] = sin_t * sinf(phi);
    x[2] = cos_t;
}
static float ggx_pdf_f(const float *x, const float *p)
{
    const float a2 = p[0] * p[0], d = (a2 - 1.0f) * x[2] * x[2] + 1.0f;
    return x[2] > 0.0f ? a2 / (3.14159265f * d * d) * x[2] : 0.0f;
}

static double seconds(void) { return (double)clock() / CLOCKS_PER_SEC; }

/* N plain calls through the same function pointers, on the same kind of points (and the
 * parameter, if any, swept over its range). */
static double plain(const isval_config *c, long N, double *sink)
{
    isval_sample_fn volatile s = c->sample;
    isval_pdf_fn volatile q = c->pdf;
    isval_sample_f_fn volatile sf = c->sample_f;
    isval_pdf_f_fn volatile qf = c->pdf_f;
    double t0 = seconds(), acc = 0.0;
    long i;
    for (i = 0; i < N; ++i) {
        const double u[2] = {((double)(i % 4093) + 0.5) / 4093.0, ((double)(i % 4091) + 0.5) / 4091.0};
        double p[1] = {0.0};
        if (c->n_params > 0)
            p[0] = c->param_lo[0] + (c->param_hi[0] - c->param_lo[0]) * ((double)(i % 4099) + 0.5) / 4099.0;
        if (c->precision == ISVAL_FLOAT) {
            float uf[2], x[3], pf[1];
            uf[0] = (float)u[0];
            uf[1] = (float)u[1];
            pf[0] = (float)p[0];
            sf(uf, pf, x);
            acc += (double)qf(x, pf) + (double)x[0];
        } else {
            double x[3];
            s(u, p, x);
            acc += q(x, p) + x[0];
        }
    }
    *sink += acc;
    return seconds() - t0;
}

static void bench(const char *name, isval_config *c, long N, int reps)
{
    isval_result r;
    double best_check = HUGE_VAL, best_plain = HUGE_VAL, sink = 0.0;
    int k;
    c->points = N;
    for (k = 0; k < reps; ++k) {
        double t0 = seconds(), tp;
        isval_check(c, &r);
        t0 = seconds() - t0;
        if (t0 < best_check) best_check = t0;
        tp = plain(c, N, &sink);
        if (tp < best_plain) best_plain = tp;
    }
    printf("{\"sampler\": \"%s\", \"precision\": \"%s\", \"n\": %d, \"m\": %d, \"points\": %ld, "
           "\"repeats\": %d, \"check_seconds\": %.6g, \"plain_seconds\": %.6g, \"ratio\": %.4g, "
           "\"verdict\": \"%s\", \"refined\": %ld, \"cheap_pass\": %ld, \"sink\": %.3g}\n",
           name, c->precision == ISVAL_FLOAT ? "float32" : "float64", c->n, c->m, N, reps,
           best_check, best_plain, best_check / best_plain, isval_verdict_name(r.verdict), r.refined,
           r.cheap_pass, sink);
}

int main(int argc, char **argv)
{
    const long N = argc > 1 ? atol(argv[1]) : 1L << 18;
    const int reps = argc > 2 ? atoi(argv[2]) : 5;
    isval_config c;
    isval_config_init(&c, 2, 3);
    c.sample = cos_hemi;
    c.pdf = cos_hemi_pdf;
    c.sample_f = cos_hemi_f;
    c.pdf_f = cos_hemi_pdf_f;
    bench("cosine_hemisphere", &c, N, reps);
    c.precision = ISVAL_FLOAT;
    bench("cosine_hemisphere", &c, N, reps);
    isval_config_init(&c, 2, 2);
    c.sample = concentric;
    c.pdf = disk_pdf;
    bench("concentric_disk", &c, N, reps);
    {
        static const double lo[1] = {0.05}, hi[1] = {1.0};
        isval_config_init(&c, 2, 3);
        c.n_params = 1;
        c.param_lo = lo;
        c.param_hi = hi;
        c.sample = ggx;
        c.pdf = ggx_pdf;
        c.sample_f = ggx_f;
        c.pdf_f = ggx_pdf_f;
        bench("ggx_isotropic", &c, N, reps);
        c.precision = ISVAL_FLOAT;
        bench("ggx_isotropic", &c, N, reps);
    }
    return 0;
}
