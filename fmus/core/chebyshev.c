#include "chebyshev.h"

#include <math.h>

#define N CHEB_DEGREE
#define PI 3.14159265358979323846

/* Clenshaw's recurrence for all functions side by side, two per vector register (a GCC and
 * Clang extension; CHEB_MAX_FUNCS is even and unused slots have zero coefficients). */
typedef double Pair __attribute__((vector_size(16)));
#define PAIRS (CHEB_MAX_FUNCS / 2)

static void eval_all(const ChebTable *t, double u, double *out) {
    _Static_assert(PAIRS == 3, "eval_all keeps three pairs in registers");
    const Pair u2 = {2.0 * u, 2.0 * u}, zero = {0.0, 0.0};
    Pair a0 = zero, a1 = zero, a2 = zero, b0 = zero, b1 = zero, b2 = zero, v;
    for (int j = N; j >= 1; j--) {
        const double *c = t->coef[j];
        v = u2 * a0 - b0 + (Pair){c[0], c[1]}, b0 = a0, a0 = v;
        v = u2 * a1 - b1 + (Pair){c[2], c[3]}, b1 = a1, a1 = v;
        v = u2 * a2 - b2 + (Pair){c[4], c[5]}, b2 = a2, a2 = v;
    }
    const Pair uu = {u, u};
    Pair r[PAIRS] = {uu * a0 - b0, uu * a1 - b1, uu * a2 - b2};
    for (int i = 0; i < t->n; i++) out[i] = r[i / 2][i % 2] + t->coef[0][i];
}

void cheb_eval(const ChebTable *t, double x, double *out) {
    eval_all(t, (2.0 * x - (t->a + t->b)) / (t->b - t->a), out);
}

int cheb_fit(ChebTable *t, VectorFn f, void *ctx, int n, double a, double b) {
    double values[N + 1][CHEB_MAX_FUNCS], cosines[2 * N];
    t->n = 0;
    t->max_error = INFINITY;
    if (n < 1 || n > CHEB_MAX_FUNCS || !(b > a)) return -1;
    t->a = a, t->b = b;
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
        for (int i = n; i < CHEB_MAX_FUNCS; i++) t->coef[j][i] = 0.0;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int k = 0; k <= N; k++) {
                double w = (k == 0 || k == N) ? 0.5 : 1.0;
                s += w * values[k][i] * cosines[(j * k) % (2 * N)];
            }
            t->coef[j][i] = s * (2.0 / N) * ((j == 0 || j == N) ? 0.5 : 1.0);
        }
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
