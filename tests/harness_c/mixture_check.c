/* Mixture mode of the C harness on the generated one-sample MIS sampler and two mutants. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "isval_check_mixture.h"
#include "mis_cosine_uniform.h"
#include "mis_cosine_uniform__cosine.h"
#include "mis_cosine_uniform__uniform.h"

static double w_cos(const double *v, const double *p) { (void)v; (void)p; return 0.3; }
static double w_uni(const double *v, const double *p) { (void)v; (void)p; return 0.7; }

/* MUTANT: the cosine branch reuses u[0] without (u - c)/w */
static void raw_sample(const double *u, const double *p, double *x)
{
    double v[2];
    v[0] = u[0];
    v[1] = u[1];
    if (u[0] < 0.3)
        mis_cosine_uniform__cosine_sample(v, p, x);
    else
        mis_cosine_uniform_sample(u, p, x);
}

/* support of the spec: S^2 where z > 0 (domains.margin: min(-| |x| - 1 |, z/(1 + |z|))) */
static double upper_hemisphere(const double *x, const double *p)
{
    return fmin(isval_margin_unit_sphere(x, p), x[2] / (1.0 + fabs(x[2])));
}

/* MUTANT: NaN at the cube's edge u1 = 0 (the cosine branch's t = 0) */
static void nan_at_zero_sample(const double *u, const double *p, double *x)
{
    mis_cosine_uniform_sample(u, p, x);
    if (u[0] == 0.0) x[2] = NAN;
}

/* edges of every branch result: "probes failing warnings skipped" */
static void report_edges(const char *what, const isval_result *r, int nb)
{
    int b;
    printf("%s", what);
    for (b = 0; b < nb; ++b)
        printf(" | %ld %ld %ld %ld", r[b].edge_probes, r[b].edge_failing, r[b].edge_counts[ISVAL_EDGE_WARNING],
               r[b].edge_skipped);
    printf("\n");
}

/* MUTANT: the cosine lobe's pdf alone */
static double lone_pdf(const double *x, const double *p) { (void)p; return x[2] > 0.0 ? x[2] / ISVAL_PI : 0.0; }

static void report(const char *what, int verdict, const isval_result *r, int nb)
{
    int b;
    printf("%s %s", what, isval_verdict_name(verdict));
    for (b = 0; b < nb; ++b) printf(" | %s: %s", r[b].name, isval_verdict_name(r[b].verdict));
    printf("\n");
}

int main(void)
{
    isval_mixture mx;
    isval_config c;
    isval_result r[2];
    int lone, v;
    long bad;
    memset(&mx, 0, sizeof mx);
    mx.selector = 0;
    mx.remap = 1;
    mx.n_branches = 2;
    mx.branches[0].label = "cosine";
    mx.branches[0].weight = w_cos;
    mx.branches[0].q = mis_cosine_uniform__cosine_pdf;
    mx.branches[1].label = "uniform";
    mx.branches[1].weight = w_uni;
    mx.branches[1].q = mis_cosine_uniform__uniform_pdf;

    isval_config_init(&c, 2, 3);
    c.name = "mis";
    c.sample = mis_cosine_uniform_sample;
    c.pdf = mis_cosine_uniform_pdf;
    c.sample_f = mis_cosine_uniform_sample_f;
    c.pdf_f = mis_cosine_uniform_pdf_f;
    c.reference = mis_cosine_uniform_sample;
    c.support = upper_hemisphere;
    v = isval_check_mixture(&c, &mx, r);
    report("correct", v, r, 2);
    report_edges("correct-edges", r, 2);
    printf("correct-model %s\n", r[0].precision == ISVAL_DOUBLE && r[0].edge_probe_high == 1.0 - 0x1p-53 ? "ok" : "bad");
    v = isval_check_edges(&c, &r[0]);
    printf("correct-whole-edges %s %ld %ld\n", isval_verdict_name(v), r[0].edge_probes, r[0].edge_failing);
    bad = isval_check_mixture_pdf(&c, &mx, 4096, 1e-9, &lone);
    printf("correct-pdf %ld %d\n", bad, lone);
    c.precision = ISVAL_FLOAT;
    v = isval_check_mixture(&c, &mx, r);
    report("correct-float", v, r, 2);
    report_edges("correct-float-edges", r, 2);
    printf("correct-float-model %s\n", r[0].edge_probe_high == 1.0 - 0x1p-24 && r[0].h == 0x1p-6 ? "ok" : "bad");
    v = isval_check_edges(&c, &r[0]);
    printf("correct-float-whole-edges %s %ld %ld\n", isval_verdict_name(v), r[0].edge_probes, r[0].edge_failing);
    bad = isval_check_mixture_pdf(&c, &mx, 4096, 1e-4, &lone);
    printf("correct-float-pdf %ld %d\n", bad, lone);
    c.precision = ISVAL_DOUBLE;

    c.sample = nan_at_zero_sample;
    v = isval_check_mixture(&c, &mx, r);
    report("nan-at-zero", v, r, 2);
    printf("nan-at-zero-message %s\n", r[0].message);
    v = isval_check_edges(&c, &r[0]);
    printf("nan-at-zero-whole %s\n", r[0].message);

    c.sample = raw_sample;
    v = isval_check_mixture(&c, &mx, r);
    report("raw", v, r, 2);
    c.sample = mis_cosine_uniform_sample;
    c.pdf = lone_pdf;
    bad = isval_check_mixture_pdf(&c, &mx, 4096, 1e-9, &lone);
    printf("lone-pdf %ld %d\n", bad, lone);
    return 0;
}
