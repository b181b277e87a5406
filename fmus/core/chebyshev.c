#include "chebyshev.h"

#include <math.h>
#include <string.h>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define CHEB_FUSED_PATH 1 /* GCC (Linux, mingw-w64): a function-specific target, chosen at run
                           * time by the CPU (clang's macOS builds keep to the pairs) */
#include <immintrin.h>
#endif

#define N CHEB_DEGREE
#define PI 3.14159265358979323846

/* The functions side by side, two per vector register (SSE2 on x86-64, NEON on arm64; a GCC
 * and Clang extension; CHEB_MAX_FUNCS is even and unused slots have zero coefficients). */
typedef double Pair __attribute__((vector_size(16)));
#define PAIRS (CHEB_MAX_FUNCS / 2)

/* sum_j c_j T_j(u) with T_2m = 2 T_m^2 - 1 and T_2m+1 = 2 T_m T_m+1 - u: the loops unrolled,
 * each T_j is a few products away from u, so the evaluation is bound by throughput, not by
 * the latency of a recurrence. The sums run from the small high-order terms down, in two
 * chains (even and odd j) per pair of functions. */
__attribute__((always_inline)) static inline void chebyshev_t(double *T, double u) {
    T[0] = 1.0, T[1] = u;
#pragma GCC unroll 32
    for (int j = 2; j <= N; j++)
        T[j] = (j % 2 == 0) ? 2.0 * T[j / 2] * T[j / 2] - 1.0 : 2.0 * T[j / 2] * T[j / 2 + 1] - u;
}

static void eval_pairs(const ChebTable *t, double u, double *out) {
    _Static_assert(PAIRS == 3, "eval_pairs keeps three pairs in registers");
    double T[N + 1];
    chebyshev_t(T, u);
    const Pair zero = {0.0, 0.0};
    Pair e0 = zero, e1 = zero, e2 = zero, o0 = zero, o1 = zero, o2 = zero;
    _Static_assert(N % 2 == 0, "the sums pair T_j with T_j-1 from j = N down");
#pragma GCC unroll 16
    for (int j = N; j >= 2; j -= 2) {
        const double *c = t->coef[j], *d = t->coef[j - 1];
        const Pair te = {T[j], T[j]}, to = {T[j - 1], T[j - 1]};
        e0 += te * (Pair){c[0], c[1]}, e1 += te * (Pair){c[2], c[3]}, e2 += te * (Pair){c[4], c[5]};
        o0 += to * (Pair){d[0], d[1]}, o1 += to * (Pair){d[2], d[3]}, o2 += to * (Pair){d[4], d[5]};
    }
    const double *c0 = t->coef[0];
    const Pair r[PAIRS] = {e0 + o0 + (Pair){c0[0], c0[1]}, e1 + o1 + (Pair){c0[2], c0[3]},
                           e2 + o2 + (Pair){c0[4], c0[5]}};
    memcpy(out, r, sizeof r); /* CHEB_MAX_FUNCS values: one vector store per pair */
}

#ifdef CHEB_FUSED_PATH
/* The same series four functions at a time, where the path above is bound by its
 * instructions and this one by its latency: D_j = 2 T_j by D_2m = D_m^2 - 2 and
 * D_2m+1 = D_m D_m+1 - D_1 (one fused multiply-add a doubling), the sum of c_j D_j in four
 * chains from j = 1 up (the deepest D_j come last), halved at the end (exactly). Rows of
 * CHEB_STRIDE = 8: two registers per degree. */
__attribute__((target("avx2,fma"))) static void eval_fused(const ChebTable *t, double u,
                                                            double *out) {
    _Static_assert(CHEB_STRIDE == 8, "eval_fused reads two rows of four per degree");
    _Static_assert(N % 4 == 0, "four chains of equal length");
    double D[N + 1];
    D[1] = 2.0 * u;
    D[2] = fma(D[1], D[1], -2.0);
#pragma GCC unroll 32
    for (int j = 3; j <= N; j++)
        D[j] = (j % 2 == 0) ? fma(D[j / 2], D[j / 2], -2.0) : fma(D[j / 2], D[j / 2 + 1], -D[1]);
    __m256d lo[4], hi[4];
    for (int c = 0; c < 4; c++) lo[c] = hi[c] = _mm256_setzero_pd();
#pragma GCC unroll 32
    for (int j = 1; j <= N; j++) {
        const __m256d d = _mm256_set1_pd(D[j]);
        lo[j % 4] = _mm256_fmadd_pd(d, _mm256_loadu_pd(t->coef[j]), lo[j % 4]);
        hi[j % 4] = _mm256_fmadd_pd(d, _mm256_loadu_pd(t->coef[j] + 4), hi[j % 4]);
    }
    const __m256d half = _mm256_set1_pd(0.5);
    const __m256d sum_lo = _mm256_add_pd(_mm256_add_pd(lo[0], lo[1]), _mm256_add_pd(lo[2], lo[3]));
    const __m256d sum_hi = _mm256_add_pd(_mm256_add_pd(hi[0], hi[1]), _mm256_add_pd(hi[2], hi[3]));
    const __m256d r_lo = _mm256_fmadd_pd(half, sum_lo, _mm256_loadu_pd(t->coef[0]));
    const __m256d r_hi = _mm256_fmadd_pd(half, sum_hi, _mm256_loadu_pd(t->coef[0] + 4));
    _Static_assert(CHEB_MAX_FUNCS == 6, "the second row stores two values");
    _mm256_storeu_pd(out, r_lo);
    _mm_storeu_pd(out + 4, _mm256_castpd256_pd128(r_hi));
}

static int cpu_has_fma(void) {
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#else
static int cpu_has_fma(void) { return 0; }
#endif

static void eval_all(const ChebTable *t, double u, double *out) {
#ifdef CHEB_FUSED_PATH
    if (t->fused) {
        eval_fused(t, u, out);
        return;
    }
#endif
    eval_pairs(t, u, out);
}

void cheb_eval(const ChebTable *t, double x, double *out) { eval_all(t, (x - t->mid) * t->inv_half, out); }

void cheb_eval_pairs(const ChebTable *t, double x, double *out) {
    eval_pairs(t, (x - t->mid) * t->inv_half, out);
}

int cheb_fit(ChebTable *t, VectorFn f, void *ctx, int n, double a, double b) {
    double values[N + 1][CHEB_MAX_FUNCS] = {{0.0}}, cosines[2 * N]; /* slots from n on stay 0 */
    t->n = 0;
    t->max_error = INFINITY;
    t->fused = cpu_has_fma();
    memset(t->coef, 0, sizeof t->coef);
    if (n < 1 || n > CHEB_MAX_FUNCS || !(b > a)) return -1;
    t->a = a, t->b = b;
    t->mid = 0.5 * (a + b), t->inv_half = 2.0 / (b - a);
    for (int m = 0; m < 2 * N; m++) cosines[m] = cos(PI * m / N);
    for (int i = 0; i < n; i++) t->scale[i] = 0.0;
    /* the N + 1 extrema of T_N, x_k = mid + half cos(pi k / N) */
    for (int k = 0; k <= N; k++) {
        double x = 0.5 * (a + b) + 0.5 * (b - a) * cosines[k];
        if (f(ctx, x, values[k]) != 0) return -1;
        for (int i = 0; i < n; i++) t->scale[i] = fmax(t->scale[i], fabs(values[k][i]));
    }
    /* coefficients of the interpolant (a discrete cosine transform), end terms halved */
    for (int j = 0; j <= N; j++) {
        double sums[CHEB_MAX_FUNCS] = {0.0};
        for (int k = 0; k <= N; k++) { /* all functions at once: one cosine per (j, k) */
            const double w = (k == 0 || k == N) ? 0.5 : 1.0, c = cosines[(j * k) % (2 * N)];
            for (int i = 0; i < CHEB_MAX_FUNCS; i++) sums[i] += w * values[k][i] * c;
        }
        for (int i = 0; i < n; i++)
            t->coef[j][i] = sums[i] * (2.0 / N) * ((j == 0 || j == N) ? 0.5 : 1.0);
    }
    t->n = n;
    /* check: the tail of the series, and the values halfway between nodes near both ends
     * and in the middle, where an interpolant is least accurate */
    double err = 0.0;
    for (int i = 0; i < n; i++) {
        double s = t->scale[i] > 0.0 ? t->scale[i] : 1.0;
        err = fmax(err, (fabs(t->coef[N - 1][i]) + fabs(t->coef[N][i])) / s);
    }
    const double halfway[4] = {0.5, 1.5, 0.5 * N, N - 0.5};
    for (int c = 0; c < 4; c++) {
        double u = cos(PI * halfway[c] / N), direct[CHEB_MAX_FUNCS], series[CHEB_MAX_FUNCS];
        if (f(ctx, 0.5 * (a + b) + 0.5 * (b - a) * u, direct) != 0) {
            t->n = 0;
            return -1;
        }
        eval_all(t, u, series);
        for (int i = 0; i < n; i++) {
            double s = t->scale[i] > 0.0 ? t->scale[i] : 1.0;
            err = fmax(err, fabs(series[i] - direct[i]) / s);
        }
    }
    t->max_error = err;
    if (!(err <= CHEB_REL_TOL)) {
        t->n = 0;
        return -1;
    }
    return 0;
}
