/* The float32 reference of a bundled spec as a check-impl C float ABI implementation.
 *
 * Compile with -I generated/c -DISVAL_SPEC=<name>: includes <name>.h and exports
 * isval_ref_sample / isval_ref_pdf, which call the generated <name>_sample_f / <name>_pdf_f
 * (the header's functions are static inline, so the batch driver needs these wrappers). */
#define ISVAL_STR2(x) #x
#define ISVAL_STR(x) ISVAL_STR2(x)
#define ISVAL_CAT2(a, b) a##b
#define ISVAL_CAT(a, b) ISVAL_CAT2(a, b)
#include ISVAL_STR(ISVAL_SPEC.h)

void isval_ref_sample(const float *u, const float *params, float *x);
float isval_ref_pdf(const float *x, const float *params);

void isval_ref_sample(const float *u, const float *params, float *x)
{
    ISVAL_CAT(ISVAL_SPEC, _sample_f)(u, params, x);
}

float isval_ref_pdf(const float *x, const float *params)
{
    return ISVAL_CAT(ISVAL_SPEC, _pdf_f)(x, params);
}
