/* Chebyshev interpolation of a few smooth functions of one variable on [a, b], verified.
 *
 * A model whose right-hand side depends on one coordinate through expensive smooth functions
 * (the zero dynamics' alpha, beta, gamma of x) fits them once per run and evaluates the
 * series (Clenshaw) instead: no square root, division or arctangent per evaluation. The fit
 * is accepted only if it reproduces the functions to CHEB_REL_TOL of their largest value on
 * the interval: at the N + 1 nodes it is exact, between them it is checked at points where
 * an interpolant is least accurate; otherwise the caller keeps evaluating directly.
 * Evaluation: T_0 .. T_N by the doubling formulas (a dependency chain of log2 N products,
 * where Clenshaw's recurrence is a chain of N), then the sums: two functions at a time
 * (SSE2 or NEON: every x86-64 and arm64 CPU), or, on x86-64 CPUs with AVX2 and FMA (GCC
 * builds: Linux, Windows), four at a time with fused multiply-adds, in half the time. The two
 * agree to rounding (~1e-16 of the functions' size); the CPU decides which one a table uses
 * when it is fitted.
 * No allocation: the table lives in the caller's data.
 */
#ifndef CORE_CHEBYSHEV_H
#define CORE_CHEBYSHEV_H

#define CHEB_MAX_FUNCS 6   /* even: evaluated two at a time */
#define CHEB_STRIDE 8      /* coefficients per degree: two rows of four for the AVX2 path */
#define CHEB_DEGREE 24      /* degree N: 25 nodes (the case study's functions converge to
                             * ~1e-13 at N = 24 over the stroke) */
#define CHEB_REL_TOL 1e-12  /* accepted error, relative to max |f| on [a, b] */

/* f(ctx, x, out): the n functions at x; nonzero if they cannot be evaluated there. */
typedef int (*VectorFn)(void *ctx, double x, double *out);

typedef struct {
    int n;                  /* functions; 0: no table */
    double a, b;            /* interval */
    double mid, inv_half;   /* (a + b) / 2 and 2 / (b - a): u = (x - mid) inv_half */
    double scale[CHEB_MAX_FUNCS];                  /* max |f_i| over the nodes */
    double coef[CHEB_DEGREE + 1][CHEB_STRIDE];  /* coef[j][i]: T_j coefficient of f_i (0 for i >= n) */
    double max_error;       /* largest relative error found by the check */
    int fused;              /* evaluated four at a time (this CPU has AVX2 and FMA) */
} ChebTable;

/* Fit n functions on [a, b]; 0 on success (table->n = n), nonzero if a function could not be
 * evaluated or the check failed (table->n = 0, table->max_error says by how much). */
int cheb_fit(ChebTable *table, VectorFn f, void *ctx, int n, double a, double b);
/* The n functions at x in [a, b] (the caller checks the interval) into out[0 .. n-1]; out has
 * room for CHEB_MAX_FUNCS values (those from n on are 0). */
void cheb_eval(const ChebTable *table, double x, double *out);
/* The same by the two-at-a-time path whatever the CPU (to compare the paths). */
void cheb_eval_pairs(const ChebTable *table, double x, double *out);

#endif
