/* Test driver for tests/test_harness.py: classify the points read from stdin
 * ("u1 u2" per line) with isval_check_point() and print "status residual tol".
 * Usage: points concentric|cos_hemi|sphere_f|bug_branch */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "isval_check.h"
#include "test_samplers.h"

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
        c.sample = strcmp(argv[1], "bug_branch") ? concentric : concentric_branch_bug;
        c.pdf = disk_pdf;
    }
    while (scanf("%lf %lf", &u[0], &u[1]) == 2) {
        const int s = isval_check_point(&c, u, NULL, &pt);
        printf("%d %.17g %.17g\n", s, pt.residual, pt.tol);
    }
    return 0;
}
