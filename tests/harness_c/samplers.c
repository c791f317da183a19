/* Test driver for tests/test_harness.py: runs isval_check() on correct and broken
 * hand-written samplers and prints one JSON object per check (isval_print_json).
 * Usage: samplers [points] [report]   ("report": isval_print_report instead). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "isval_check.h"
#include "test_samplers.h"


/* ---- correct samplers ---- */

static void concentric_f(const float *u, const float *p, float *x)
{
    const float a = 2.0f * u[0] - 1.0f, b = 2.0f * u[1] - 1.0f;
    float r, phi;
    (void)p;
    if (fabsf(a) > fabsf(b)) { r = a; phi = PI_F / 4.0f * (b / a); }
    else { r = b; phi = PI_F / 2.0f - PI_F / 4.0f * (a / b); }
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
}
static float disk_pdf_f(const float *x, const float *p) { (void)p; return x[0] * x[0] + x[1] * x[1] <= 1.0f ? 1.0f / PI_F : 0.0f; }

/* cosine hemisphere through the concentric disk, float: kinks + rim round-off */
static void conc_hemi_f(const float *u, const float *p, float *x)
{
    float d[2];
    concentric_f(u, p, d);
    x[0] = d[0];
    x[1] = d[1];
    x[2] = sqrtf(fmaxf(0.0f, 1.0f - d[0] * d[0] - d[1] * d[1]));
}

/* uniform sphere in float: r = sqrt(1 - z^2) loses digits near the poles */

/* sphere in angles with the explicit measure density sin(theta) */
static void angles(const double *u, const double *p, double *x) { (void)p; x[0] = acos(1.0 - 2.0 * u[0]); x[1] = 2.0 * PI * u[1]; }
static double angles_pdf(const double *x, const double *p) { (void)x; (void)p; return 1.0 / (4.0 * PI); }
static void angles_f(const float *u, const float *p, float *x) { (void)p; x[0] = acosf(1.0f - 2.0f * u[0]); x[1] = 2.0f * PI_F * u[1]; }
static float angles_pdf_f(const float *x, const float *p) { (void)x; (void)p; return 1.0f / (4.0f * PI_F); }
static double sin_theta(const double *x, const double *p) { (void)p; return sin(x[0]); }

/* x = u^2 with input density 2u: uniform */
static void square(const double *u, const double *p, double *x) { (void)p; x[0] = u[0] * u[0]; }
static double one_pdf(const double *x, const double *p) { (void)x; (void)p; return 1.0; }
static double lin_pin(const double *u, const double *p) { (void)p; return 2.0 * u[0]; }
/* x = 1 - u with an input density 0 on half the cube, p_in = 8 max(0, u - 1/2): pdf 4 max(0, 1 - 2x) */
static void reflect(const double *u, const double *p, double *x) { (void)p; x[0] = 1.0 - u[0]; }
static double ramp_pin(const double *u, const double *p) { (void)p; return 8.0 * fmax(0.0, u[0] - 0.5); }
static double ramp_pdf(const double *x, const double *p) { (void)p; return 4.0 * fmax(0.0, 1.0 - 2.0 * x[0]); }
/* bug: mass 1 on x > 1/2, where the input has none */
static double ramp_pdf_mass(const double *x, const double *p) { return ramp_pdf(x, p) + (x[0] > 0.5 ? 1.0 : 0.0); }

/* uniform cone, param cos_max in [0.1, 0.9] */
static void cone(const double *u, const double *p, double *x)
{
    const double z = 1.0 - u[0] * (1.0 - p[0]), r = sqrt(fmax(0.0, 1.0 - z * z)), phi = 2.0 * PI * u[1];
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
    x[2] = z;
}
static double cone_pdf(const double *x, const double *p) { (void)x; return 1.0 / (2.0 * PI * (1.0 - p[0])); }
static void cone_f(const float *u, const float *p, float *x)
{
    const float z = 1.0f - u[0] * (1.0f - p[0]), r = sqrtf(fmaxf(0.0f, 1.0f - z * z)), phi = 2.0f * PI_F * u[1];
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
    x[2] = z;
}
static float cone_pdf_f(const float *x, const float *p) { (void)x; return 1.0f / (2.0f * PI_F * (1.0f - p[0])); }

/* Box-Muller with log(1 - u1): finite at u1 = 0, which float RNGs do return */
static void box_muller(const double *u, const double *p, double *x)
{
    const double r = sqrt(-2.0 * log(1.0 - u[0])), phi = 2.0 * PI * u[1];
    (void)p;
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}
static double gauss_pdf(const double *x, const double *p) { (void)p; return exp(-(x[0] * x[0] + x[1] * x[1]) / 2.0) / (2.0 * PI); }
static void box_muller_f(const float *u, const float *p, float *x)
{
    /* finite at the float edge 1 - 2^-24 (1 - u = 2^-24); it would not be at 1.0 */
    const float r = sqrtf(-2.0f * logf(1.0f - u[0])), phi = 2.0f * PI_F * u[1];
    (void)p;
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
}
static float gauss_pdf_f(const float *x, const float *p) { (void)p; return expf(-(x[0] * x[0] + x[1] * x[1]) / 2.0f) / (2.0f * PI_F); }
/* the textbook log(u1): Inf/NaN at u1 = 0 (a bug in a renderer; the generated reference of
 * the Box-Muller spec is singular there too, so with c.reference = it those probes are skipped) */
static void box_muller_log_u(const double *u, const double *p, double *x)
{
    const double r = sqrt(-2.0 * log(u[0])), phi = 2.0 * PI * u[1];
    (void)p;
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}

/* uniform sphere in double; the edge variants move the sample off S^2 at the corner u1 = 0
 * only, by a rounding amount (a warning) or by a lot (a failure) */
static void sphere(const double *u, const double *p, double *x)
{
    const double z = 1.0 - 2.0 * u[0], r = sqrt(fmax(0.0, 1.0 - z * z)), phi = 2.0 * PI * u[1];
    (void)p;
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
    x[2] = z;
}
static double sphere_pdf(const double *x, const double *p) { (void)x; (void)p; return 1.0 / (4.0 * PI); }
static void sphere_scaled_at_edge(const double *u, double *x, double scale)
{
    int j;
    sphere(u, NULL, x);
    if (u[0] == 0.0)
        for (j = 0; j < 3; ++j) x[j] *= scale;
}
static void sphere_edge_roundoff(const double *u, const double *p, double *x) { (void)p; sphere_scaled_at_edge(u, x, 1.0 + 1e-10); }
static void sphere_edge_off(const double *u, const double *p, double *x) { (void)p; sphere_scaled_at_edge(u, x, 1.0 + 1e-3); }
static void sphere_f_scaled_at_edge(const float *u, float *x, float scale)
{
    int j;
    sphere_f(u, NULL, x);
    if (u[0] == 0.0f)
        for (j = 0; j < 3; ++j) x[j] *= scale;
}
static void sphere_edge_roundoff_f(const float *u, const float *p, float *x) { (void)p; sphere_f_scaled_at_edge(u, x, 1.00002f); }
static void sphere_edge_off_f(const float *u, const float *p, float *x) { (void)p; sphere_f_scaled_at_edge(u, x, 1.01f); }

/* ---- broken samplers ---- */
static double cos_hemi_pdf_no_pi(const double *x, const double *p) { (void)p; return x[2]; }
static float cos_hemi_pdf_twice_f(const float *x, const float *p) { (void)p; return 2.0f * x[2] / PI_F; }
static double cone_pdf_bug(const double *x, const double *p)
{
    (void)x; /* bug: wrong normalisation for wide... narrow cones only */
    return (p[0] > 0.7 ? 1.5 : 1.0) / (2.0 * PI * (1.0 - p[0]));
}
static void cos_hemi_nan(const double *u, const double *p, double *x)
{
    cos_hemi(u, p, x);
    if (u[0] > 0.9) x[2] = sqrt(0.9 - u[0]); /* NaN */
}
static double cos_hemi_pdf_zero(const double *x, const double *p) { (void)p; return x[0] < -0.5 ? 0.0 : x[2] / PI; }
/* float cosine hemisphere assuming u < 1 - 2^-23: NaN at the float edge u1 = 1 - 2^-24 */
static void cos_hemi_nan_hi_f(const float *u, const float *p, float *x)
{
    cos_hemi_f(u, p, x);
    x[2] = sqrtf(1.0f - u[0] - 1.1920929e-07f);
}
/* a cone NaN at u1 = 0 for narrow cones only (cos_max > 0.8) */
static void cone_nan_edge(const double *u, const double *p, double *x)
{
    cone(u, p, x);
    if (u[0] == 0.0 && p[0] > 0.8) x[0] = NAN;
}
/* a pdf negative at the edge u1 = 0 only (x = (0, 0, 1)) */
static double cos_hemi_pdf_neg_pole(const double *x, const double *p) { (void)p; return x[2] == 1.0 ? -1.0 : x[2] / PI; }

static long g_points = 16384;
static int g_report = 0;

static void run(isval_config *c)
{
    isval_result r;
    c->points = g_points;
    isval_check(c, &r);
    if (g_report)
        isval_print_report(&r, stdout);
    else
        isval_print_json(&r, stdout);
}

int main(int argc, char **argv)
{
    static const double cone_lo[1] = {0.1}, cone_hi[1] = {0.9};
    static const char *const cone_names[1] = {"cos_max"};
    isval_config c;
    if (argc > 1) g_points = atol(argv[1]);
    if (argc > 2) g_report = strcmp(argv[2], "report") == 0;

    isval_config_init(&c, 2, 3);
    c.name = "cos_hemi"; c.sample = cos_hemi; c.pdf = cos_hemi_pdf; c.sample_f = cos_hemi_f; c.pdf_f = cos_hemi_pdf_f;
    run(&c);
    c.name = "cos_hemi_f"; c.precision = ISVAL_FLOAT; run(&c);

    isval_config_init(&c, 2, 2);
    c.name = "concentric"; c.sample = concentric; c.pdf = disk_pdf; c.sample_f = concentric_f; c.pdf_f = disk_pdf_f;
    run(&c);
    c.name = "concentric_f"; c.precision = ISVAL_FLOAT; run(&c);

    isval_config_init(&c, 2, 3);
    c.name = "sphere_f"; c.precision = ISVAL_FLOAT; c.sample_f = sphere_f; c.pdf_f = sphere_pdf_f;
    run(&c);

    isval_config_init(&c, 2, 2);
    c.name = "angles"; c.measure = ISVAL_DENSITY; c.weight = sin_theta;
    c.sample = angles; c.pdf = angles_pdf; c.sample_f = angles_f; c.pdf_f = angles_pdf_f;
    run(&c);
    c.name = "angles_f"; c.precision = ISVAL_FLOAT; run(&c);

    isval_config_init(&c, 1, 1);
    c.name = "linear_input"; c.sample = square; c.pdf = one_pdf; c.p_in = lin_pin;
    run(&c);
    isval_config_init(&c, 1, 1);
    c.name = "ramp_input"; c.sample = reflect; c.pdf = ramp_pdf; c.p_in = ramp_pin;
    run(&c);
    c.name = "bug_ramp_mass"; c.pdf = ramp_pdf_mass; run(&c);

    isval_config_init(&c, 2, 3);
    c.n_params = 1; c.param_lo = cone_lo; c.param_hi = cone_hi; c.p_names = cone_names;
    c.name = "cone"; c.sample = cone; c.pdf = cone_pdf; c.sample_f = cone_f; c.pdf_f = cone_pdf_f;
    run(&c);
    c.name = "cone_f"; c.precision = ISVAL_FLOAT; run(&c);

    isval_config_init(&c, 2, 2);
    c.name = "box_muller"; c.sample = box_muller; c.pdf = gauss_pdf; c.sample_f = box_muller_f; c.pdf_f = gauss_pdf_f;
    run(&c);
    c.name = "box_muller_f"; c.precision = ISVAL_FLOAT; run(&c);
    isval_config_init(&c, 2, 2);
    c.name = "box_muller_log_u_ref"; c.sample = box_muller_log_u; c.pdf = gauss_pdf; c.reference = box_muller_log_u;
    run(&c);

    isval_config_init(&c, 2, 3);
    c.support = isval_margin_unit_sphere;
    c.name = "sphere"; c.sample = sphere; c.pdf = sphere_pdf; c.reference = sphere; run(&c);
    c.name = "sphere_edge_roundoff"; c.sample = sphere_edge_roundoff; run(&c);
    c.precision = ISVAL_FLOAT; c.pdf_f = sphere_pdf_f;
    c.name = "sphere_edge_roundoff_f"; c.sample_f = sphere_edge_roundoff_f; run(&c);

    isval_config_init(&c, 2, 3);
    c.name = "conc_hemi_f"; c.precision = ISVAL_FLOAT; c.sample_f = conc_hemi_f; c.pdf_f = cos_hemi_pdf_f;
    run(&c);

    /* broken */
    isval_config_init(&c, 2, 2);
    c.name = "bug_branch"; c.sample = concentric_branch_bug; c.pdf = disk_pdf;
    run(&c);

    isval_config_init(&c, 2, 3);
    c.name = "bug_no_inv_pi"; c.sample = cos_hemi; c.pdf = cos_hemi_pdf_no_pi;
    run(&c);
    c.name = "bug_twice_f"; c.precision = ISVAL_FLOAT; c.sample_f = cos_hemi_f; c.pdf_f = cos_hemi_pdf_twice_f;
    run(&c);

    isval_config_init(&c, 2, 3);
    c.n_params = 1; c.param_lo = cone_lo; c.param_hi = cone_hi; c.p_names = cone_names;
    c.name = "bug_cone_param"; c.sample = cone; c.pdf = cone_pdf_bug;
    run(&c);
    c.name = "bug_cone_nan_edge"; c.sample = cone_nan_edge; c.pdf = cone_pdf;
    run(&c);

    isval_config_init(&c, 2, 3);
    c.name = "bug_nan"; c.sample = cos_hemi_nan; c.pdf = cos_hemi_pdf;
    run(&c);
    c.name = "bug_pdf_zero"; c.sample = cos_hemi; c.pdf = cos_hemi_pdf_zero;
    run(&c);
    c.name = "bug_pdf_negative_edge"; c.pdf = cos_hemi_pdf_neg_pole; run(&c);
    c.name = "bug_nan_hi_f"; c.precision = ISVAL_FLOAT; c.sample_f = cos_hemi_nan_hi_f; c.pdf_f = cos_hemi_pdf_f;
    run(&c);

    isval_config_init(&c, 2, 2);
    c.name = "bug_box_muller_log_u"; c.sample = box_muller_log_u; c.pdf = gauss_pdf; run(&c);

    isval_config_init(&c, 2, 3);
    c.support = isval_margin_unit_sphere; c.pdf = sphere_pdf; c.pdf_f = sphere_pdf_f;
    c.name = "bug_sphere_edge_off"; c.sample = sphere_edge_off; run(&c);
    c.name = "bug_sphere_edge_off_f"; c.precision = ISVAL_FLOAT; c.sample_f = sphere_edge_off_f; run(&c);

    /* config errors */
    isval_config_init(&c, 9, 9);
    c.name = "err_dims"; c.sample = concentric; c.pdf = disk_pdf; run(&c);
    isval_config_init(&c, 2, 2);
    c.name = "err_weight"; c.measure = ISVAL_DENSITY; c.sample = angles; c.pdf = angles_pdf; run(&c);
    isval_config_init(&c, 2, 3);
    c.name = "err_lebesgue"; c.measure = ISVAL_LEBESGUE; c.sample = cos_hemi; c.pdf = cos_hemi_pdf; run(&c);
    isval_config_init(&c, 2, 3);
    c.name = "err_float_missing"; c.precision = ISVAL_FLOAT; c.sample = cos_hemi; c.pdf = cos_hemi_pdf; run(&c);
    return 0;
}
