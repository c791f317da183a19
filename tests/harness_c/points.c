/* Test driver for tests/test_harness.py: classify the points read from stdin
 * ("u1 u2" per line) with isval_check_point() and print "status residual tol".
 * Usage: points concentric|cos_hemi|sphere_f|bug_branch */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "isval_check.h"

#define PI 3.14159265358979323846
#define PI_F 3.14159265f

static void concentric(const double *u, const double *p, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)p;
    if (fabs(a) > fabs(b)) { r = a; phi = PI / 4.0 * (b / a); }
    else { r = b; phi = PI / 2.0 - PI / 4.0 * (a / b); }
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}
static void bug_branch(const double *u, const double *p, double *x)
{
    const double a = 2.0 * u[0] - 1.0, b = 2.0 * u[1] - 1.0;
    double r, phi;
    (void)p;
    if (fabs(a) > fabs(b)) { r = a; phi = PI / 4.0 * (b / a); }
    else { r = b; phi = PI / 2.0 - PI / 2.0 * (a / b); }
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
}
static double disk_pdf(const double *x, const double *p) { (void)x; (void)p; return 1.0 / PI; }
static void cos_hemi(const double *u, const double *p, double *x)
{
    const double r = sqrt(u[0]), phi = 2.0 * PI * u[1];
    (void)p;
    x[0] = r * cos(phi);
    x[1] = r * sin(phi);
    x[2] = sqrt(1.0 - u[0]);
}
static double cos_hemi_pdf(const double *x, const double *p) { (void)p; return x[2] / PI; }
static void sphere_f(const float *u, const float *p, float *x)
{
    const float z = 1.0f - 2.0f * u[0], r = sqrtf(fmaxf(0.0f, 1.0f - z * z)), phi = 2.0f * PI_F * u[1];
    (void)p;
    x[0] = r * cosf(phi);
    x[1] = r * sinf(phi);
    x[2] = z;
}
static float sphere_pdf_f(const float *x, const float *p) { (void)x; (void)p; return 1.0f / (4.0f * PI_F); }

int main(int argc, char **argv)
{
    isval_config c;
    isval_point pt;
    double u[2];
    if (argc < 2) return 2;
    if (!strcmp(argv[1], "cos_hemi") || !strcmp(argv[1], "sphere_f")) {
        isval_config_init(&c, 2, 3);
        c.sample = cos_hemi;
        c.pdf = cos_hemi_pdf;
        if (!strcmp(argv[1], "sphere_f")) {
            c.precision = ISVAL_FLOAT;
            c.sample_f = sphere_f;
            c.pdf_f = sphere_pdf_f;
        }
    } else {
        isval_config_init(&c, 2, 2);
        c.sample = strcmp(argv[1], "bug_branch") ? concentric : bug_branch;
        c.pdf = disk_pdf;
    }
    while (scanf("%lf %lf", &u[0], &u[1]) == 2) {
        const int s = isval_check_point(&c, u, NULL, &pt);
        printf("%d %.17g %.17g\n", s, pt.residual, pt.tol);
    }
    return 0;
}
