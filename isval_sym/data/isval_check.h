/*
 * isval_check.h -- in-situ check of an importance sampler's change-of-variables
 * identity, for your own C/C++ test suite.  Header only, C99 and C++11, no malloc.
 *
 * A sampler is a transform T: [0,1)^n -> X (outputs x in R^m) and a claimed pdf.
 * It is correct locally iff, at every u,
 *
 *     sqrt(det(J^T J)) * w(T(u)) * pdf(T(u)) = p_in(u),     J = dT/du (m x n),
 *
 * (|det J| when m == n; w = measure density, 1 for lebesgue/surface measures;
 * p_in = density of u, 1 for uniform input).  isval_check() evaluates the residual
 * r = jac*w*pdf - p_in on a QMC point set with a Richardson-extrapolated
 * finite-difference Jacobian and says WHERE it fails.  It is necessary, not
 * sufficient: normalisation of the pdf and global coverage/injectivity of T are out
 * of scope for a local check (a pdf off by a constant factor IS caught, because the
 * identity is pointwise; a k-to-1 map with a pdf normalised over its image is caught
 * as ratio k; a pdf that is right where T lands but wrong elsewhere is not).
 *
 * ABI of the code under test (the generated reference headers <name>.h expose
 * exactly these as <name>_sample, <name>_pdf and the _f twins):
 *     double: void   sample  (const double *u, const double *params, double *x);
 *             double pdf     (const double *x, const double *params);
 *     float : void   sample_f(const float *u, const float *params, float *x);
 *             float  pdf_f   (const float *x, const float *params);
 * The optional measure density w(x, params) and input density p_in(u, params) are
 * always double functions (evaluated on the float results in float mode).
 *
 * Usage:
 *     isval_config c;  isval_result r;
 *     isval_config_init(&c, 2, 3);            n = 2 inputs, m = 3 outputs
 *     c.measure = ISVAL_SURFACE;  c.sample = my_sample;  c.pdf = my_pdf;
 *     isval_check(&c, &r);                    returns r.verdict
 *     isval_print_report(&r, stdout);
 *     assert(r.verdict == ISVAL_VERDICT_PASS);
 * isval_print_json() prints the same result as one JSON object; isval_check_point()
 * classifies a single (u, params) point exactly as isval_check() would;
 * isval_check_edges() runs the edge probes alone.  Optional: c.support (the support's
 * margin, tested at the edge probes), c.reference (the spec's T in double), c.edges.
 * Overview: docs/harness.md.
 *
 * Method: the same as the Python engine isval_sym/fd.py (the shared finite-
 * difference brief with fd.py's documented changes), except the point generator:
 *  - Points: unscrambled Sobol (Joe-Kuo direction numbers, the table scipy uses, up
 *    to 16 dimensions over u x params) with a seeded random digital shift (XOR of a
 *    32-bit splitmix64 word per dimension), Gray-code order, points 0..N-1.  u is
 *    rounded to the grid k*2^-24, k in [1, 2^24-1], so u is never 0 or 1 and every
 *    stencil point is exact in float and double.  Params are mapped linearly to
 *    [lo, hi] (and rounded to float in float mode; the float value is reported).
 *  - eps = 2^-52 (double) or 2^-23 (float); base step t = h = 2^floor(log2(eps^(1/5))),
 *    clamped to 1/64 in float: h = 2^-11 (double), 2^-6 (float).
 *  - Per axis k: central D(s) = (T(u+s e_k) - T(u-s e_k))/2s at s = t/2, t, 2t when
 *    u_k - 2t > 0 and u_k + 2t < 1, else the one-sided second-order
 *    D(s) = sg*(-3T(u) + 4T(u+sg*s) - T(u+2sg*s))/2s into the cube (sg = +1 near 0,
 *    -1 near 1; points up to u +- 4t).  Columns A = R(t) = (4D(t/2) - D(t))/3 (the
 *    Jacobian used), B = R(2t) = (4D(t) - D(2t))/3, one-sided Richardson columns
 *    from the right/left half of a central stencil, F = (4D+(t/2) - D+(t))/3 and
 *    K (mirrored), and E+- = A +- (2/3)*delta4/t with the fourth difference
 *    delta4 = T(u+t) - 4T(u+t/2) + 6T(u) - 4T(u-t/2) + T(u-t) ~ (t/2)^4 T^(4), so
 *    E+- ~ A +- t^3/24 T^(4), the leading terms of F and K, from u +- t/2, u +- t
 *    alone; at edge axes F = K = E+ = E- = D(t/2).
 *  - jac_X = vol(J_X) = |det J_X| (m == n) or sqrt(det(J_X^T J_X)) (m > n),
 *    X in A, B, F, K, E+, E-.
 *      est   = |w*pdf| * ( max |jac_A - jac_X| over X in B, F, K, E+, E-
 *                          + 64*eps*kappa*jac_A ),
 *      noise = sum_k vol(J_A without column k) * (sqrt(m)*eta + 3*rough_k),
 *      tol   = 8*est + |w*pdf|*noise + 64*eps*max(1,|p_in|)*n,   r = jac_A*w*pdf - p_in,
 *    kappa = max(1, sigma_max/sigma_min of J_A) (one-sided Jacobi SVD; for n = 2
 *    kappa*jac_A is computed as max(jac_A, sigma_max^2), the same number);
 *    eta = 4*eps*(s + sum_j ||A_j||)/t, s = max |x| over the point and its axis stencils;
 *    rough_k = sqrt(||(I - V V^+) [T at u+t/2, u+t, u+2t, u-t/2, u-t, u-2t, u]||^2 / 2)
 *              * sqrt(2 (4/3)^2 + 2 (1/6)^2) / t on central axes (V: degree-4
 *              polynomials at those nodes), 0 on edge axes -- the measured noise of A_k.
 *  - Classes, first match wins (codes shared with Python):
 *      NONFINITE=3     x at the point or any stencil/probe point, pdf, w, p_in, jac or
 *                      err = est + |w*pdf|*noise non-finite (a failure);
 *      NO_MASS=6       p_in(u) == 0 and |r| <= tol (the residual form holds: no sample
 *                      comes from u);
 *      PDF_ZERO=4      pdf(T(u)) == 0 at a sample, p_in(u) != 0 (a failure);
 *      DISCONTINUITY=2 nu = 1e3*eps*s/t, Euclidean norms over the m outputs
 *                      (ISVAL_DISC_* say which test fired); along some axis k:
 *                      LEVELS   ||D(2t) - 5D(t) + 4D(t/2)|| >
 *                               0.5*(||D(2t)-D(t)|| + 4||D(t)-D(t/2)|| + nu)
 *                               (smooth functions give D(2t)-D(t) = 4(D(t)-D(t/2)));
 *                      ONESIDED (central axes) ||F - K|| > 0.05*||A_k|| + nu;
 *                      JUMP     ||T(u+2t) - T(u-2t)|| (one-sided ||T(u+4sg t) - T(u)||)
 *                               > 10*||A_k||*4t + 4t*nu;
 *                      or, for n >= 2, along the diagonal d (d_k = sg_k on edge axes,
 *                      +1 on central ones), with e_j = T(u + j t d) - T(u) - j t A d:
 *                      DIAG     ||e_2 - 4 e_1|| > 0.2*(||e_2|| + 4||e_1||) + nu*t;
 *      UNRESOLVED=5    p_in != 0 and not (tol <= 0.05*|p_in|) (FD cannot resolve the
 *                      point; where p_in == 0, |r| > tol is mass the input never puts: FAIL);
 *      FAIL=1          not (|r| <= tol);
 *      PASS=0          otherwise.
 *  - Two stages at t = h (the classes above are the full method).  Stage 1 evaluates
 *    only T(u), u +- t/2 and u +- t on central axes (sg*(t/2, t, 2t) on edge axes):
 *    1 + 4n calls when all n axes are central (9 for n = 2), enough for A and E+.  The
 *    point is a PASS right there (isval_result.cheap_pass) iff every stage-1 value,
 *    pdf, w, p_in, jac_A and err_1 is finite, pdf != 0, and
 *        tol_1 <= 1e-3*|p_in|  and  |r| <= tol_1,
 *        tol_1 = 8*est_1 + |w*pdf|*noise_1 + 64*eps*max(1,|p_in|)*n,
 *        est_1 = |w*pdf|*(|jac_A - jac_E+| + 64*eps*kappa*jac_A),
 *        noise_1 = sum_k vol(J_A without column k)*sqrt(m)*eta_1,
 *    (eta_1, nu_1: eta, nu with s over the stage-1 values), and no kink shows on the
 *    stage-1 stencil: on every axis ||D(t) - D(t/2)|| <= 0.05*||A_k|| + nu_1 (the two
 *    levels agree); on central axes also ||delta4_k|| <= t*(0.05*||A_k|| + nu_1)
 *    (||delta4||/t = ||D+(t/2) - D-(t/2)||, D+-(t/2) = +-(-3T(u) + 4T(u+-t/2) -
 *    T(u+-t))/t); and ||T(u+t) - T(u-t)|| (edge: ||T(u+2sg t) - T(u)||) <=
 *    10*||A_k||*2t + 2t*nu_1.  (A kink at distance t/3 gives delta4 = 0 but
 *    D(t) - D(t/2) ~ slope jump/6: the levels test closes that blind spot of the
 *    5-point stencil.)  Otherwise stage 2 evaluates u +- 2t (edge: u + 4sg t) and the
 *    diagonal probes and the point gets the full classification.  tol_1 <= tol term
 *    by term (the same A, kappa*jac_A and jac_A; |jac_A - jac_E+| is one of the five
 *    terms of the full truncation max; rough_k >= 0; s_1 <= s), so a stage-1 PASS has
 *    |r| <= tol_1 <= min(tol, 1e-3*|p_in|): the full method would not call it FAIL at
 *    t = h (nor PDF_ZERO).  It would call it PASS, DISCONTINUITY (e.g. a kink 1-2
 *    steps away, outside the stage-1 stencil) or UNRESOLVED (then refine), or
 *    NONFINITE if only a skipped point is non-finite.  Every point that stage 1 does
 *    not pass gets exactly the full method's class.  The 1e-3 (50 times below the
 *    UNRESOLVED threshold) keeps stage 1 away from barely resolved points (near
 *    poles), where the full method may find tol > 5% from u +- 2t, call the point
 *    UNRESOLVED and resolve it (e.g. as FAIL) at h/4.
 *    Refinement: a DISCONTINUITY or UNRESOLVED point, or a NONFINITE one whose sample
 *    and pdf are finite (non-finite on the stencil only), is recomputed with t = h/4
 *    and the full stencil (no stage 1); the refined class replaces the first one when
 *    it is PASS, FAIL, NONFINITE or PDF_ZERO (isval_result.refined counts them).
 *    DISCONTINUITY and UNRESOLVED points are never counted as passes or failures.
 *  - Edge probes (c.edges, default ISVAL_EDGES_ALL; the same classes as check-impl's
 *    sanity check, isval_sym/impl.py): the QMC points above never reach the faces of
 *    the cube, but u = 0 does occur with float RNGs and a NaN poisons a whole image.
 *    So x = sample(u) and pdf(x) are also evaluated, as check-impl probes them, at
 *    u_k in {0, 1/8, ..., 7/8, U_HI} with at least one u_k in {0, U_HI} (9^n - 7^n
 *    probes: 32 for n = 2) for n <= 3, u_k in {0, 1/2, U_HI} (3^n - 1) for n > 3,
 *    U_HI the largest value below 1 in the precision (1 - 2^-53 double, 1 - 2^-24
 *    float), at the params' grid
 *    {lo, centre, hi}^n_params (n_params <= 2; else the lo corner, the hi corner and
 *    the centre), and with ISVAL_EDGES_ALL also at the 2^n corners (n <= 3) of every
 *    QMC point's params.  At a probe:
 *      nonfinite_sample  some x_j NaN/Inf: FAILED, unless c.reference (the spec's T in
 *                        double, e.g. the generated <name>_sample) is non-finite there
 *                        too (the spec itself is singular there: Box-Muller's log(0));
 *                        those probes are counted as skipped;
 *      nonfinite_pdf / negative_pdf   pdf(x) NaN/Inf or < 0: FAILED (pdf = 0 is not:
 *                        an edge sample may lie on the support's boundary);
 *      with c.support (the relative signed margin g(x, params) of x to the support,
 *      >= 0 inside, -distance outside; isval_margin_unit_sphere for S^2):
 *      bound = support_band + 8*cond, support_band = 64*eps, cond = max over 2 random
 *      sign vectors s, r of |g(T_ref(u*(1 + eps*s)), params*(1 + eps*r)) -
 *      g(T_ref(u), params)| (0 without c.reference; u clamped to [0, U_HI]);
 *        g >= -bound: inside; -max(edge_bound, bound) <= g < -bound: a WARNING with its
 *        distance -g (two nearly equal vectors cancel at an exact corner), not a
 *        failure; g < -max(edge_bound, bound): outside_support, FAILED;
 *        edge_bound = 8*sqrt(eps) (1.2e-7 double, 2.8e-3 float).
 *    These are precision.Tolerance's band, edge_bound and U_HI (the same formulas).
 *  - Precision model: isval_print_report() prints it on one line and isval_print_json()
 *    as "precision_model" with check-impl's field names (precision, eps, rtol,
 *    underflow_floor, conditioning, support_band, edge_bound, edge_probe_high,
 *    fd_step; rtol = 8*sqrt(eps) and underflow_floor = 64*tiny/eps are listed for
 *    parity: the harness compares no two computations of one value).
 *  - Verdict: FAIL if any FAIL, PDF_ZERO or NONFINITE point or any failing edge probe;
 *    else PASS if PASS points >= 90% of the points with input mass (all but NO_MASS);
 *    else INCONCLUSIVE.  ERROR for a
 *    bad config.  Edge warnings never change the verdict (they are in the message).
 *  - Localisation: failing (FAIL+PDF_ZERO+NONFINITE) counts per coarse cell of u
 *    (joint cells, bins^n, for n <= 3; per-axis marginal bins for n > 3) and per
 *    marginal bin of each param range, the bounding box of the failing set, and the
 *    worst points ranked by |r|/tol (PDF_ZERO/NONFINITE rank first).
 *
 * Cost per point: 1 + 4n sample calls for a stage-1 PASS off the edges (9 for
 * n = 2, the common case for a smooth sampler; 3 instead of 4 per edge axis), else
 * 1 + 6n (+2 diagonal probes if n >= 2),
 * plus as many again for a refined point; 1 pdf call; small n x n linear algebra
 * (closed forms for n = 2).  Edge probes: 1 sample + 1 pdf call each (9^n - 7^n or
 * 3^n - 1 per grid param point; with params and ISVAL_EDGES_ALL 2^n more per point: GGX with its alpha
 * goes from ~10.5x to ~14x plain calls in double; ISVAL_EDGES_GRID avoids that).
 *
 * Limits (checked: a config beyond them gives ISVAL_VERDICT_ERROR, never a silent
 * truncation): n, m, n_params <= ISVAL_MAX_DIM (8), n + n_params <= 16 (Sobol table),
 * 1 <= bins <= ISVAL_MAX_BINS (8), worst <= ISVAL_MAX_WORST (16),
 * 1 <= points <= 2^32 - 1.
 *
 * Linkage: every function is `static inline` (internal linkage, no symbols
 * exported, no unused-function warnings); include it in as many translation units
 * as you like.  Internal helpers are prefixed isval_i_.  No global or static mutable
 * state: concurrent checks are safe if each has its own result (and thread-safe
 * sampler functions).
 */
#ifndef ISVAL_CHECK_H
#define ISVAL_CHECK_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define ISVAL_CHECK_VERSION 3 /* 3: edge probes, precision model */
#define ISVAL_MAX_DIM 8
#define ISVAL_MAX_QMC_DIM 16
#define ISVAL_MAX_BINS 8
#define ISVAL_MAX_WORST 16
#define ISVAL_MAX_UCELLS (ISVAL_MAX_BINS * ISVAL_MAX_BINS * ISVAL_MAX_BINS)
#define ISVAL_MAX_PCELLS (ISVAL_MAX_DIM * ISVAL_MAX_BINS)
#define ISVAL_MAX_POINTS 4294967295.0

/* Point classes: the same numbers as the Python engine. */
#define ISVAL_PASS 0
#define ISVAL_FAIL 1
#define ISVAL_DISCONTINUITY 2
#define ISVAL_NONFINITE 3
#define ISVAL_PDF_ZERO 4
#define ISVAL_UNRESOLVED 5
#define ISVAL_NO_MASS 6
#define ISVAL_NUM_STATUS 7

/* Overall verdicts. */
#define ISVAL_VERDICT_PASS 0
#define ISVAL_VERDICT_FAIL 1
#define ISVAL_VERDICT_INCONCLUSIVE 2
#define ISVAL_VERDICT_ERROR 3

/* Measure kinds. */
#define ISVAL_LEBESGUE 0 /* m == n, plain volume */
#define ISVAL_SURFACE 1  /* m > n, Gram determinant (solid angle for unit vectors in R^3) */
#define ISVAL_DENSITY 2  /* volume (or area if m > n) times weight(x, params) */

/* Precision of the implementation under test. */
#define ISVAL_DOUBLE 0
#define ISVAL_FLOAT 1

/* Which discontinuity test fired (index into isval_result.disc_by_test). */
#define ISVAL_DISC_LEVELS 0
#define ISVAL_DISC_JUMP 1
#define ISVAL_DISC_ONESIDED 2
#define ISVAL_DISC_DIAG 3

/* Edge probes (isval_config.edges). */
#define ISVAL_EDGES_OFF 0
#define ISVAL_EDGES_GRID 1  /* corners and edge midpoints at the params' {lo, centre, hi} grid */
#define ISVAL_EDGES_ALL 2   /* and the corners at every QMC point's params (default) */

/* Edge findings (isval_edge_point.kind), named as check-impl's sanity problems. */
#define ISVAL_EDGE_WARNING 0          /* off the support within the edge bound: not a failure */
#define ISVAL_EDGE_NONFINITE_SAMPLE 1
#define ISVAL_EDGE_OUTSIDE_SUPPORT 2
#define ISVAL_EDGE_NONFINITE_PDF 3
#define ISVAL_EDGE_NEGATIVE_PDF 4
#define ISVAL_NUM_EDGE_KINDS 5

/* The precision model (precision.py): largest value below 1, smallest normals. */
#define ISVAL_U_HI_DOUBLE (1.0 - 1.0 / 9007199254740992.0) /* 1 - 2^-53 */
#define ISVAL_U_HI_FLOAT (1.0 - 1.0 / 16777216.0)         /* 1 - 2^-24 */
#define ISVAL_TINY_DOUBLE 2.2250738585072014e-308
#define ISVAL_TINY_FLOAT 1.1754943508222875e-38
#define ISVAL_COND_C 8.0

typedef void (*isval_sample_fn)(const double *u, const double *params, double *x);
typedef double (*isval_pdf_fn)(const double *x, const double *params);
typedef void (*isval_sample_f_fn)(const float *u, const float *params, float *x);
typedef float (*isval_pdf_f_fn)(const float *x, const float *params);
typedef double (*isval_weight_fn)(const double *x, const double *params);
typedef double (*isval_pin_fn)(const double *u, const double *params);
/* relative signed margin of x to the support: >= 0 inside, minus the relative distance outside */
typedef double (*isval_margin_fn)(const double *x, const double *params);

/* What to check and how.  Fill with isval_config_init(), then set the functions. */
typedef struct isval_config {
    const char *name;          /* for the report; may be NULL */
    int n;                     /* inputs u in [0,1)^n */
    int m;                     /* outputs x in R^m */
    int n_params;              /* parameters, each swept over [param_lo, param_hi] */
    const double *param_lo;    /* n_params values (NULL if n_params == 0) */
    const double *param_hi;
    int measure;               /* ISVAL_LEBESGUE | ISVAL_SURFACE | ISVAL_DENSITY */
    isval_weight_fn weight;    /* measure density w(x, params): required for ISVAL_DENSITY */
    isval_pin_fn p_in;         /* input density p_in(u, params); NULL means 1 */
    long points;               /* QMC points (default 4096) */
    unsigned long seed;        /* digital-shift seed (default 1) */
    int precision;             /* ISVAL_DOUBLE (sample, pdf) | ISVAL_FLOAT (sample_f, pdf_f) */
    int bins;                  /* coarse cells per axis for localisation (default 4) */
    int worst;                 /* worst points to keep (default 5) */
    isval_sample_fn sample;
    isval_pdf_fn pdf;
    isval_sample_f_fn sample_f;
    isval_pdf_f_fn pdf_f;
    const char *const *u_names; /* optional n names for the report (default u1..un) */
    const char *const *p_names; /* optional n_params names (default p1..) */
    int edges;                 /* ISVAL_EDGES_ALL (default) | ISVAL_EDGES_GRID | ISVAL_EDGES_OFF */
    isval_margin_fn support;   /* optional support margin, tested at the edge probes */
    isval_sample_fn reference; /* optional spec T in double (e.g. the generated <name>_sample):
                                  where it is non-finite at an edge the sampler may be too; it
                                  gives the conditioning of the support margin */
} isval_config;

/* One edge probe with a finding (failure or warning). */
typedef struct isval_edge_point {
    int kind;                  /* ISVAL_EDGE_* */
    double u[ISVAL_MAX_DIM];
    double params[ISVAL_MAX_DIM];
    double x[ISVAL_MAX_DIM];
    double pdf;
    double distance;           /* -margin (0 unless off the support) */
    double bound;              /* support_band + 8*cond at this probe */
} isval_edge_point;

/* One evaluated point (the worst ones are kept). */
typedef struct isval_point {
    long index;                /* position in the point sequence */
    int status;                /* ISVAL_PASS ... */
    double u[ISVAL_MAX_DIM];
    double params[ISVAL_MAX_DIM];
    double x[ISVAL_MAX_DIM];
    double pdf, weight, p_in;
    double jac;                /* sqrt(det(J_a^T J_a)) or |det J_a| */
    double ratio;              /* jac*w*pdf/p_in */
    double residual;           /* jac*w*pdf - p_in */
    double tol;
    double score;              /* |residual|/tol (HUGE_VAL for PDF_ZERO/NONFINITE) */
} isval_point;

/* Counts of one coarse cell. */
typedef struct isval_cell {
    long count;                /* points in the cell */
    long failing;              /* FAIL + PDF_ZERO + NONFINITE */
    long discontinuity;
    long unresolved;
} isval_cell;

typedef struct isval_result {
    int verdict;               /* ISVAL_VERDICT_* */
    char message[384];         /* one line: why */
    char name[64];
    /* evidence: what was run */
    int n, m, n_params, measure, precision, bins;
    long points;
    unsigned long seed;
    double eps, h;
    /* counts */
    long counts[ISVAL_NUM_STATUS];  /* indexed by ISVAL_PASS ... */
    long failing;                   /* FAIL + PDF_ZERO + NONFINITE */
    long refined;                   /* points whose class came from the t = h/4 pass */
    long cheap_pass;                /* PASS points decided by stage 1 (extra probes skipped) */
    long disc_by_test[4];           /* ISVAL_DISC_LEVELS, _JUMP, _ONESIDED, _DIAG */
    /* residual statistics over PASS and FAIL points */
    long judged;
    double max_abs_residual, mean_abs_residual, max_score, max_pass_score;
    /* worst points, best first; failing ones if any, else the largest |r|/tol passes */
    int n_worst;
    isval_point worst[ISVAL_MAX_WORST];
    /* localisation */
    int u_cells_joint;              /* 1: joint cells (n <= 3), index sum_k c_k bins^k;
                                       0: marginal, index k*bins + c_k */
    int n_u_cells;
    isval_cell u_cells[ISVAL_MAX_UCELLS];
    int n_p_cells;                  /* index k*bins + c */
    isval_cell p_cells[ISVAL_MAX_PCELLS];
    double param_lo[ISVAL_MAX_DIM], param_hi[ISVAL_MAX_DIM];
    int has_bbox;                   /* bounding box of the failing set */
    double bbox_u_lo[ISVAL_MAX_DIM], bbox_u_hi[ISVAL_MAX_DIM];
    double bbox_p_lo[ISVAL_MAX_DIM], bbox_p_hi[ISVAL_MAX_DIM];
    char u_names[ISVAL_MAX_DIM][16];
    char p_names[ISVAL_MAX_DIM][16];
    /* the precision model (precision.Tolerance.model(): the same fields) */
    double rtol, underflow_floor, support_band, edge_bound, edge_probe_high;
    /* edge probes */
    int edges, has_support, has_reference;
    long edge_probes;                        /* probes evaluated */
    long edge_failing;                       /* probes with a failure */
    long edge_counts[ISVAL_NUM_EDGE_KINDS];  /* per kind (ISVAL_EDGE_WARNING: warnings) */
    long edge_skipped;                       /* non-finite where the reference is too */
    double edge_max_distance;                /* largest distance of a warning */
    int n_edge_fail, n_edge_warn;
    isval_edge_point edge_fail[ISVAL_MAX_WORST];  /* the first failures */
    isval_edge_point edge_warn[ISVAL_MAX_WORST];  /* the largest warnings, largest first */
} isval_result;

static inline const char *isval_status_name(int s)
{
    static const char *const names[ISVAL_NUM_STATUS] = {
        "PASS", "FAIL", "DISCONTINUITY", "NONFINITE", "PDF_ZERO", "UNRESOLVED", "NO_MASS"};
    return (s >= 0 && s < ISVAL_NUM_STATUS) ? names[s] : "?";
}

static inline const char *isval_edge_kind_name(int s)
{
    static const char *const names[ISVAL_NUM_EDGE_KINDS] = {
        "warning", "nonfinite_sample", "outside_support", "nonfinite_pdf", "negative_pdf"};
    return (s >= 0 && s < ISVAL_NUM_EDGE_KINDS) ? names[s] : "?";
}

/* Support margin of the unit sphere S^2 (m = 3): -| |x| - 1 |. */
static inline double isval_margin_unit_sphere(const double *x, const double *params)
{
    (void)params;
    return -fabs(sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) - 1.0);
}

static inline const char *isval_verdict_name(int v)
{
    static const char *const names[4] = {"PASS", "FAIL", "INCONCLUSIVE", "ERROR"};
    return (v >= 0 && v < 4) ? names[v] : "?";
}

/* Defaults: 4096 points, seed 1, double precision, 4 bins, 5 worst, lebesgue. */
static inline void isval_config_init(isval_config *c, int n, int m)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->m = m;
    c->measure = (m > n) ? ISVAL_SURFACE : ISVAL_LEBESGUE;
    c->points = 4096;
    c->seed = 1;
    c->precision = ISVAL_DOUBLE;
    c->bins = 4;
    c->worst = 5;
    c->edges = ISVAL_EDGES_ALL;
}

/* ---------------------------------------------------------------- internals */

static inline int isval_i_finite(double v)
{
    return (v - v) == 0.0; /* NaN - NaN and inf - inf are NaN */
}

/* max(a, b) for non-NaN a, b */
static inline double isval_i_max(double a, double b)
{
    return a > b ? a : b;
}

static inline uint64_t isval_i_splitmix(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Joe-Kuo direction numbers (as in scipy.stats.qmc.Sobol), 32 bits, 16 dims. */
static inline uint32_t isval_i_sobol_v(int dim, int bit)
{
    static const uint32_t v[ISVAL_MAX_QMC_DIM][32] = {
        {0x80000000u, 0x40000000u, 0x20000000u, 0x10000000u, 0x08000000u, 0x04000000u, 0x02000000u, 0x01000000u, 0x00800000u, 0x00400000u, 0x00200000u, 0x00100000u, 0x00080000u, 0x00040000u, 0x00020000u, 0x00010000u, 0x00008000u, 0x00004000u, 0x00002000u, 0x00001000u, 0x00000800u, 0x00000400u, 0x00000200u, 0x00000100u, 0x00000080u, 0x00000040u, 0x00000020u, 0x00000010u, 0x00000008u, 0x00000004u, 0x00000002u, 0x00000001u},
        {0x80000000u, 0xc0000000u, 0xa0000000u, 0xf0000000u, 0x88000000u, 0xcc000000u, 0xaa000000u, 0xff000000u, 0x80800000u, 0xc0c00000u, 0xa0a00000u, 0xf0f00000u, 0x88880000u, 0xcccc0000u, 0xaaaa0000u, 0xffff0000u, 0x80008000u, 0xc000c000u, 0xa000a000u, 0xf000f000u, 0x88008800u, 0xcc00cc00u, 0xaa00aa00u, 0xff00ff00u, 0x80808080u, 0xc0c0c0c0u, 0xa0a0a0a0u, 0xf0f0f0f0u, 0x88888888u, 0xccccccccu, 0xaaaaaaaau, 0xffffffffu},
        {0x80000000u, 0xc0000000u, 0x60000000u, 0x90000000u, 0xe8000000u, 0x5c000000u, 0x8e000000u, 0xc5000000u, 0x68800000u, 0x9cc00000u, 0xee600000u, 0x55900000u, 0x80680000u, 0xc09c0000u, 0x60ee0000u, 0x90550000u, 0xe8808000u, 0x5cc0c000u, 0x8e606000u, 0xc5909000u, 0x6868e800u, 0x9c9c5c00u, 0xeeee8e00u, 0x5555c500u, 0x8000e880u, 0xc0005cc0u, 0x60008e60u, 0x9000c590u, 0xe8006868u, 0x5c009c9cu, 0x8e00eeeeu, 0xc5005555u},
        {0x80000000u, 0xc0000000u, 0x20000000u, 0x50000000u, 0xf8000000u, 0x74000000u, 0xa2000000u, 0x93000000u, 0xd8800000u, 0x25400000u, 0x59e00000u, 0xe6d00000u, 0x78080000u, 0xb40c0000u, 0x82020000u, 0xc3050000u, 0x208f8000u, 0x51474000u, 0xfbea2000u, 0x75d93000u, 0xa0858800u, 0x914e5400u, 0xdbe79e00u, 0x25db6d00u, 0x58800080u, 0xe54000c0u, 0x79e00020u, 0xb6d00050u, 0x800800f8u, 0xc00c0074u, 0x200200a2u, 0x50050093u},
        {0x80000000u, 0x40000000u, 0x20000000u, 0xb0000000u, 0xf8000000u, 0xdc000000u, 0x7a000000u, 0x9d000000u, 0x5a800000u, 0x2fc00000u, 0xa1600000u, 0xf0b00000u, 0xda880000u, 0x6fc40000u, 0x81620000u, 0x40bb0000u, 0x22878000u, 0xb3c9c000u, 0xfb65a000u, 0xddb2d000u, 0x78022800u, 0x9c0b3c00u, 0x5a0fb600u, 0x2d0ddb00u, 0xa2878080u, 0xf3c9c040u, 0xdb65a020u, 0x6db2d0b0u, 0x800228f8u, 0x400b3cdcu, 0x200fb67au, 0xb00ddb9du},
        {0x80000000u, 0x40000000u, 0x60000000u, 0x30000000u, 0xc8000000u, 0x24000000u, 0x56000000u, 0xfb000000u, 0xe0800000u, 0x70400000u, 0xa8600000u, 0x14300000u, 0x9ec80000u, 0xdf240000u, 0xb6d60000u, 0x8bbb0000u, 0x48008000u, 0x64004000u, 0x36006000u, 0xcb003000u, 0x2880c800u, 0x54402400u, 0xfe605600u, 0xef30fb00u, 0x7e48e080u, 0xaf647040u, 0x1eb6a860u, 0x9f8b1430u, 0xd6c81ec8u, 0xbb249f24u, 0x80d6d6d6u, 0x40bbbbbbu},
        {0x80000000u, 0xc0000000u, 0xa0000000u, 0xd0000000u, 0x58000000u, 0x94000000u, 0x3e000000u, 0xe3000000u, 0xbe800000u, 0x23c00000u, 0x1e200000u, 0xf3100000u, 0x46780000u, 0x67840000u, 0x78460000u, 0x84670000u, 0xc6788000u, 0xa784c000u, 0xd846a000u, 0x5467d000u, 0x9e78d800u, 0x33845400u, 0xe6469e00u, 0xb7673300u, 0x20f86680u, 0x104477c0u, 0xf8668020u, 0x4477c010u, 0x668020f8u, 0x77c01044u, 0x8020f866u, 0xc0104477u},
        {0x80000000u, 0x40000000u, 0xa0000000u, 0x50000000u, 0x88000000u, 0x24000000u, 0x12000000u, 0x2d000000u, 0x76800000u, 0x9e400000u, 0x08200000u, 0x64100000u, 0xb2280000u, 0x7d140000u, 0xfea20000u, 0xba490000u, 0x1a248000u, 0x491b4000u, 0xc4b5a000u, 0xe3739000u, 0xf6800800u, 0xde400400u, 0xa8200a00u, 0x34100500u, 0x3a280880u, 0x59140240u, 0xeca20120u, 0x974902d0u, 0x6ca48768u, 0xd75b49e4u, 0xcc95a082u, 0x87639641u},
        {0x80000000u, 0x40000000u, 0xa0000000u, 0x50000000u, 0x28000000u, 0xd4000000u, 0x6a000000u, 0x71000000u, 0x38800000u, 0x58400000u, 0xea200000u, 0x31100000u, 0x98a80000u, 0x08540000u, 0xc22a0000u, 0xe5250000u, 0xf2b28000u, 0x79484000u, 0xfaa42000u, 0xbd731000u, 0x18a80800u, 0x48540400u, 0x622a0a00u, 0xb5250500u, 0xdab28280u, 0xad484d40u, 0x90a426a0u, 0xcc731710u, 0x20280b88u, 0x10140184u, 0x880a04a2u, 0x84350611u},
        {0x80000000u, 0x40000000u, 0xe0000000u, 0xb0000000u, 0x98000000u, 0x94000000u, 0x8a000000u, 0x5b000000u, 0x33800000u, 0xd9c00000u, 0x72200000u, 0x3f100000u, 0xc1b80000u, 0xa6ec0000u, 0x53860000u, 0x29f50000u, 0x0a3a8000u, 0x1b2ac000u, 0xd392e000u, 0x69ff7000u, 0xea380800u, 0xab2c0400u, 0x4ba60e00u, 0xfde50b00u, 0x60028980u, 0xf006c940u, 0x7834e8a0u, 0x241a75b0u, 0x123a8b38u, 0xcf2ac99cu, 0xb992e922u, 0x82ff78f1u},
        {0x80000000u, 0x40000000u, 0xa0000000u, 0x10000000u, 0x08000000u, 0x6c000000u, 0x9e000000u, 0x23000000u, 0x57800000u, 0xadc00000u, 0x7fa00000u, 0x91d00000u, 0x49880000u, 0xced40000u, 0x880a0000u, 0x2c0f0000u, 0x3e0d8000u, 0x3317c000u, 0x5fb06000u, 0xc1f8b000u, 0xe18d8800u, 0xb2d7c400u, 0x1e106a00u, 0x6328b100u, 0xf7858880u, 0xbdc3c2c0u, 0x77ba63e0u, 0xfdf7b330u, 0xd7800df8u, 0xedc0081cu, 0xdfa0041au, 0x81d00a2du},
        {0x80000000u, 0x40000000u, 0x20000000u, 0x30000000u, 0x58000000u, 0xac000000u, 0x96000000u, 0x2b000000u, 0xd4800000u, 0x09400000u, 0xe2a00000u, 0x52500000u, 0x4e280000u, 0xc71c0000u, 0x629e0000u, 0x12670000u, 0x6e138000u, 0xf731c000u, 0x3a98a000u, 0xbe449000u, 0xf83b8800u, 0xdc2dc400u, 0xee06a200u, 0xb7239300u, 0x1aa80d80u, 0x8e5c0ec0u, 0xa03e0b60u, 0x703701b0u, 0x783b88c8u, 0x9c2dca54u, 0xce06a74au, 0x87239795u},
        {0x80000000u, 0xc0000000u, 0xa0000000u, 0x50000000u, 0xf8000000u, 0x8c000000u, 0xe2000000u, 0x33000000u, 0x0f800000u, 0x21400000u, 0x95a00000u, 0x5e700000u, 0xd8080000u, 0x1c240000u, 0xba160000u, 0xef370000u, 0x15868000u, 0x9e6fc000u, 0x781b6000u, 0x4c349000u, 0x420e8800u, 0x630bcc00u, 0xf7ad6a00u, 0xad739500u, 0x77800780u, 0x6d4004c0u, 0xd7a00420u, 0x3d700630u, 0x2f880f78u, 0xb1640ad4u, 0xcdb6077au, 0x824706d7u},
        {0x80000000u, 0xc0000000u, 0x60000000u, 0x90000000u, 0x38000000u, 0xc4000000u, 0x42000000u, 0xa3000000u, 0xf1800000u, 0xaa400000u, 0xfce00000u, 0x85100000u, 0xe0080000u, 0x500c0000u, 0x58060000u, 0x54090000u, 0x7a038000u, 0x670c4000u, 0xb3842000u, 0x094a3000u, 0x0d6f1800u, 0x2f5aa400u, 0x1ce7ce00u, 0xd5145100u, 0xb8000080u, 0x040000c0u, 0x22000060u, 0x33000090u, 0xc9800038u, 0x6e4000c4u, 0xbee00042u, 0x261000a3u},
        {0x80000000u, 0x40000000u, 0x20000000u, 0xf0000000u, 0xa8000000u, 0x54000000u, 0x9a000000u, 0x9d000000u, 0x1e800000u, 0x5cc00000u, 0x7d200000u, 0x8d100000u, 0x24880000u, 0x71c40000u, 0xeba20000u, 0x75df0000u, 0x6ba28000u, 0x35d14000u, 0x4ba3a000u, 0xc5d2d000u, 0xe3a16800u, 0x91db8c00u, 0x79aef200u, 0x0cdf4100u, 0x672a8080u, 0x50154040u, 0x1a01a020u, 0xdd0dd0f0u, 0x3e83e8a8u, 0xaccacc54u, 0xd52d529au, 0xd91d919du},
        {0x80000000u, 0xc0000000u, 0x20000000u, 0xd0000000u, 0xd8000000u, 0xc4000000u, 0x46000000u, 0x85000000u, 0xa5800000u, 0x76c00000u, 0xada00000u, 0x6ab00000u, 0x2da80000u, 0xaabc0000u, 0x0daa0000u, 0x7ab10000u, 0xd5a78000u, 0xbebd4000u, 0x93a3e000u, 0x3bb51000u, 0x3629b800u, 0x4d727c00u, 0x9b836200u, 0x27c4d700u, 0xb629b880u, 0x8d727cc0u, 0xbb836220u, 0xf7c4d7d0u, 0x6e29b858u, 0x49727c04u, 0xfd836266u, 0x72c4d755u},
    };
    return v[dim][bit];
}

/* Working state of one check (internal). */
typedef struct isval_i_ctx {
    const isval_config *c;
    int n, m, np;
    double eps, h, sqrt_m;
    double p[ISVAL_MAX_DIM];
    float pf[ISVAL_MAX_DIM];
} isval_i_ctx;

/* x = T(u); u and x hold ISVAL_MAX_DIM entries (u zero past n).  Fixed-length loops:
 * an output the sampler forgets to write stays NaN (NONFINITE). */
static inline void isval_i_eval(const isval_i_ctx *k, const double *u, double *x)
{
    int i;
    if (k->c->precision == ISVAL_FLOAT) {
        float uf[ISVAL_MAX_DIM] = {0.0f}, xf[ISVAL_MAX_DIM];
        for (i = 0; i < k->n; ++i) uf[i] = (float)u[i];
        for (i = 0; i < k->m; ++i) xf[i] = (float)NAN;
        k->c->sample_f(uf, k->pf, xf);
        for (i = 0; i < k->m; ++i) x[i] = (double)xf[i];
    } else {
        for (i = 0; i < ISVAL_MAX_DIM; ++i) x[i] = NAN;
        k->c->sample(u, k->p, x);
    }
}

static inline double isval_i_pdf(const isval_i_ctx *k, const double *x)
{
    int i;
    if (k->c->precision == ISVAL_FLOAT) {
        float xf[ISVAL_MAX_DIM];
        for (i = 0; i < ISVAL_MAX_DIM; ++i) xf[i] = (i < k->m) ? (float)x[i] : 0.0f;
        return (double)k->c->pdf_f(xf, k->pf);
    }
    return k->c->pdf(x, k->p);
}

/* Determinant of the leading s x s block of a (destroyed), partial pivoting. */
static inline double isval_i_det(double a[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int s)
{
    double det = 1.0;
    int i, j, r;
    for (j = 0; j < s; ++j) {
        int piv = j;
        for (i = j + 1; i < s; ++i)
            if (fabs(a[i][j]) > fabs(a[piv][j])) piv = i;
        if (a[piv][j] == 0.0) return 0.0;
        if (piv != j) {
            for (r = 0; r < s; ++r) {
                double t = a[j][r];
                a[j][r] = a[piv][r];
                a[piv][r] = t;
            }
            det = -det;
        }
        det *= a[j][j];
        for (i = j + 1; i < s; ++i) {
            double f = a[i][j] / a[j][j];
            for (r = j; r < s; ++r) a[i][r] -= f * a[j][r];
        }
    }
    return det;
}

/* vol = |det J| (m == number of columns) or sqrt(det(J^T J)) of the columns of the
 * m x n matrix J[i][k] = dT_i/du_k, leaving out column `skip` (-1: none); 1 if no
 * column is left. */
static inline double isval_i_vol(double J[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int m, int n, int skip)
{
    double a[ISVAL_MAX_DIM][ISVAL_MAX_DIM];
    int cols[ISVAL_MAX_DIM], nc = 0, i, k, l;
    if (n == 2 && skip < 0) { /* closed forms for the common n = 2 */
        double g11 = 0.0, g12 = 0.0, g22 = 0.0, g;
        if (m == 2) return fabs(J[0][0] * J[1][1] - J[0][1] * J[1][0]);
        for (i = 0; i < m; ++i) {
            g11 += J[i][0] * J[i][0];
            g12 += J[i][0] * J[i][1];
            g22 += J[i][1] * J[i][1];
        }
        g = g11 * g22 - g12 * g12;
        if (g != g) return g;
        return g > 0.0 ? sqrt(g) : 0.0;
    }
    if (skip >= 0 && n <= 2) { /* n - 1 columns left: none (vol 1) or one (its length) */
        double g = 0.0;
        if (n == 1) return 1.0;
        l = 1 - skip;
        if (m == 1) return fabs(J[0][l]);
        for (i = 0; i < m; ++i) g += J[i][l] * J[i][l];
        if (g != g) return g;
        return g > 0.0 ? sqrt(g) : 0.0;
    }
    for (k = 0; k < n; ++k)
        if (k != skip) cols[nc++] = k;
    if (nc == 0) return 1.0;
    if (m == nc) {
        for (i = 0; i < m; ++i)
            for (k = 0; k < nc; ++k) a[i][k] = J[i][cols[k]];
        return fabs(isval_i_det(a, nc));
    }
    for (k = 0; k < nc; ++k)
        for (l = 0; l < nc; ++l) {
            double g = 0.0;
            for (i = 0; i < m; ++i) g += J[i][cols[k]] * J[i][cols[l]];
            a[k][l] = g;
        }
    {
        double g = isval_i_det(a, nc);
        if (g != g) return g;
        return g > 0.0 ? sqrt(g) : 0.0;
    }
}

/* max(1, sigma_max/sigma_min) of the m x n matrix J (one-sided Jacobi SVD);
 * HUGE_VAL if sigma_min == 0. */
static inline double isval_i_cond(double J[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int m, int n)
{
    double a[ISVAL_MAX_DIM][ISVAL_MAX_DIM], smax = 0.0, smin = HUGE_VAL, kappa;
    int i, p, q, sweep;
    if (n <= 1) return 1.0;
    if (n == 2) { /* sigma_max^2 = largest eigenvalue of J^T J, sigma_max*sigma_min = vol */
        double g11 = 0.0, g12 = 0.0, g22 = 0.0, tr, det, disc, lmax;
        for (i = 0; i < m; ++i) {
            g11 += J[i][0] * J[i][0];
            g12 += J[i][0] * J[i][1];
            g22 += J[i][1] * J[i][1];
        }
        tr = g11 + g22;
        det = (m == 2) ? (J[0][0] * J[1][1] - J[0][1] * J[1][0]) : 0.0;
        det = (m == 2) ? det * det : g11 * g22 - g12 * g12;
        if (det != det || tr != tr) return NAN;
        if (!(det > 0.0)) return HUGE_VAL;
        disc = tr * tr - 4.0 * det;
        lmax = 0.5 * (tr + sqrt(disc > 0.0 ? disc : 0.0));
        kappa = lmax / sqrt(det);
        return kappa > 1.0 ? kappa : 1.0;
    }
    for (i = 0; i < m; ++i)
        for (p = 0; p < n; ++p) a[i][p] = J[i][p];
    for (sweep = 0; sweep < 60; ++sweep) {
        int rotated = 0;
        for (p = 0; p < n - 1; ++p)
            for (q = p + 1; q < n; ++q) {
                double al = 0.0, be = 0.0, ga = 0.0, zeta, t, c, s;
                for (i = 0; i < m; ++i) {
                    al += a[i][p] * a[i][p];
                    be += a[i][q] * a[i][q];
                    ga += a[i][p] * a[i][q];
                }
                if (ga == 0.0 || fabs(ga) <= 1e-15 * sqrt(al * be)) continue;
                rotated = 1;
                zeta = (be - al) / (2.0 * ga);
                t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                c = 1.0 / sqrt(1.0 + t * t);
                s = c * t;
                for (i = 0; i < m; ++i) {
                    double ap = a[i][p], aq = a[i][q];
                    a[i][p] = c * ap - s * aq;
                    a[i][q] = s * ap + c * aq;
                }
            }
        if (!rotated) break;
    }
    for (p = 0; p < n; ++p) {
        double s2 = 0.0, sv;
        for (i = 0; i < m; ++i) s2 += a[i][p] * a[i][p];
        sv = sqrt(s2);
        if (sv > smax) smax = sv;
        if (sv < smin) smin = sv;
    }
    if (!(smin > 0.0)) return (smin == 0.0) ? HUGE_VAL : NAN;
    kappa = smax / smin;
    return kappa > 1.0 ? kappa : 1.0;
}

/* vol(J) and *kappa = max(1, cond J) together; for n = 2 from one Gram matrix
 * (the same values as isval_i_vol(J, m, 2, -1) and isval_i_cond). */
static inline double isval_i_vol_cond(double J[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int m, int n,
                                      double *kappa)
{
    double g11 = 0.0, g12 = 0.0, g22 = 0.0, g, tr, det, disc, lmax, vol;
    int i;
    if (n != 2) {
        *kappa = isval_i_cond(J, m, n);
        return isval_i_vol(J, m, n, -1);
    }
    for (i = 0; i < m; ++i) {
        g11 += J[i][0] * J[i][0];
        g12 += J[i][0] * J[i][1];
        g22 += J[i][1] * J[i][1];
    }
    if (m == 2) {
        det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
        vol = fabs(det);
        det = det * det;
    } else {
        g = g11 * g22 - g12 * g12;
        vol = (g != g) ? g : g > 0.0 ? sqrt(g) : 0.0;
        det = g;
    }
    tr = g11 + g22;
    if (det != det || tr != tr) {
        *kappa = NAN;
    } else if (!(det > 0.0)) {
        *kappa = HUGE_VAL;
    } else {
        disc = tr * tr - 4.0 * det;
        lmax = 0.5 * (tr + sqrt(disc > 0.0 ? disc : 0.0));
        *kappa = lmax / sqrt(det);
        if (!(*kappa > 1.0)) *kappa = 1.0;
    }
    return vol;
}

/* n = 2: jac_A (as isval_i_vol_cond), kj = kappa*jac_A and the vol of P (as
 * isval_i_vol) in one pass over the m rows.  kappa*jac_A = max(1, s_max/s_min) s_max s_min
 * = s_max^2 = lmax, the largest eigenvalue of A^T A, when A has full rank (no division);
 * else HUGE_VAL*jac_A or NaN as in isval_i_cond. */
static inline void isval_i_gram2(double A[ISVAL_MAX_DIM][ISVAL_MAX_DIM],
                                 double P[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int m, double *jA,
                                 double *kj, double *jP)
{
    double a11 = 0.0, a12 = 0.0, a22 = 0.0, p11 = 0.0, p12 = 0.0, p22 = 0.0, det, tr, gp;
    int i;
    for (i = 0; i < m; ++i) {
        a11 += A[i][0] * A[i][0];
        a12 += A[i][0] * A[i][1];
        a22 += A[i][1] * A[i][1];
        p11 += P[i][0] * P[i][0];
        p12 += P[i][0] * P[i][1];
        p22 += P[i][1] * P[i][1];
    }
    if (m == 2) {
        det = A[0][0] * A[1][1] - A[0][1] * A[1][0];
        *jA = fabs(det);
        det = det * det;
        *jP = fabs(P[0][0] * P[1][1] - P[0][1] * P[1][0]);
    } else {
        det = a11 * a22 - a12 * a12;
        *jA = (det != det) ? det : det > 0.0 ? sqrt(det) : 0.0;
        gp = p11 * p22 - p12 * p12;
        *jP = (gp != gp) ? gp : gp > 0.0 ? sqrt(gp) : 0.0;
    }
    tr = a11 + a22;
    if (det != det || tr != tr) {
        *kj = NAN;
    } else if (!(det > 0.0)) {
        *kj = HUGE_VAL * *jA;
    } else {
        const double disc = tr * tr - 4.0 * det;
        const double lmax = 0.5 * (tr + sqrt(disc > 0.0 ? disc : 0.0));
        *kj = lmax > *jA ? lmax : *jA;
    }
}

/* jac_A = vol(A), kj = kappa(A)*jac_A and jac_P = vol(P): the n = 2 single pass, else
 * the general routines (the same numbers, as the comment above explains). */
static inline void isval_i_jac_cond(double A[ISVAL_MAX_DIM][ISVAL_MAX_DIM],
                                    double P[ISVAL_MAX_DIM][ISVAL_MAX_DIM], int m, int n,
                                    double *jA, double *kj, double *jP)
{
    double kappa;
    if (n == 2) {
        isval_i_gram2(A, P, m, jA, kj, jP);
        return;
    }
    *jA = isval_i_vol_cond(A, m, n, &kappa);
    *kj = kappa * *jA;
    *jP = isval_i_vol(P, m, n, -1);
}

static inline double isval_i_norm(const double *v, int len)
{
    double s = 0.0;
    int i;
    for (i = 0; i < len; ++i) s += v[i] * v[i];
    return sqrt(s);
}

/* ||(I - V V^+) v||^2 for the central values v = T at (t/2, t, 2t, -t/2, -t, -2t, 0)
 * (V: polynomials of degree <= 4 at those nodes) = (q1.v)^2 + (q2.v)^2 with the
 * orthonormal basis q1, q2 of the orthogonal complement of V's columns. */
static inline double isval_i_rough2(const double *v)
{
    const double a = (-16.0 * v[0] + 10.0 * v[1] - v[2] + 16.0 * v[3] - 10.0 * v[4] + v[5]);
    const double b = (-64.0 * v[0] + 20.0 * v[1] - v[2] - 64.0 * v[3] + 20.0 * v[4] - v[5] +
                      90.0 * v[6]);
    return a * a * (1.0 / 714.0) + b * b * (1.0 / 17094.0);
}

/* Evaluate and classify one point at base step t (see the method at the top of this
 * file).  *disc_test gets the ISVAL_DISC_* test that fired for a DISCONTINUITY.
 * lazy = 1: a point that stage 1 finds clean is a PASS without the rest of the stencil
 * (*cheap = 1); lazy = 0 (the refinement pass): always the full stencil. */
static inline int isval_i_point(const isval_i_ctx *k, const double *u, double t, int lazy,
                                isval_point *pt, int *disc_test, int *cheap)
{
    static const double offc[6] = {0.5, 1.0, 2.0, -0.5, -1.0, -2.0};
    static const double offs[4] = {0.5, 1.0, 2.0, 4.0};
    /* ||weights of R(t)|| * t for the central stencil: sqrt(2 (4/3)^2 + 2 (1/6)^2) */
    const double rich_norm = sqrt(2.0 * (16.0 / 9.0) + 2.0 / 36.0);
    const int n = k->n, m = k->m;
    const double eps = k->eps, sqrt_m = k->sqrt_m;
    const double third = 1.0 / 3.0; /* Richardson weight (4 D(s/2) - D(s)) / 3 */
    /* 1/(2s) for s = t/2, t, 2t: exact (t is a power of two) */
    const double inv2s[3] = {1.0 / t, 0.5 / t, 0.25 / t};
    const double c23 = 2.0 / (3.0 * t); /* E+- = A +- (2/3) delta4 / t */
    /* S[a][slot][i]: central slots +t/2, +t, +2t, -t/2, -t, -2t; one-sided
     * sg*(t/2, t, 2t, 4t) */
    double S[ISVAL_MAX_DIM][6][ISVAL_MAX_DIM];
    double D[ISVAL_MAX_DIM][3][ISVAL_MAX_DIM]; /* D(t/2), D(t), D(2t) per axis */
    double JA[ISVAL_MAX_DIM][ISVAL_MAX_DIM], JB[ISVAL_MAX_DIM][ISVAL_MAX_DIM];
    double JF[ISVAL_MAX_DIM][ISVAL_MAX_DIM], JK[ISVAL_MAX_DIM][ISVAL_MAX_DIM];
    double JP[ISVAL_MAX_DIM][ISVAL_MAX_DIM], JM[ISVAL_MAX_DIM][ISVAL_MAX_DIM];
    double G[2][ISVAL_MAX_DIM]; /* diagonal probes T(u + t d), T(u + 2t d) */
    double x0[ISVAL_MAX_DIM], up[ISVAL_MAX_DIM], colnorm[ISVAL_MAX_DIM], side[ISVAL_MAX_DIM];
    double rough[ISVAL_MAX_DIM], kink2[ISVAL_MAX_DIM], far2[ISVAL_MAX_DIM], lev2[ISVAL_MAX_DIM];
    double pdf, w, pin, jA, jB, jF, jK, jP, jM, trunc, kj, s = 0.0, sumcol = 0.0, eta;
    double noise = 0.0, wp, est, err, tol, val, r, nu, pin_term;
    int i, a, j, clean;

    *cheap = 0;
    for (i = 0; i < ISVAL_MAX_DIM; ++i) up[i] = (i < n) ? u[i] : 0.0; /* no memcpy call */
    isval_i_eval(k, up, x0);
    pt->pdf = pt->weight = pt->p_in = pt->jac = pt->ratio = pt->residual = pt->tol = NAN;
    pt->score = HUGE_VAL;
    {
        double bad = 0.0;
        for (i = 0; i < m; ++i) { /* u, params: isval_i_fill() */
            pt->x[i] = x0[i];
            bad += x0[i] - x0[i];
            if (fabs(x0[i]) > s) s = fabs(x0[i]);
        }
        if (bad != 0.0) return pt->status = ISVAL_NONFINITE;
    }
    pdf = isval_i_pdf(k, x0);
    w = k->c->measure == ISVAL_DENSITY ? k->c->weight(x0, k->p) : 1.0;
    pin = k->c->p_in ? k->c->p_in(u, k->p) : 1.0;
    pt->pdf = pdf;
    pt->weight = w;
    pt->p_in = pin;
    if (!isval_i_finite(pdf) || !isval_i_finite(w) || !isval_i_finite(pin))
        return pt->status = ISVAL_NONFINITE;
    wp = fabs(w * pdf);
    pin_term = 64.0 * eps * (fabs(pin) > 1.0 ? fabs(pin) : 1.0) * (double)n;

    /* ---- stage 1: T at u +- t/2, u +- t (central axes) or u + sg*(t/2, t, 2t) (edge
     * axes): 4 or 3 calls per axis, enough for A = R(t) and E+- */
    for (a = 0; a < n; ++a) {
        const double ua = u[a];
        const double sg = (ua - 2.0 * t <= 0.0) ? 1.0 : (ua + 2.0 * t >= 1.0) ? -1.0 : 0.0;
        side[a] = sg;
        if (sg == 0.0) {
            up[a] = ua + 0.5 * t;
            isval_i_eval(k, up, S[a][0]);
            up[a] = ua + t;
            isval_i_eval(k, up, S[a][1]);
            up[a] = ua - 0.5 * t;
            isval_i_eval(k, up, S[a][3]);
            up[a] = ua - t;
            isval_i_eval(k, up, S[a][4]);
        } else {
            up[a] = ua + sg * 0.5 * t;
            isval_i_eval(k, up, S[a][0]);
            up[a] = ua + sg * t;
            isval_i_eval(k, up, S[a][1]);
            up[a] = ua + sg * 2.0 * t;
            isval_i_eval(k, up, S[a][2]);
        }
        up[a] = ua;
    }
    /* columns A, E+ (JP), E- (JM); finiteness and s = max |x| over the stage-1 values;
     * per axis ||delta4||^2 (kink) and ||far||^2 (jump) for the stage-1 tests */
    {
        double bad = 0.0;
        for (a = 0; a < n; ++a) {
            double c2 = 0.0, q2 = 0.0, r2 = 0.0, l2 = 0.0, sa = 0.0;
            if (side[a] == 0.0) {
                for (i = 0; i < m; ++i) {
                    const double f0 = x0[i], p1 = S[a][0][i], p2 = S[a][1][i];
                    const double m1 = S[a][3][i], m2 = S[a][4][i];
                    const double d0 = (p1 - m1) * inv2s[0], d1 = (p2 - m2) * inv2s[1];
                    const double q = p2 - 4.0 * p1 + 6.0 * f0 - 4.0 * m1 + m2; /* delta4 */
                    const double dl = q * c23, ac = (4.0 * d0 - d1) * third, fr = p2 - m2;
                    /* trees, not chains: s and bad are off the critical path */
                    const double s0 = isval_i_max(fabs(p1), fabs(p2));
                    const double s1 = isval_i_max(fabs(m1), fabs(m2));
                    sa = isval_i_max(sa, isval_i_max(s0, s1));
                    bad += ((p1 - p1) + (p2 - p2)) + ((m1 - m1) + (m2 - m2));
                    JA[i][a] = ac;
                    JP[i][a] = ac + dl;
                    c2 += ac * ac;
                    q2 += q * q;
                    r2 += fr * fr;
                    l2 += (d1 - d0) * (d1 - d0);
                }
            } else {
                const double sg = side[a];
                for (i = 0; i < m; ++i) {
                    const double f0 = x0[i], p1 = S[a][0][i], p2 = S[a][1][i], p3 = S[a][2][i];
                    const double d0 = sg * (-3.0 * f0 + 4.0 * p1 - p2) * inv2s[0];
                    const double d1 = sg * (-3.0 * f0 + 4.0 * p2 - p3) * inv2s[1];
                    const double ac = (4.0 * d0 - d1) * third, fr = p3 - f0;
                    sa = isval_i_max(sa, isval_i_max(fabs(p1), isval_i_max(fabs(p2), fabs(p3))));
                    bad += ((p1 - p1) + (p2 - p2)) + (p3 - p3);
                    JA[i][a] = ac;
                    JP[i][a] = d0;
                    c2 += ac * ac;
                    r2 += fr * fr;
                    l2 += (d1 - d0) * (d1 - d0);
                }
            }
            colnorm[a] = sqrt(c2);
            sumcol += colnorm[a];
            s = isval_i_max(s, sa);
            kink2[a] = q2;
            lev2[a] = l2;
            far2[a] = r2;
        }
        if (bad != 0.0) return pt->status = ISVAL_NONFINITE;
    }
    isval_i_jac_cond(JA, JP, m, n, &jA, &kj, &jP);
    val = jA * w * pdf;
    r = val - pin;
    pt->jac = jA;
    pt->ratio = pin == 1.0 ? val : val / pin;
    pt->residual = r;
    /* stage-1 tolerance: the full tol with trunc = |jac_A - jac_E+| (one of the five
     * terms of the full max), rough = 0 and s over the stage-1 points: a lower bound of
     * the full tol term by term */
    trunc = fabs(jA - jP);
    eta = 4.0 * eps * (s + sumcol) * inv2s[0];
    for (a = 0; a < n; ++a) /* n = 2: vol(J_A without column a) is the other column's norm */
        noise += (n == 2 ? colnorm[1 - a] : isval_i_vol(JA, m, n, a)) * sqrt_m * eta;
    est = wp * (trunc + 64.0 * eps * kj);
    err = est + wp * noise;
    tol = 8.0 * est + wp * noise + pin_term;
    clean = lazy && isval_i_finite(jA) && isval_i_finite(err) && pdf != 0.0 &&
            tol <= 1e-3 * fabs(pin) && fabs(r) <= tol;
    if (clean) { /* no kink or jump visible on the stage-1 stencil (squared norms) */
        nu = 1e3 * eps * s * inv2s[0];
        for (a = 0; a < n && clean; ++a) {
            double lim = 10.0 * colnorm[a] * 2.0 * t + 2.0 * t * nu;
            if (!(far2[a] <= lim * lim)) clean = 0;
            lim = 0.05 * colnorm[a] + nu;
            if (!(lev2[a] <= lim * lim)) clean = 0;
            lim *= t;
            if (side[a] == 0.0 && !(kink2[a] <= lim * lim)) clean = 0;
        }
    }
    if (clean) {
        *cheap = 1;
        pt->tol = tol;
        pt->score = fabs(r) / tol;
        return pt->status = ISVAL_PASS;
    }

    /* ---- stage 2: the rest of the stencil (-2t; sg*4t) and the diagonal probes */
    for (a = 0; a < n; ++a) {
        const int nslot = side[a] == 0.0 ? 2 : 1;
        for (j = 0; j < nslot; ++j) {
            const int slot = side[a] == 0.0 ? (j ? 5 : 2) : 3;
            up[a] = u[a] + (side[a] == 0.0 ? offc[slot] * t : side[a] * offs[slot] * t);
            isval_i_eval(k, up, S[a][slot]);
            for (i = 0; i < m; ++i) {
                const double v = S[a][slot][i];
                if (!isval_i_finite(v)) return pt->status = ISVAL_NONFINITE;
                if (fabs(v) > s) s = fabs(v);
            }
        }
        up[a] = u[a];
    }
    /* diagonal probes (n >= 2): d_k = sg_k on edge axes, +1 on central ones */
    if (n >= 2) {
        for (j = 0; j < 2; ++j) {
            for (a = 0; a < n; ++a) up[a] = u[a] + (j + 1.0) * t * (side[a] == 0.0 ? 1.0 : side[a]);
            isval_i_eval(k, up, G[j]);
            for (i = 0; i < m; ++i)
                if (!isval_i_finite(G[j][i])) return pt->status = ISVAL_NONFINITE;
        }
    }

    /* columns A = R(t), B = R(2t), F/K = one-sided Richardson from the right/left half;
     * rough = noise of A_k from what a degree-4 polynomial cannot fit (central axes) */
    sumcol = 0.0;
    for (a = 0; a < n; ++a) {
        const double sg = side[a];
        double rough2 = 0.0, c2 = 0.0;
        for (i = 0; i < m; ++i) {
            const double f0 = x0[i];
            if (sg == 0.0) {
                double d1, d2, vals[7];
                for (j = 0; j < 3; ++j)
                    D[a][j][i] = (S[a][j][i] - S[a][j + 3][i]) * inv2s[j];
                d1 = (-3.0 * f0 + 4.0 * S[a][0][i] - S[a][1][i]) * inv2s[0];
                d2 = (-3.0 * f0 + 4.0 * S[a][1][i] - S[a][2][i]) * inv2s[1];
                JF[i][a] = (4.0 * d1 - d2) * third;
                d1 = -(-3.0 * f0 + 4.0 * S[a][3][i] - S[a][4][i]) * inv2s[0];
                d2 = -(-3.0 * f0 + 4.0 * S[a][4][i] - S[a][5][i]) * inv2s[1];
                JK[i][a] = (4.0 * d1 - d2) * third;
                for (j = 0; j < 6; ++j) vals[j] = S[a][j][i];
                vals[6] = f0;
                rough2 += isval_i_rough2(vals);
                JA[i][a] = (4.0 * D[a][0][i] - D[a][1][i]) * third;
                d1 = (S[a][1][i] - 4.0 * S[a][0][i] + 6.0 * f0 - 4.0 * S[a][3][i] + S[a][4][i]) * c23;
                JP[i][a] = JA[i][a] + d1;
                JM[i][a] = JA[i][a] - d1;
            } else {
                for (j = 0; j < 3; ++j)
                    D[a][j][i] = sg * (-3.0 * f0 + 4.0 * S[a][j][i] - S[a][j + 1][i]) * inv2s[j];
                JF[i][a] = JK[i][a] = JP[i][a] = JM[i][a] = D[a][0][i];
                JA[i][a] = (4.0 * D[a][0][i] - D[a][1][i]) * third;
            }
            JB[i][a] = (4.0 * D[a][1][i] - D[a][2][i]) * third;
            c2 += JA[i][a] * JA[i][a];
        }
        rough[a] = sg == 0.0 ? sqrt(rough2 * 0.5) * rich_norm * inv2s[0] : 0.0;
        colnorm[a] = sqrt(c2);
        sumcol += colnorm[a];
    }

    /* error estimate and tolerance (kj = kappa*jac_A exactly as in stage 1) */
    isval_i_jac_cond(JA, JP, m, n, &jA, &kj, &jP);
    jB = isval_i_vol(JB, m, n, -1);
    jF = isval_i_vol(JF, m, n, -1);
    jK = isval_i_vol(JK, m, n, -1);
    jM = isval_i_vol(JM, m, n, -1);
    trunc = fabs(jA - jB);
    if (fabs(jA - jF) > trunc) trunc = fabs(jA - jF);
    if (fabs(jA - jK) > trunc) trunc = fabs(jA - jK);
    if (fabs(jA - jP) > trunc) trunc = fabs(jA - jP);
    if (fabs(jA - jM) > trunc) trunc = fabs(jA - jM);
    eta = 4.0 * eps * (s + sumcol) * inv2s[0];
    noise = 0.0;
    for (a = 0; a < n; ++a)
        noise += isval_i_vol(JA, m, n, a) * (sqrt_m * eta + 3.0 * rough[a]);
    est = wp * (trunc + 64.0 * eps * kj);
    err = est + wp * noise;
    tol = 8.0 * est + wp * noise + pin_term;
    val = jA * w * pdf;
    r = val - pin;
    pt->jac = jA;
    pt->ratio = pin == 1.0 ? val : val / pin;
    pt->residual = r;
    pt->tol = tol;
    if (!isval_i_finite(jA) || !isval_i_finite(err)) return pt->status = ISVAL_NONFINITE;
    if (pin == 0.0 && fabs(r) <= tol) return pt->status = ISVAL_NO_MASS;
    if (pdf == 0.0 && pin != 0.0) return pt->status = ISVAL_PDF_ZERO;
    pt->score = fabs(r) / tol;

    /* discontinuity tests */
    nu = 1e3 * eps * s * inv2s[0];
    for (a = 0; a < n; ++a) {
        double d01[ISVAL_MAX_DIM], d12[ISVAL_MAX_DIM], mix[ISVAL_MAX_DIM], fk[ISVAL_MAX_DIM];
        double far[ISVAL_MAX_DIM];
        for (i = 0; i < m; ++i) {
            d01[i] = D[a][1][i] - D[a][0][i];
            d12[i] = D[a][2][i] - D[a][1][i];
            mix[i] = D[a][2][i] - 5.0 * D[a][1][i] + 4.0 * D[a][0][i];
            fk[i] = JF[i][a] - JK[i][a];
            far[i] = side[a] == 0.0 ? S[a][2][i] - S[a][5][i] : S[a][3][i] - x0[i];
        }
        if (isval_i_norm(mix, m) >
            0.5 * (isval_i_norm(d12, m) + 4.0 * isval_i_norm(d01, m) + nu)) {
            *disc_test = ISVAL_DISC_LEVELS;
            return pt->status = ISVAL_DISCONTINUITY;
        }
        if (side[a] == 0.0 && isval_i_norm(fk, m) > 0.05 * colnorm[a] + nu) {
            *disc_test = ISVAL_DISC_ONESIDED;
            return pt->status = ISVAL_DISCONTINUITY;
        }
        if (isval_i_norm(far, m) > 10.0 * colnorm[a] * 4.0 * t + 4.0 * t * nu) {
            *disc_test = ISVAL_DISC_JUMP;
            return pt->status = ISVAL_DISCONTINUITY;
        }
    }
    if (n >= 2) {
        /* second differences along the diagonal d: e2 = 4 e1 + O(t^3) when smooth */
        double e1[ISVAL_MAX_DIM], e2[ISVAL_MAX_DIM], e21[ISVAL_MAX_DIM];
        for (i = 0; i < m; ++i) {
            double lin = 0.0;
            for (a = 0; a < n; ++a) lin += JA[i][a] * (side[a] == 0.0 ? 1.0 : side[a]);
            e1[i] = G[0][i] - x0[i] - t * lin;
            e2[i] = G[1][i] - x0[i] - 2.0 * t * lin;
            e21[i] = e2[i] - 4.0 * e1[i];
        }
        if (isval_i_norm(e21, m) >
            0.2 * (isval_i_norm(e2, m) + 4.0 * isval_i_norm(e1, m)) + nu * t) {
            *disc_test = ISVAL_DISC_DIAG;
            return pt->status = ISVAL_DISCONTINUITY;
        }
    }
    if (pin != 0.0 && !(tol <= 0.05 * fabs(pin))) return pt->status = ISVAL_UNRESOLVED;
    if (!(fabs(r) <= tol)) return pt->status = ISVAL_FAIL;
    return pt->status = ISVAL_PASS;
}

/* Complete a point for the report: u, params and zeros past n, n_params, m. */
static inline void isval_i_fill(const isval_i_ctx *k, const double *u, isval_point *pt)
{
    int i;
    for (i = 0; i < ISVAL_MAX_DIM; ++i) {
        pt->u[i] = (i < k->n) ? u[i] : 0.0;
        pt->params[i] = (i < k->np) ? k->p[i] : 0.0;
        if (i >= k->m) pt->x[i] = 0.0;
    }
}

/* Insert p (at u) into list (sorted by score, largest first, earlier index wins ties). */
static inline void isval_i_rank(const isval_i_ctx *k, const double *u, isval_point *list,
                                int *count, int cap, const isval_point *p)
{
    int j;
    if (cap <= 0) return;
    if (*count < cap) {
        j = (*count)++;
    } else if (p->score > list[cap - 1].score) {
        j = cap - 1;
    } else {
        return;
    }
    while (j > 0 && p->score > list[j - 1].score) {
        list[j] = list[j - 1];
        --j;
    }
    list[j] = *p;
    isval_i_fill(k, u, &list[j]);
}

/* NULL if the config is usable, else what is wrong with it. */
static inline const char *isval_i_validate(const isval_config *c)
{
    int j;
    if (c->n < 1 || c->n > ISVAL_MAX_DIM) return "n must be in 1..8";
    if (c->m < c->n || c->m > ISVAL_MAX_DIM) return "m must be in n..8";
    if (c->n_params < 0 || c->n_params > ISVAL_MAX_DIM)
        return "n_params must be in 0..8";
    if (c->n + c->n_params > ISVAL_MAX_QMC_DIM)
        return "n + n_params must be <= 16 (Sobol table)";
    if (c->n_params > 0 && (!c->param_lo || !c->param_hi))
        return "param_lo/param_hi required when n_params > 0";
    for (j = 0; j < c->n_params; ++j)
        if (!isval_i_finite(c->param_lo[j]) || !isval_i_finite(c->param_hi[j]) ||
            !(c->param_lo[j] <= c->param_hi[j]))
            return "each param range needs finite lo <= hi";
    if (c->measure < ISVAL_LEBESGUE || c->measure > ISVAL_DENSITY)
        return "unknown measure kind";
    if (c->measure == ISVAL_LEBESGUE && c->m != c->n)
        return "lebesgue measure needs m == n (use ISVAL_SURFACE)";
    if (c->measure == ISVAL_SURFACE && c->m == c->n)
        return "surface measure needs m > n (use ISVAL_LEBESGUE)";
    if (c->measure == ISVAL_DENSITY && !c->weight)
        return "ISVAL_DENSITY needs a weight function";
    if (c->precision != ISVAL_DOUBLE && c->precision != ISVAL_FLOAT)
        return "precision must be ISVAL_DOUBLE or ISVAL_FLOAT";
    if (c->precision == ISVAL_DOUBLE && (!c->sample || !c->pdf))
        return "double precision needs sample and pdf";
    if (c->precision == ISVAL_FLOAT && (!c->sample_f || !c->pdf_f))
        return "float precision needs sample_f and pdf_f";
    if (c->points < 1 || (double)c->points > ISVAL_MAX_POINTS)
        return "points must be in 1..2^32-1";
    if (c->bins < 1 || c->bins > ISVAL_MAX_BINS) return "bins must be in 1..8";
    if (c->worst < 0 || c->worst > ISVAL_MAX_WORST)
        return "worst must be in 0..16";
    if (c->edges < ISVAL_EDGES_OFF || c->edges > ISVAL_EDGES_ALL)
        return "edges must be ISVAL_EDGES_OFF, _GRID or _ALL";
    return NULL;
}

/* Copy a display name, replacing characters that would break the JSON output. */
static inline void isval_i_name(char *dst, size_t size, const char *src)
{
    size_t j = 0;
    for (; src[j] && j + 1 < size; ++j) {
        const char ch = src[j];
        dst[j] = (ch == '"' || ch == '\\' || (unsigned char)ch < 32) ? '_' : ch;
    }
    dst[j] = '\0';
}

static inline void isval_i_count_cell(isval_cell *ce, int status)
{
    ce->count++;
    ce->failing += status == ISVAL_FAIL || status == ISVAL_PDF_ZERO || status == ISVAL_NONFINITE;
    ce->discontinuity += status == ISVAL_DISCONTINUITY;
    ce->unresolved += status == ISVAL_UNRESOLVED;
}

static inline void isval_i_setup(const isval_config *c, isval_i_ctx *k)
{
    int d;
    k->c = c;
    k->n = c->n;
    k->m = c->m;
    k->np = c->n_params;
    k->sqrt_m = sqrt((double)c->m);
    /* h = 2^floor(log2(eps^(1/5))), clamped to 1/64 in float */
    if (c->precision == ISVAL_FLOAT) {
        k->eps = 1.1920928955078125e-07; /* 2^-23 */
        k->h = 1.0 / 64.0;
    } else {
        k->eps = 2.220446049250313e-16; /* 2^-52 */
        k->h = 1.0 / 2048.0;
    }
    for (d = 0; d < ISVAL_MAX_DIM; ++d) {
        k->p[d] = 0.0;
        k->pf[d] = 0.0f;
    }
}

/* Classify at t = h; a DISCONTINUITY or UNRESOLVED point, or a NONFINITE one whose
 * sample and pdf are finite (non-finite on the stencil only), is redone at t = h/4 and
 * the refined class taken when it is PASS, FAIL, NONFINITE or PDF_ZERO.  *cheap: the
 * class taken came from stage 1. */
static inline int isval_i_classify(const isval_i_ctx *k, const double *u, isval_point *pt,
                                   int *disc_test, int *refined, int *cheap)
{
    int status = isval_i_point(k, u, k->h, 1, pt, disc_test, cheap);
    *refined = 0;
    if (status == ISVAL_DISCONTINUITY || status == ISVAL_UNRESOLVED ||
        (status == ISVAL_NONFINITE && isval_i_finite(pt->pdf))) {
        isval_point fine;
        int fine_test = -1, fine_cheap = 0;
        const int fs = isval_i_point(k, u, k->h / 4.0, 0, &fine, &fine_test, &fine_cheap);
        if (fs != ISVAL_DISCONTINUITY && fs != ISVAL_UNRESOLVED) {
            *pt = fine;
            *refined = 1;
            *cheap = fine_cheap;
            return fs;
        }
    }
    return status;
}

/* Classify the single point (u, params) exactly as isval_check() would: u is first
 * rounded to the 2^-24 grid (clamped into [2^-24, 1 - 2^-24]), params are rounded
 * to float in float mode.  Returns the status (or -1 for a bad config, with
 * out->status = -1); *out gets the point's values (index 0).  Ignores points,
 * seed, bins and worst. */
static inline int isval_check_point(const isval_config *c, const double *u,
                                    const double *params, isval_point *out)
{
    isval_i_ctx k;
    double ug[ISVAL_MAX_DIM];
    int d, disc_test = -1, refined = 0, cheap = 0, status;
    memset(out, 0, sizeof *out);
    out->status = -1;
    if (isval_i_validate(c)) return -1;
    isval_i_setup(c, &k);
    for (d = 0; d < c->n; ++d) {
        double g = floor(u[d] * 16777216.0 + 0.5);
        if (!(g >= 1.0)) g = 1.0;
        if (g > 16777215.0) g = 16777215.0;
        ug[d] = g * (1.0 / 16777216.0);
    }
    for (d = 0; d < c->n_params; ++d) {
        k.pf[d] = (float)params[d];
        k.p[d] = (c->precision == ISVAL_FLOAT) ? (double)k.pf[d] : params[d];
    }
    status = isval_i_classify(&k, ug, out, &disc_test, &refined, &cheap);
    isval_i_fill(&k, ug, out);
    out->index = 0;
    return status;
}

/* ---------------------------------------------------------------- edge probes */

/* The precision model of res->precision (precision.Tolerance, the same formulas). */
static inline void isval_i_model(const isval_i_ctx *k, isval_result *res)
{
    const int fl = k->c->precision == ISVAL_FLOAT;
    res->rtol = 8.0 * sqrt(k->eps);
    res->underflow_floor = 64.0 * (fl ? ISVAL_TINY_FLOAT : ISVAL_TINY_DOUBLE) / k->eps;
    res->support_band = 64.0 * k->eps;
    res->edge_bound = 8.0 * sqrt(k->eps);
    res->edge_probe_high = fl ? ISVAL_U_HI_FLOAT : ISVAL_U_HI_DOUBLE;
}

/* The support margin at x; NaN counts as -inf (outside). */
static inline double isval_i_margin(const isval_config *c, const double *x, const double *p)
{
    const double g = c->support(x, p);
    return (g == g) ? g : -HUGE_VAL;
}

/* cond = max over 2 sign vectors (splitmix from the seed) of |g(T_ref(u(1+eps s)), p(1+eps r))
 * - g(T_ref(u), p)|, u clamped to [0, U_HI]; 0 where non-finite or without a reference. */
static inline double isval_i_margin_cond(const isval_i_ctx *k, const isval_result *res,
                                         const double *u)
{
    const isval_config *c = k->c;
    double xr[ISVAL_MAX_DIM], ur[ISVAL_MAX_DIM], pr[ISVAL_MAX_DIM], g0, out = 0.0;
    uint64_t state = (uint64_t)c->seed + 11u;
    int r, d;
    if (!c->reference || !c->support) return 0.0;
    for (d = 0; d < ISVAL_MAX_DIM; ++d) xr[d] = NAN;
    c->reference(u, k->p, xr);
    g0 = c->support(xr, k->p);
    if (!isval_i_finite(g0)) return 0.0;
    for (r = 0; r < 2; ++r) {
        double g;
        for (d = 0; d < ISVAL_MAX_DIM; ++d) {
            const uint64_t w = isval_i_splitmix(&state);
            const double su = (w & 1u) ? 1.0 : -1.0, sp = (w & 2u) ? 1.0 : -1.0;
            double v = (d < k->n) ? u[d] * (1.0 + k->eps * su) : 0.0;
            if (v < 0.0) v = 0.0;
            if (v > res->edge_probe_high) v = res->edge_probe_high;
            ur[d] = v;
            pr[d] = (d < k->np) ? k->p[d] * (1.0 + k->eps * sp) : 0.0;
            xr[d] = NAN;
        }
        c->reference(ur, pr, xr);
        g = c->support(xr, pr);
        if (isval_i_finite(g) && fabs(g - g0) > out) out = fabs(g - g0);
    }
    return out;
}

/* Record an edge finding (the first failures; the largest warnings, largest first). */
static inline void isval_i_edge_note(const isval_i_ctx *k, isval_result *res, int cap, int kind,
                                     const double *u, const double *x, double f, double dist,
                                     double bound)
{
    isval_edge_point e;
    int d, j;
    memset(&e, 0, sizeof e);
    e.kind = kind;
    for (d = 0; d < ISVAL_MAX_DIM; ++d) {
        e.u[d] = (d < k->n) ? u[d] : 0.0;
        e.params[d] = (d < k->np) ? k->p[d] : 0.0;
        e.x[d] = (d < k->m) ? x[d] : 0.0;
    }
    e.pdf = f;
    e.distance = dist;
    e.bound = bound;
    res->edge_counts[kind]++;
    if (kind != ISVAL_EDGE_WARNING) {
        if (res->n_edge_fail < cap) res->edge_fail[res->n_edge_fail++] = e;
        return;
    }
    if (dist > res->edge_max_distance) res->edge_max_distance = dist;
    if (cap <= 0) return;
    if (res->n_edge_warn < cap) {
        j = res->n_edge_warn++;
    } else if (dist > res->edge_warn[cap - 1].distance) {
        j = cap - 1;
    } else {
        return;
    }
    while (j > 0 && dist > res->edge_warn[j - 1].distance) {
        res->edge_warn[j] = res->edge_warn[j - 1];
        --j;
    }
    res->edge_warn[j] = e;
}

/* One probe at u (params in k): the classes of the method comment. */
static inline void isval_i_edge_probe(const isval_i_ctx *k, isval_result *res, const double *u)
{
    const isval_config *c = k->c;
    const int cap = c->worst > 0 ? c->worst : 1;
    double x[ISVAL_MAX_DIM], f;
    int j, fin = 1;
    res->edge_probes++;
    isval_i_eval(k, u, x);
    for (j = 0; j < k->m; ++j) fin &= isval_i_finite(x[j]);
    if (!fin) {
        if (c->reference) {
            double xr[ISVAL_MAX_DIM];
            int rfin = 1;
            for (j = 0; j < ISVAL_MAX_DIM; ++j) xr[j] = NAN;
            c->reference(u, k->p, xr);
            for (j = 0; j < k->m; ++j) rfin &= isval_i_finite(xr[j]);
            if (!rfin) {
                res->edge_skipped++;
                return;
            }
        }
        res->edge_failing++;
        isval_i_edge_note(k, res, cap, ISVAL_EDGE_NONFINITE_SAMPLE, u, x, NAN, 0.0, 0.0);
        return;
    }
    f = isval_i_pdf(k, x);
    if (!isval_i_finite(f) || f < 0.0) {
        res->edge_failing++;
        isval_i_edge_note(k, res, cap, isval_i_finite(f) ? ISVAL_EDGE_NEGATIVE_PDF : ISVAL_EDGE_NONFINITE_PDF,
                          u, x, f, 0.0, 0.0);
        return;
    }
    if (c->support) {
        const double g = isval_i_margin(c, x, k->p);
        if (g < -res->support_band) {
            const double bound = res->support_band + ISVAL_COND_C * isval_i_margin_cond(k, res, u);
            if (g < -bound) {
                if (g >= -isval_i_max(res->edge_bound, bound)) {
                    isval_i_edge_note(k, res, cap, ISVAL_EDGE_WARNING, u, x, f, -g, bound);
                } else {
                    res->edge_failing++;
                    isval_i_edge_note(k, res, cap, ISVAL_EDGE_OUTSIDE_SUPPORT, u, x, f, -g, bound);
                }
            }
        }
    }
}

/* Probes u_k in {0, 1/8, ..., 7/8, U_HI} (levels 9), {0, 1/2, U_HI} (levels 3) or {0, U_HI}
 * (levels 2) with at least one u_k in {0, U_HI}, at the params in k. */
static inline void isval_i_edge_cube(const isval_i_ctx *k, isval_result *res, int levels)
{
    double lv[9], u[ISVAL_MAX_DIM];
    long idx, total = 1;
    int d;
    lv[0] = 0.0;
    lv[1] = res->edge_probe_high;
    for (d = 2; d < 9; ++d) lv[d] = levels == 3 ? 0.5 : 0.125 * (double)(d - 1);
    for (d = 0; d < k->n; ++d) total *= levels;
    for (idx = 0; idx < total; ++idx) {
        long r = idx;
        int at_edge = 0;
        for (d = 0; d < ISVAL_MAX_DIM; ++d) u[d] = 0.0;
        for (d = 0; d < k->n; ++d) {
            const int l = (int)(r % levels);
            r /= levels;
            u[d] = lv[l];
            at_edge |= l < 2;
        }
        if (at_edge) isval_i_edge_probe(k, res, u);
    }
}

/* Set the params in k (rounded to float in float mode). */
static inline void isval_i_set_params(isval_i_ctx *k, const double *p)
{
    int d;
    for (d = 0; d < k->np; ++d) {
        k->pf[d] = (float)p[d];
        k->p[d] = (k->c->precision == ISVAL_FLOAT) ? (double)k->pf[d] : p[d];
    }
}

/* The grid probes of check-impl (impl._edge_points): u_k in {0, 1/8, ..., 7/8, U_HI} (n <= 3;
 * {0, 1/2, U_HI} for n > 3), one or more at an edge, at the params' {lo, centre, hi}^n_params
 * grid (n_params <= 2; else the lo corner, the hi corner and the centre). */
static inline void isval_i_edges_grid(isval_i_ctx *k, isval_result *res)
{
    const isval_config *c = k->c;
    const int levels = k->n <= 3 ? 9 : 3;
    double p[ISVAL_MAX_DIM];
    int d, g, total = 1;
    if (k->np <= 2) {
        for (d = 0; d < k->np; ++d) total *= 3;
        for (g = 0; g < total; ++g) {
            int r = g;
            for (d = 0; d < k->np; ++d) {
                const int l = r % 3;
                r /= 3;
                p[d] = l == 0 ? c->param_lo[d] : l == 2 ? c->param_hi[d]
                                                        : 0.5 * (c->param_lo[d] + c->param_hi[d]);
            }
            isval_i_set_params(k, p);
            isval_i_edge_cube(k, res, levels);
        }
        return;
    }
    for (g = 0; g < 3; ++g) {
        for (d = 0; d < k->np; ++d)
            p[d] = g == 0 ? c->param_lo[d] : g == 1 ? c->param_hi[d]
                                                    : 0.5 * (c->param_lo[d] + c->param_hi[d]);
        isval_i_set_params(k, p);
        isval_i_edge_cube(k, res, levels);
    }
}

/* Append prefix, the n values of v ("%.*g" with `digits`, separated by ", ") and ")" to buf
   at *used, truncating at size; -1 on an encoding error. */
static inline int isval_i_put_vec(char *buf, size_t size, size_t *used, const char *prefix,
                                  const double *v, int n, int digits)
{
    int d, w;
    if (*used < size) {
        w = snprintf(buf + *used, size - *used, "%s", prefix);
        *used += w > 0 ? (size_t)w : 0;
    }
    for (d = 0; d < n && *used < size; ++d) {
        w = snprintf(buf + *used, size - *used, "%s%.*g", d ? ", " : "", digits, v[d]);
        if (w < 0) return -1;
        *used += (size_t)w;
    }
    if (*used < size) {
        w = snprintf(buf + *used, size - *used, ")");
        *used += w > 0 ? (size_t)w : 0;
    }
    return 0;
}

/* The verdict's edge part of the message: "" when nothing to say. */
static inline void isval_i_edge_message(const isval_result *res, char *buf, size_t size)
{
    buf[0] = '\0';
    if (res->edge_failing > 0) {
        const isval_edge_point *e = &res->edge_fail[0];
        size_t used;
        int w;
        w = snprintf(buf, size, "%ld of %ld edge probes fail (first: %s at u=", res->edge_failing,
                     res->edge_probes, isval_edge_kind_name(e->kind));
        used = w > 0 ? (size_t)w : 0;
        if (isval_i_put_vec(buf, size, &used, "(", e->u, res->n, 17) != 0)
            return;
        if (res->n_params > 0 &&
            isval_i_put_vec(buf, size, &used, " params=(", e->params, res->n_params, 9) != 0)
            return;
        if (e->kind == ISVAL_EDGE_OUTSIDE_SUPPORT && used < size)
            snprintf(buf + used, size - used, ", distance %.3g > edge bound %.3g)", e->distance,
                     isval_i_max(res->edge_bound, e->bound));
        else if (used < size)
            snprintf(buf + used, size - used, ")");
    } else if (res->edge_counts[ISVAL_EDGE_WARNING] > 0) {
        snprintf(buf, size, "warning: %ld edge sample(s) just off the support (max distance %.3g <= "
                            "edge bound %.3g)",
                 res->edge_counts[ISVAL_EDGE_WARNING], res->edge_max_distance, res->edge_bound);
    }
}

/* Validate c and fill the evidence part of *res (0), or an ERROR result (1). */
static inline int isval_i_begin(const isval_config *c, isval_i_ctx *k, isval_result *res)
{
    const char *bad;
    int d;
    memset(res, 0, sizeof *res);
    isval_i_name(res->name, sizeof res->name, c->name ? c->name : "sampler");
    bad = isval_i_validate(c);
    if (bad) {
        res->verdict = ISVAL_VERDICT_ERROR;
        snprintf(res->message, sizeof res->message, "config error: %s", bad);
        return 1;
    }
    isval_i_setup(c, k);
    res->n = c->n;
    res->m = c->m;
    res->n_params = c->n_params;
    res->measure = c->measure;
    res->precision = c->precision;
    res->bins = c->bins;
    res->points = c->points;
    res->seed = c->seed;
    res->eps = k->eps;
    res->h = k->h;
    isval_i_model(k, res);
    res->edges = c->edges;
    res->has_support = c->support != NULL;
    res->has_reference = c->reference != NULL;
    res->u_cells_joint = c->n <= 3;
    res->n_u_cells = 1;
    if (res->u_cells_joint)
        for (d = 0; d < c->n; ++d) res->n_u_cells *= c->bins;
    else
        res->n_u_cells = c->n * c->bins;
    res->n_p_cells = c->n_params * c->bins;
    for (d = 0; d < c->n; ++d) {
        char def[16];
        snprintf(def, sizeof def, "u%d", d + 1);
        isval_i_name(res->u_names[d], sizeof res->u_names[d],
                     (c->u_names && c->u_names[d]) ? c->u_names[d] : def);
    }
    for (d = 0; d < c->n_params; ++d) {
        char def[16];
        snprintf(def, sizeof def, "p%d", d + 1);
        res->param_lo[d] = c->param_lo[d];
        res->param_hi[d] = c->param_hi[d];
        isval_i_name(res->p_names[d], sizeof res->p_names[d],
                     (c->p_names && c->p_names[d]) ? c->p_names[d] : def);
    }
    return 0;
}

/* Run the check; fills *res and returns res->verdict. */
static inline int isval_check(const isval_config *c, isval_result *res)
{
    isval_i_ctx k;
    isval_point pt, passes[ISVAL_MAX_WORST];
    uint32_t x[ISVAL_MAX_QMC_DIM], shift[ISVAL_MAX_QMC_DIM];
    uint64_t state;
    double u[ISVAL_MAX_DIM], sum_abs = 0.0;
    int n_pass_list = 0, d, j, n_worst = 0;
    const int bins = c->bins;
    long i;
    char edge_msg[200];

    if (isval_i_begin(c, &k, res)) return res->verdict;
    state = (uint64_t)c->seed;
    for (d = 0; d < ISVAL_MAX_QMC_DIM; ++d) {
        x[d] = 0u;
        shift[d] = (uint32_t)(isval_i_splitmix(&state) >> 32);
    }
    for (i = 0; i < c->points; ++i) {
        int status, disc_test = -1, refined = 0, cheap = 0, bit = 0, cell = 0, stride = 1;
        const uint32_t bits_i = (uint32_t)i;
        for (d = 0; d < c->n; ++d) {
            /* round to the grid k*2^-24, k in [1, 2^24 - 1] */
            uint64_t g = ((uint64_t)(x[d] ^ shift[d]) + 128u) >> 8;
            if (g < 1u) g = 1u;
            if (g > 16777215u) g = 16777215u;
            u[d] = (double)g * (1.0 / 16777216.0);
        }
        for (d = 0; d < c->n_params; ++d) {
            const uint32_t sb = x[c->n + d] ^ shift[c->n + d];
            const double tt = ((double)sb + 0.5) * (1.0 / 4294967296.0);
            k.p[d] = c->param_lo[d] + (c->param_hi[d] - c->param_lo[d]) * tt;
            k.pf[d] = (float)k.p[d];
            if (c->precision == ISVAL_FLOAT) k.p[d] = (double)k.pf[d];
        }
        /* Gray-code step to the next Sobol point */
        while (bit < 31 && ((bits_i >> bit) & 1u)) ++bit;
        for (d = 0; d < c->n + c->n_params; ++d) x[d] ^= isval_i_sobol_v(d, bit);

        status = isval_i_classify(&k, u, &pt, &disc_test, &refined, &cheap);
        if (c->edges == ISVAL_EDGES_ALL && c->n_params > 0 && c->n <= 3)
            isval_i_edge_cube(&k, res, 2);   /* the corners at this point's params */
        res->refined += refined;
        res->cheap_pass += cheap;
        pt.index = i;
        res->counts[status]++;
        if (status == ISVAL_DISCONTINUITY && disc_test >= 0) res->disc_by_test[disc_test]++;

        /* localisation */
        for (d = 0; d < c->n; ++d) {
            int cu = (int)(u[d] * bins);
            if (cu > bins - 1) cu = bins - 1;
            if (res->u_cells_joint) {
                cell += cu * stride;
                stride *= bins;
            } else {
                isval_i_count_cell(&res->u_cells[d * bins + cu], status);
            }
        }
        if (res->u_cells_joint) isval_i_count_cell(&res->u_cells[cell], status);
        for (d = 0; d < c->n_params; ++d) {
            const double wdt = c->param_hi[d] - c->param_lo[d];
            int cp = wdt > 0.0 ? (int)((k.p[d] - c->param_lo[d]) / wdt * bins) : 0;
            if (cp < 0) cp = 0;
            if (cp > bins - 1) cp = bins - 1;
            isval_i_count_cell(&res->p_cells[d * bins + cp], status);
        }

        if (status == ISVAL_PASS || status == ISVAL_FAIL) {
            const double ar = fabs(pt.residual);
            res->judged++;
            sum_abs += ar;
            if (ar > res->max_abs_residual) res->max_abs_residual = ar;
            if (pt.score > res->max_score) res->max_score = pt.score;
            if (status == ISVAL_PASS) {
                if (pt.score > res->max_pass_score) res->max_pass_score = pt.score;
                isval_i_rank(&k, u, passes, &n_pass_list, c->worst, &pt);
            }
        }
        if (status == ISVAL_FAIL || status == ISVAL_PDF_ZERO || status == ISVAL_NONFINITE) {
            if (!res->has_bbox) {
                for (d = 0; d < c->n; ++d) res->bbox_u_lo[d] = res->bbox_u_hi[d] = u[d];
                for (d = 0; d < c->n_params; ++d) res->bbox_p_lo[d] = res->bbox_p_hi[d] = k.p[d];
                res->has_bbox = 1;
            }
            for (d = 0; d < c->n; ++d) {
                if (u[d] < res->bbox_u_lo[d]) res->bbox_u_lo[d] = u[d];
                if (u[d] > res->bbox_u_hi[d]) res->bbox_u_hi[d] = u[d];
            }
            for (d = 0; d < c->n_params; ++d) {
                if (k.p[d] < res->bbox_p_lo[d]) res->bbox_p_lo[d] = k.p[d];
                if (k.p[d] > res->bbox_p_hi[d]) res->bbox_p_hi[d] = k.p[d];
            }
            if (status != ISVAL_FAIL) pt.score = HUGE_VAL;
            isval_i_rank(&k, u, res->worst, &n_worst, c->worst, &pt);
        }
    }
    res->failing = res->counts[ISVAL_FAIL] + res->counts[ISVAL_PDF_ZERO] +
                   res->counts[ISVAL_NONFINITE];
    res->mean_abs_residual = res->judged ? sum_abs / (double)res->judged : 0.0;
    if (res->failing == 0) {
        for (j = 0; j < n_pass_list; ++j) res->worst[j] = passes[j];
        n_worst = n_pass_list;
    }
    res->n_worst = n_worst;
    if (c->edges != ISVAL_EDGES_OFF) isval_i_edges_grid(&k, res);
    isval_i_edge_message(res, edge_msg, sizeof edge_msg);
    if (res->failing > 0) {
        res->verdict = ISVAL_VERDICT_FAIL;
        snprintf(res->message, sizeof res->message,
                 "%ld of %ld points fail the identity (FAIL %ld, PDF_ZERO %ld, NONFINITE %ld)%s%s",
                 res->failing, c->points, res->counts[ISVAL_FAIL], res->counts[ISVAL_PDF_ZERO],
                 res->counts[ISVAL_NONFINITE], edge_msg[0] ? "; " : "", edge_msg);
    } else if (res->edge_failing > 0) {
        res->verdict = ISVAL_VERDICT_FAIL;
        snprintf(res->message, sizeof res->message, "%s", edge_msg);
    } else if (c->points > res->counts[ISVAL_NO_MASS] &&
               (double)res->counts[ISVAL_PASS] >= 0.9 * (double)(c->points - res->counts[ISVAL_NO_MASS])) {
        res->verdict = ISVAL_VERDICT_PASS;
        snprintf(res->message, sizeof res->message,
                 "identity holds at %ld of %ld points (>= 90%% of the %ld with input mass; the "
                 "rest straddle a discontinuity or are unresolved)%s%s",
                 res->counts[ISVAL_PASS], c->points, c->points - res->counts[ISVAL_NO_MASS],
                 edge_msg[0] ? "; " : "", edge_msg);
    } else {
        res->verdict = ISVAL_VERDICT_INCONCLUSIVE;
        snprintf(res->message, sizeof res->message,
                 "no failures, but only %ld of the %ld points with input mass resolved (< 90%%)%s%s",
                 res->counts[ISVAL_PASS], c->points - res->counts[ISVAL_NO_MASS],
                 edge_msg[0] ? "; " : "", edge_msg);
    }
    return res->verdict;
}

/* The edge probes alone (the grid probes of the method comment, whatever c->edges says; no
 * QMC points): FAIL if a probe fails, else PASS (warnings in the message).  For a sampler
 * whose other checks run elsewhere, e.g. the whole sampler of a mixture with its own pdf. */
static inline int isval_check_edges(const isval_config *c, isval_result *res)
{
    isval_i_ctx k;
    char edge_msg[200];
    if (isval_i_begin(c, &k, res)) return res->verdict;
    res->points = 0;
    res->edges = ISVAL_EDGES_GRID;
    isval_i_edges_grid(&k, res);
    isval_i_edge_message(res, edge_msg, sizeof edge_msg);
    res->verdict = res->edge_failing > 0 ? ISVAL_VERDICT_FAIL : ISVAL_VERDICT_PASS;
    if (res->edge_failing > 0)
        snprintf(res->message, sizeof res->message, "%s", edge_msg);
    else
        snprintf(res->message, sizeof res->message, "%ld edge probes pass%s%s", res->edge_probes,
                 edge_msg[0] ? "; " : "", edge_msg);
    return res->verdict;
}

/* ---------------------------------------------------------------- reporting */

static inline const char *isval_measure_name(int m)
{
    return m == ISVAL_LEBESGUE ? "lebesgue" : m == ISVAL_SURFACE ? "surface" : "density";
}

/* The cell's box: for u cells (is_param 0) or param bins (is_param 1). */
static inline void isval_i_cell_text(const isval_result *res, int is_param, int idx, char *buf,
                                     size_t size)
{
    const int b = res->bins;
    size_t used = 0;
    int d;
    buf[0] = '\0';
    if (is_param || !res->u_cells_joint) {
        const int axis = idx / b, c = idx % b;
        double lo = 0.0, hi = 1.0;
        const char *nm = is_param ? res->p_names[axis] : res->u_names[axis];
        if (is_param) {
            lo = res->param_lo[axis];
            hi = res->param_hi[axis];
        }
        snprintf(buf, size, "%s in [%.4g, %.4g)", nm, lo + (hi - lo) * c / b,
                 lo + (hi - lo) * (c + 1) / b);
        return;
    }
    for (d = 0; d < res->n && used < size; ++d) {
        const int c = idx % b;
        int w;
        idx /= b;
        w = snprintf(buf + used, size - used, "%s%s in [%.4g, %.4g)", d ? " x " : "",
                     res->u_names[d], (double)c / b, (double)(c + 1) / b);
        if (w < 0) break;
        used += (size_t)w;
    }
}

/* Print the cells with failures, highest failing fraction first (at most `limit`). */
static inline void isval_i_print_cells(const isval_result *res, int is_param, FILE *out,
                                       int limit)
{
    const isval_cell *cells = is_param ? res->p_cells : res->u_cells;
    const int total = is_param ? res->n_p_cells : res->n_u_cells;
    int printed = 0, nfail = 0, j;
    char done[ISVAL_MAX_UCELLS];
    char text[256];
    memset(done, 0, sizeof done);
    for (j = 0; j < total; ++j) nfail += cells[j].failing > 0;
    while (printed < limit && printed < nfail) {
        int best = -1;
        double bf = -1.0;
        for (j = 0; j < total; ++j) {
            double fr;
            if (done[j] || cells[j].failing == 0) continue;
            fr = (double)cells[j].failing / (double)cells[j].count;
            if (fr > bf) {
                bf = fr;
                best = j;
            }
        }
        done[best] = 1;
        isval_i_cell_text(res, is_param, best, text, sizeof text);
        fprintf(out, "    %s: %ld/%ld failing (%.1f%%)\n", text, cells[best].failing,
                cells[best].count, 100.0 * bf);
        ++printed;
    }
    if (nfail > printed) fprintf(out, "    ... and %d more cells with failures\n", nfail - printed);
}

static inline void isval_i_print_vec(FILE *out, const char *label, const double *v, int len)
{
    int j;
    fprintf(out, "%s=(", label);
    for (j = 0; j < len; ++j) fprintf(out, "%s%.9g", j ? ", " : "", v[j]);
    fprintf(out, ")");
}

/* The precision model on one line (precision.Tolerance.summary(), the same text). */
static inline void isval_i_print_model(const isval_result *res, FILE *out)
{
    const int fl = res->precision == ISVAL_FLOAT;
    fprintf(out, "%s: eps %.3g, rtol %.3g, underflow floor %.3g, support band %.3g, edge bound %.3g, "
                 "edge probe 1-2^-%d, FD step %g",
            fl ? "float32" : "float64", res->eps, res->rtol, res->underflow_floor, res->support_band,
            res->edge_bound, fl ? 24 : 53, res->h);
}

static inline const char *isval_i_edges_mode(int e)
{
    return e == ISVAL_EDGES_ALL ? "all" : e == ISVAL_EDGES_GRID ? "grid" : "off";
}

/* One edge finding on one line. */
static inline void isval_i_print_edge(const isval_result *res, const isval_edge_point *e, FILE *out)
{
    fprintf(out, "    %s ", isval_edge_kind_name(e->kind));
    isval_i_print_vec(out, "u", e->u, res->n);
    if (res->n_params > 0) {
        fprintf(out, " ");
        isval_i_print_vec(out, "params", e->params, res->n_params);
    }
    fprintf(out, " ");
    isval_i_print_vec(out, "x", e->x, res->m);
    fprintf(out, " pdf=%.9g", e->pdf);
    if (e->kind == ISVAL_EDGE_WARNING || e->kind == ISVAL_EDGE_OUTSIDE_SUPPORT)
        fprintf(out, " distance=%.3g bound=%.3g", e->distance, isval_i_max(res->edge_bound, e->bound));
    fprintf(out, "\n");
}

/* A short human-readable report: verdict, evidence, class counts, failing
 * regions, bounding box and worst points. */
static inline void isval_print_report(const isval_result *res, FILE *out)
{
    int s, d, j;
    fprintf(out, "isval check %s: %s -- %s\n", res->name, isval_verdict_name(res->verdict),
            res->message);
    if (res->verdict == ISVAL_VERDICT_ERROR) return;
    fprintf(out,
            "  evidence: %ld points, Sobol (Joe-Kuo) + random digital shift, seed %lu; %s "
            "precision (eps %.3g); n=%d m=%d params=%d, %s measure\n",
            res->points, res->seed, res->precision == ISVAL_FLOAT ? "float" : "double",
            res->eps, res->n, res->m, res->n_params, isval_measure_name(res->measure));
    fprintf(out,
            "  method: FD + Richardson (h=%.6g: levels h/2,h,2h; one-sided near edges; %ld points "
            "refined at h/4; %ld passed by stage 1); tol = 8*est + noise + 64*eps*max(1,|p_in|)*n\n",
            res->h, res->refined, res->cheap_pass);
    fprintf(out, "  precision model: ");
    isval_i_print_model(res, out);
    fprintf(out, "\n");
    if (res->edges != ISVAL_EDGES_OFF) {
        int kd;
        fprintf(out, "  edge probes (%s): %ld at u_k in {0, %s, 1-2^-%d}, one or more at an edge; "
                     "params at lo, centre, hi%s; failing %ld (",
                isval_i_edges_mode(res->edges), res->edge_probes, res->n <= 3 ? "1/8, ..., 7/8" : "1/2",
                res->precision == ISVAL_FLOAT ? 24 : 53,
                res->edges == ISVAL_EDGES_ALL && res->n_params > 0 && res->n <= 3
                    ? " and the corners at every point's params" : "",
                res->edge_failing);
        for (kd = 1; kd < ISVAL_NUM_EDGE_KINDS; ++kd)
            fprintf(out, "%s%s %ld", kd > 1 ? ", " : "", isval_edge_kind_name(kd), res->edge_counts[kd]);
        fprintf(out, "); warnings %ld (max distance %.3g, edge bound %.3g = 8*sqrt(eps)); "
                     "skipped %ld (reference non-finite)\n",
                res->edge_counts[ISVAL_EDGE_WARNING], res->edge_max_distance, res->edge_bound,
                res->edge_skipped);
        fprintf(out, "  support: %s\n", !res->has_support ? "not tested (no c.support)"
                     : res->has_reference ? "outside when margin < -(support band + 8*cond), "
                                            "cond from the reference"
                                          : "outside when margin < -support band (cond 0: no c.reference)");
        for (j = 0; j < res->n_edge_fail; ++j) isval_i_print_edge(res, &res->edge_fail[j], out);
        for (j = 0; j < res->n_edge_warn; ++j) isval_i_print_edge(res, &res->edge_warn[j], out);
    }
    fprintf(out, "  counts:");
    for (s = 0; s < ISVAL_NUM_STATUS; ++s)
        fprintf(out, " %s %ld", isval_status_name(s), res->counts[s]);
    fprintf(out, "\n");
    if (res->counts[ISVAL_DISCONTINUITY])
        fprintf(out, "  discontinuity tests: levels %ld, jump %ld, one-sided %ld, diagonal %ld\n",
                res->disc_by_test[0], res->disc_by_test[1], res->disc_by_test[2],
                res->disc_by_test[3]);
    fprintf(out, "  residual |r| = |jac*w*pdf - p_in| over %ld judged points: max %.3g, mean %.3g; "
                 "max |r|/tol %.3g\n",
            res->judged, res->max_abs_residual, res->mean_abs_residual, res->max_score);
    if (res->failing > 0) {
        fprintf(out, "  failing u-cells (%d bins per axis%s):\n", res->bins,
                res->u_cells_joint ? ", joint" : ", per-axis marginals");
        isval_i_print_cells(res, 0, out, 8);
        if (res->n_params > 0) {
            fprintf(out, "  failing param bins:\n");
            isval_i_print_cells(res, 1, out, 8);
        }
        if (res->has_bbox) {
            fprintf(out, "  bounding box of failing set:");
            for (d = 0; d < res->n; ++d)
                fprintf(out, " %s [%.6g, %.6g]", res->u_names[d], res->bbox_u_lo[d],
                        res->bbox_u_hi[d]);
            for (d = 0; d < res->n_params; ++d)
                fprintf(out, " %s [%.6g, %.6g]", res->p_names[d], res->bbox_p_lo[d],
                        res->bbox_p_hi[d]);
            fprintf(out, "\n");
        }
    }
    if (res->n_worst > 0)
        fprintf(out, "  %s:\n", res->failing > 0 ? "worst failing points" : "largest |r|/tol (passing)");
    for (j = 0; j < res->n_worst; ++j) {
        const isval_point *p = &res->worst[j];
        fprintf(out, "    #%ld %s ", p->index, isval_status_name(p->status));
        isval_i_print_vec(out, "u", p->u, res->n);
        if (res->n_params > 0) {
            fprintf(out, " ");
            isval_i_print_vec(out, "params", p->params, res->n_params);
        }
        fprintf(out, " ");
        isval_i_print_vec(out, "x", p->x, res->m);
        fprintf(out, " pdf=%.9g jac=%.9g ratio=%.9g r=%.3g tol=%.3g\n", p->pdf, p->jac, p->ratio,
                p->residual, p->tol);
    }
}

static inline void isval_i_json_num(FILE *out, double v)
{
    if (isval_i_finite(v))
        fprintf(out, "%.17g", v);
    else
        fprintf(out, "null");
}

static inline void isval_i_json_vec(FILE *out, const double *v, int len)
{
    int j;
    fprintf(out, "[");
    for (j = 0; j < len; ++j) {
        if (j) fprintf(out, ", ");
        isval_i_json_num(out, v[j]);
    }
    fprintf(out, "]");
}

static inline void isval_i_json_cells(FILE *out, const isval_cell *cells, int total)
{
    int j, first = 1;
    fprintf(out, "[");
    for (j = 0; j < total; ++j) {
        const isval_cell *c = &cells[j];
        if (!c->failing && !c->discontinuity && !c->unresolved) continue;
        fprintf(out, "%s{\"index\": %d, \"count\": %ld, \"failing\": %ld, \"discontinuity\": %ld, "
                     "\"unresolved\": %ld}",
                first ? "" : ", ", j, c->count, c->failing, c->discontinuity, c->unresolved);
        first = 0;
    }
    fprintf(out, "]");
}

/* "u": [...], "params": [...], "x": [...], "pdf": v -- the fields every reported point has. */
static inline void isval_i_json_where(FILE *out, const isval_result *res, const double *u,
                                      const double *params, const double *x, double pdf)
{
    fprintf(out, "\"u\": ");
    isval_i_json_vec(out, u, res->n);
    fprintf(out, ", \"params\": ");
    isval_i_json_vec(out, params, res->n_params);
    fprintf(out, ", \"x\": ");
    isval_i_json_vec(out, x, res->m);
    fprintf(out, ", \"pdf\": ");
    isval_i_json_num(out, pdf);
}

static inline void isval_i_json_edge(FILE *out, const isval_result *res, const isval_edge_point *e)
{
    fprintf(out, "{\"kind\": \"%s\", ", isval_edge_kind_name(e->kind));
    isval_i_json_where(out, res, e->u, e->params, e->x, e->pdf);
    fprintf(out, ", \"distance\": ");
    isval_i_json_num(out, e->distance);
    fprintf(out, ", \"bound\": ");
    isval_i_json_num(out, isval_i_max(res->edge_bound, e->bound));
    fprintf(out, "}");
}

/* "precision_model" and "edges" of the JSON object. */
static inline void isval_i_json_edges(FILE *out, const isval_result *res)
{
    int j;
    fprintf(out, ", \"precision_model\": {\"precision\": \"%s\", \"eps\": ",
            res->precision == ISVAL_FLOAT ? "float32" : "float64");
    isval_i_json_num(out, res->eps);
    fprintf(out, ", \"rtol\": ");
    isval_i_json_num(out, res->rtol);
    fprintf(out, ", \"underflow_floor\": ");
    isval_i_json_num(out, res->underflow_floor);
    fprintf(out, ", \"conditioning\": \"8 * max over 2 input perturbations by eps of |change of the "
                 "spec formula|\", \"support_band\": ");
    isval_i_json_num(out, res->support_band);
    fprintf(out, ", \"edge_bound\": ");
    isval_i_json_num(out, res->edge_bound);
    fprintf(out, ", \"edge_probe_high\": ");
    isval_i_json_num(out, res->edge_probe_high);
    fprintf(out, ", \"fd_step\": ");
    isval_i_json_num(out, res->h);
    fprintf(out, "}, \"precision_model_summary\": \"");
    isval_i_print_model(res, out);
    fprintf(out, "\", \"edges\": {\"mode\": \"%s\", \"probes\": %ld, \"support\": %s, "
                 "\"reference\": %s, \"failing\": %ld, \"counts\": {",
            isval_i_edges_mode(res->edges), res->edge_probes, res->has_support ? "true" : "false",
            res->has_reference ? "true" : "false", res->edge_failing);
    for (j = 1; j < ISVAL_NUM_EDGE_KINDS; ++j)
        fprintf(out, "%s\"%s\": %ld", j > 1 ? ", " : "", isval_edge_kind_name(j), res->edge_counts[j]);
    fprintf(out, "}, \"skipped_reference_nonfinite\": %ld, \"failures\": [", res->edge_skipped);
    for (j = 0; j < res->n_edge_fail; ++j) {
        if (j) fprintf(out, ", ");
        isval_i_json_edge(out, res, &res->edge_fail[j]);
    }
    fprintf(out, "], \"warnings\": {\"count\": %ld, \"bound\": ", res->edge_counts[ISVAL_EDGE_WARNING]);
    isval_i_json_num(out, res->edge_bound);
    fprintf(out, ", \"max_distance\": ");
    isval_i_json_num(out, res->edge_max_distance);
    fprintf(out, ", \"worst\": [");
    for (j = 0; j < res->n_edge_warn; ++j) {
        if (j) fprintf(out, ", ");
        isval_i_json_edge(out, res, &res->edge_warn[j]);
    }
    fprintf(out, "]}}");
}

/* The whole result as one JSON object (machine-readable twin of the report).
 * Cells are listed only if they hold failing, discontinuous or unresolved points. */
static inline void isval_print_json(const isval_result *res, FILE *out)
{
    int s, d, j;
    fprintf(out, "{\"name\": \"%s\", \"verdict\": \"%s\", \"message\": \"%s\"", res->name,
            isval_verdict_name(res->verdict), res->message);
    fprintf(out, ", \"n\": %d, \"m\": %d, \"n_params\": %d, \"measure\": \"%s\", \"precision\": \"%s\"",
            res->n, res->m, res->n_params, isval_measure_name(res->measure),
            res->precision == ISVAL_FLOAT ? "float32" : "float64");
    fprintf(out, ", \"points\": %ld, \"seed\": %lu, \"generator\": \"sobol-joe-kuo+digital-shift\"",
            res->points, res->seed);
    fprintf(out, ", \"eps\": ");
    isval_i_json_num(out, res->eps);
    fprintf(out, ", \"h\": ");
    isval_i_json_num(out, res->h);
    isval_i_json_edges(out, res);
    fprintf(out, ", \"bins\": %d, \"counts\": {", res->bins);
    for (s = 0; s < ISVAL_NUM_STATUS; ++s)
        fprintf(out, "%s\"%s\": %ld", s ? ", " : "", isval_status_name(s), res->counts[s]);
    fprintf(out, "}, \"refined\": %ld, \"cheap_pass\": %ld", res->refined, res->cheap_pass);
    fprintf(out, ", \"failing\": %ld, \"disc_by_test\": {\"levels\": %ld, \"jump\": %ld, "
                 "\"onesided\": %ld, \"diagonal\": %ld}",
            res->failing, res->disc_by_test[0], res->disc_by_test[1], res->disc_by_test[2],
            res->disc_by_test[3]);
    fprintf(out, ", \"judged\": %ld, \"max_abs_residual\": ", res->judged);
    isval_i_json_num(out, res->max_abs_residual);
    fprintf(out, ", \"mean_abs_residual\": ");
    isval_i_json_num(out, res->mean_abs_residual);
    fprintf(out, ", \"max_score\": ");
    isval_i_json_num(out, res->max_score);
    fprintf(out, ", \"max_pass_score\": ");
    isval_i_json_num(out, res->max_pass_score);
    fprintf(out, ", \"u_names\": [");
    for (d = 0; d < res->n; ++d) fprintf(out, "%s\"%s\"", d ? ", " : "", res->u_names[d]);
    fprintf(out, "], \"p_names\": [");
    for (d = 0; d < res->n_params; ++d) fprintf(out, "%s\"%s\"", d ? ", " : "", res->p_names[d]);
    fprintf(out, "], \"u_cells_joint\": %s, \"u_cells\": ", res->u_cells_joint ? "true" : "false");
    isval_i_json_cells(out, res->u_cells, res->n_u_cells);
    fprintf(out, ", \"p_cells\": ");
    isval_i_json_cells(out, res->p_cells, res->n_p_cells);
    fprintf(out, ", \"bbox\": ");
    if (res->has_bbox) {
        fprintf(out, "{\"u_lo\": ");
        isval_i_json_vec(out, res->bbox_u_lo, res->n);
        fprintf(out, ", \"u_hi\": ");
        isval_i_json_vec(out, res->bbox_u_hi, res->n);
        fprintf(out, ", \"p_lo\": ");
        isval_i_json_vec(out, res->bbox_p_lo, res->n_params);
        fprintf(out, ", \"p_hi\": ");
        isval_i_json_vec(out, res->bbox_p_hi, res->n_params);
        fprintf(out, "}");
    } else {
        fprintf(out, "null");
    }
    fprintf(out, ", \"worst\": [");
    for (j = 0; j < res->n_worst; ++j) {
        const isval_point *p = &res->worst[j];
        fprintf(out, "%s{\"index\": %ld, \"status\": \"%s\", ", j ? ", " : "", p->index,
                isval_status_name(p->status));
        isval_i_json_where(out, res, p->u, p->params, p->x, p->pdf);
        fprintf(out, ", \"jac\": ");
        isval_i_json_num(out, p->jac);
        fprintf(out, ", \"ratio\": ");
        isval_i_json_num(out, p->ratio);
        fprintf(out, ", \"residual\": ");
        isval_i_json_num(out, p->residual);
        fprintf(out, ", \"tol\": ");
        isval_i_json_num(out, p->tol);
        fprintf(out, "}");
    }
    fprintf(out, "]}\n");
}

#endif /* ISVAL_CHECK_H */
