/*
 * isval_check_mixture.h -- mixture mode of isval_check.h: in-situ check of a multi-lobe
 * sampler (discrete lobe selection, one-sample MIS, a declared k-to-1 map).
 * Header only, C99 and C++11, no malloc.  Include after (or instead of) isval_check.h.
 *
 * One input s = u[selector] picks branch i when c_(i-1) <= s < c_i, c_i = w_1 + ... + w_i
 * (weights w_i(v, params) of the other inputs v).  Given branch i, t = (s - c_(i-1))/w_i is
 * uniform on [0,1), so with q_i the branch's contribution to the density:
 *
 *     |det J_i(t, v)| * w(x) * q_i(x) = w_i(v)   at x = sample(u),        pdf = sum_i q_i.
 *
 * isval_check_branch() runs isval_check() on branch i alone: its QMC points are branch
 * inputs (t in the selector's place when the selector is reused, `remap = 1`, else only
 * v with s at the middle of branch i's interval), mapped to the u the spec selects branch i
 * at, s = c_(i-1)(v) + w_i(v) * t, and the identity above is checked with the spec's q_i
 * (e.g. the generated <name>__<label>_pdf) and input density w_i.  isval_check_mixture()
 * checks every branch.  isval_check_mixture_pdf() compares the sampler's own pdf with
 * sum_i q_i at its samples (the common bug: returning the chosen lobe's pdf alone, or
 * forgetting the selection probability).
 *
 *     isval_mixture mx = {0};
 *     mx.selector = 0; mx.remap = 1; mx.n_branches = 2;
 *     mx.branches[0].label = "cosine";  mx.branches[0].weight = w_cos;  mx.branches[0].q = q_cos;
 *     mx.branches[1].label = "uniform"; mx.branches[1].weight = w_uni;  mx.branches[1].q = q_uni;
 *     isval_config_init(&c, 2, 3); c.sample = my_sample; c.pdf = my_pdf;
 *     isval_check_mixture(&c, &mx, results);      returns the worst verdict
 *
 * Edge probes and the precision model: each branch check is an isval_check() (see
 * isval_check.h), so its result carries the precision model and the edge probes in branch
 * inputs: t = 0 and t = U_HI are the start and the end of branch i's selector interval
 * (the mapped selector is kept in [0, U_HI] of the precision: c + w*U_HI can round to 1),
 * the other inputs at the cube's edges; the pdf there is q_i.  c.support is used as is;
 * c.reference (the whole spec's T, double) is called at the mapped u.  The whole sampler
 * with its own pdf at the full cube's edges: isval_check_edges(&c, &r) (isval_check.h).
 *
 * Not reentrant: the branch being checked is held in one static slot per translation unit.
 */
#ifndef ISVAL_CHECK_MIXTURE_H
#define ISVAL_CHECK_MIXTURE_H

#include "isval_check.h"

#define ISVAL_MAX_BRANCHES 8

/* w_i(v, params): v holds the inputs other than the selector, in order. */
typedef double (*isval_branch_weight_fn)(const double *v, const double *params);

typedef struct isval_branch {
    const char *label;
    isval_branch_weight_fn weight;   /* w_i(v, params) */
    isval_pdf_fn q;                  /* q_i(x, params): branch i's contribution to the density */
} isval_branch;

typedef struct isval_mixture {
    int selector;                    /* index of the selecting input in u */
    int remap;                       /* 1: branches reuse t = (s - c)/w in the selector's place */
    int n_branches;
    isval_branch branches[ISVAL_MAX_BRANCHES];
} isval_mixture;

typedef struct isval_i_mx_state {
    const isval_config *c;
    const isval_mixture *mx;
    int b;
} isval_i_mx_state;

static inline isval_i_mx_state *isval_i_mx(void)
{
    static isval_i_mx_state s;
    return &s;
}

/* v (other inputs) and t from branch inputs ub; returns t (1/2 when the selector is consumed). */
static inline double isval_i_mx_split(const isval_i_mx_state *st, const double *ub, double *v)
{
    int i, k = 0, j = 0;
    double t = 0.5;
    for (i = 0; i < st->c->n; ++i) {
        if (i == st->mx->selector) {
            if (st->mx->remap) t = ub[j++];
            continue;
        }
        v[k++] = ub[j++];
    }
    return t;
}

/* The full input u at which the spec selects branch b, from the branch inputs ub. */
static inline void isval_i_mx_full(const isval_i_mx_state *st, const double *ub, const double *p, double *u)
{
    double v[ISVAL_MAX_DIM] = {0.0}, lo = 0.0, t;
    int i, k = 0, j;
    t = isval_i_mx_split(st, ub, v);
    for (j = 0; j < st->b; ++j) lo += st->mx->branches[j].weight(v, p);
    for (i = 0; i < st->c->n; ++i)
        u[i] = (i == st->mx->selector) ? lo + st->mx->branches[st->b].weight(v, p) * t : v[k++];
    /* c + w*t rounds to 1 for t near 1: keep the selector in [0, U_HI] of the precision */
    i = st->mx->selector;
    if (st->c->precision == ISVAL_FLOAT ? (float)u[i] >= 1.0f : u[i] >= 1.0)
        u[i] = st->c->precision == ISVAL_FLOAT ? ISVAL_U_HI_FLOAT : ISVAL_U_HI_DOUBLE;
}

static inline void isval_i_mx_sample(const double *ub, const double *p, double *x)
{
    const isval_i_mx_state *st = isval_i_mx();
    double u[ISVAL_MAX_DIM] = {0.0};
    isval_i_mx_full(st, ub, p, u);
    st->c->sample(u, p, x);
}

/* The whole spec's T (c->reference) at the u branch b maps ub to. */
static inline void isval_i_mx_reference(const double *ub, const double *p, double *x)
{
    const isval_i_mx_state *st = isval_i_mx();
    double u[ISVAL_MAX_DIM] = {0.0};
    isval_i_mx_full(st, ub, p, u);
    st->c->reference(u, p, x);
}

static inline void isval_i_mx_sample_f(const float *ub, const float *p, float *x)
{
    const isval_i_mx_state *st = isval_i_mx();
    double ud[ISVAL_MAX_DIM] = {0.0}, pd[ISVAL_MAX_DIM] = {0.0}, u[ISVAL_MAX_DIM] = {0.0};
    float uf[ISVAL_MAX_DIM] = {0.0f};
    int i, nb = st->c->n - (st->mx->remap ? 0 : 1);
    for (i = 0; i < nb; ++i) ud[i] = (double)ub[i];
    for (i = 0; i < st->c->n_params; ++i) pd[i] = (double)p[i];
    isval_i_mx_full(st, ud, pd, u);
    for (i = 0; i < st->c->n; ++i) uf[i] = (float)u[i];
    st->c->sample_f(uf, p, x);
}

static inline double isval_i_mx_q(const double *x, const double *p)
{
    const isval_i_mx_state *st = isval_i_mx();
    return st->mx->branches[st->b].q(x, p);
}

static inline float isval_i_mx_q_f(const float *x, const float *p)
{
    const isval_i_mx_state *st = isval_i_mx();
    double xd[ISVAL_MAX_DIM] = {0.0}, pd[ISVAL_MAX_DIM] = {0.0};
    int i;
    for (i = 0; i < st->c->m; ++i) xd[i] = (double)x[i];
    for (i = 0; i < st->c->n_params; ++i) pd[i] = (double)p[i];
    return (float)st->mx->branches[st->b].q(xd, pd);
}

static inline double isval_i_mx_pin(const double *ub, const double *p)
{
    const isval_i_mx_state *st = isval_i_mx();
    double v[ISVAL_MAX_DIM] = {0.0};
    (void)isval_i_mx_split(st, ub, v);
    return st->mx->branches[st->b].weight(v, p);
}

/* isval_check() of branch b of the sampler in c (module comment); res->name names the branch. */
static inline int isval_check_branch(const isval_config *c, const isval_mixture *mx, int b, isval_result *res)
{
    isval_config cb = *c;
    isval_i_mx_state *st = isval_i_mx();
    char name[64];
    if (b < 0 || b >= mx->n_branches || mx->n_branches > ISVAL_MAX_BRANCHES || mx->selector < 0 ||
        mx->selector >= c->n || (!mx->remap && c->n < 2) || !mx->branches[b].weight || !mx->branches[b].q) {
        memset(res, 0, sizeof *res);
        res->verdict = ISVAL_VERDICT_ERROR;
        snprintf(res->message, sizeof res->message, "config error: bad mixture or branch %d", b);
        return res->verdict;
    }
    st->c = c;
    st->mx = mx;
    st->b = b;
    cb.n = c->n - (mx->remap ? 0 : 1);
    cb.sample = isval_i_mx_sample;
    cb.sample_f = isval_i_mx_sample_f;
    cb.pdf = isval_i_mx_q;
    cb.pdf_f = isval_i_mx_q_f;
    cb.p_in = isval_i_mx_pin;
    cb.reference = c->reference ? isval_i_mx_reference : NULL;
    cb.u_names = NULL;
    snprintf(name, sizeof name, "%s [branch %d (%s)]", c->name ? c->name : "sampler", b + 1,
             mx->branches[b].label ? mx->branches[b].label : "?");
    cb.name = name;
    return isval_check(&cb, res);
}

/* Every branch (res[0..n_branches-1]); the worst verdict (FAIL > ERROR > INCONCLUSIVE > PASS). */
static inline int isval_check_mixture(const isval_config *c, const isval_mixture *mx, isval_result *res)
{
    static const int rank[4] = {0, 3, 1, 2};   /* PASS, FAIL, INCONCLUSIVE, ERROR */
    int b, worst = ISVAL_VERDICT_PASS;
    for (b = 0; b < mx->n_branches && b < ISVAL_MAX_BRANCHES; ++b) {
        int v = isval_check_branch(c, mx, b, &res[b]);
        if (rank[v] > rank[worst]) worst = v;
    }
    return worst;
}

/* Points (of `points` Sobol-like u at the params' midpoints) where the sampler's own pdf differs
 * from sum_i q_i by more than rtol (relative); *lone = the branch whose q_i/w_i alone (constant
 * weights) or q_i matches the pdf at every compared point, else -1. */
static inline long isval_check_mixture_pdf(const isval_config *c, const isval_mixture *mx, long points,
                                           double rtol, int *lone)
{
    double u[ISVAL_MAX_DIM], x[ISVAL_MAX_DIM], p[ISVAL_MAX_DIM], v[ISVAL_MAX_DIM];
    float uf[ISVAL_MAX_DIM], xf[ISVAL_MAX_DIM], pf[ISVAL_MAX_DIM];
    int matches[ISVAL_MAX_BRANCHES], i, b;
    long bad = 0, k, compared = 0;
    for (b = 0; b < ISVAL_MAX_BRANCHES; ++b) matches[b] = 1;
    for (i = 0; i < c->n_params; ++i) {
        p[i] = 0.5 * (c->param_lo[i] + c->param_hi[i]);
        pf[i] = (float)p[i];
    }
    for (k = 0; k < points; ++k) {
        double f, sum = 0.0, g;
        int j = 0;
        for (i = 0; i < c->n; ++i) {   /* a Kronecker sequence: deterministic, well spread */
            static const double a[ISVAL_MAX_DIM] = {0.7548776662466927, 0.5698402909980532,
                0.6180339887498949, 0.4142135623730951, 0.7320508075688772, 0.2360679774997898,
                0.6457513110645907, 0.1622776601683795};
            u[i] = fmod(0.5 + (double)(k + 1) * a[i], 1.0);
            uf[i] = (float)u[i];
        }
        for (i = 0; i < ISVAL_MAX_DIM; ++i) x[i] = NAN;
        if (c->precision == ISVAL_FLOAT) {
            c->sample_f(uf, pf, xf);
            for (i = 0; i < c->m; ++i) x[i] = (double)xf[i];
            f = (double)c->pdf_f(xf, pf);
        } else {
            c->sample(u, p, x);
            f = c->pdf(x, p);
        }
        for (i = 0; i < c->n; ++i)
            if (i != mx->selector) v[j++] = u[i];
        for (b = 0; b < mx->n_branches; ++b) {
            const double q = mx->branches[b].q(x, p), w = mx->branches[b].weight(v, p);
            sum += q;
            g = (w > 0.0) ? q / w : q;
            if (!(fabs(g - f) <= rtol * fabs(f)) && !(fabs(q - f) <= rtol * fabs(f))) matches[b] = 0;
        }
        if (!isval_i_finite(f) || !(fabs(f - sum) <= rtol * isval_i_max(fabs(f), fabs(sum)))) ++bad;
        ++compared;
    }
    *lone = -1;
    if (bad)
        for (b = 0; b < mx->n_branches; ++b)
            if (matches[b] && compared) { *lone = b; break; }
    return bad;
}

#endif /* ISVAL_CHECK_MIXTURE_H */
