/* Fits core/chebyshev.c's table to six closed-form functions and prints, as JSON, how well
 * each evaluation path reproduces them, for tests/fmus/test_chebyshev.py:
 *   cheb_probe a b n
 * fits the first n (1..6) of exp(x), 1/(3 - x), sin(5 x), atan(x), sqrt(2 + x), 1/(1 + x^2)
 * on [a, b] and evaluates at 2001 points across it (the ends included): for each function
 * the largest error of cheb_eval (the path this CPU takes) and of cheb_eval_pairs, relative
 * to max |f| on the nodes, and the largest difference between the two paths. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../core/chebyshev.h"

static void exact(double x, double *f) {
    f[0] = exp(x), f[1] = 1.0 / (3.0 - x), f[2] = sin(5.0 * x);
    f[3] = atan(x), f[4] = sqrt(2.0 + x), f[5] = 1.0 / (1.0 + x * x);
}

static int functions(void *ctx, double x, double *out) {
    const int n = *(const int *)ctx;
    double f[CHEB_MAX_FUNCS];
    exact(x, f);
    for (int i = 0; i < n; i++) out[i] = f[i];
    return isfinite(f[1]) && isfinite(f[4]) ? 0 : -1;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: cheb_probe a b n\n");
        return 2;
    }
    const double a = strtod(argv[1], NULL), b = strtod(argv[2], NULL);
    int n = atoi(argv[3]);
    ChebTable t;
    const int rc = cheb_fit(&t, functions, &n, n, a, b);
    printf("{\"fit\": %d, \"n\": %d, \"fused\": %d, \"max_error\": %.17g", rc, t.n, t.fused,
           t.max_error);
    if (rc == 0) {
        double err[CHEB_MAX_FUNCS] = {0}, err_pairs[CHEB_MAX_FUNCS] = {0};
        double diff[CHEB_MAX_FUNCS] = {0};
        double beyond = 0.0; /* the slots from n on, which the contract says are 0 */
        for (int k = 0; k <= 2000; k++) {
            const double x = k == 2000 ? b : a + (b - a) * k / 2000.0;
            double f[CHEB_MAX_FUNCS], g[CHEB_MAX_FUNCS], h[CHEB_MAX_FUNCS];
            exact(x, f);
            cheb_eval(&t, x, g);
            cheb_eval_pairs(&t, x, h);
            for (int i = 0; i < n; i++) {
                err[i] = fmax(err[i], fabs(g[i] - f[i]) / t.scale[i]);
                err_pairs[i] = fmax(err_pairs[i], fabs(h[i] - f[i]) / t.scale[i]);
                diff[i] = fmax(diff[i], fabs(g[i] - h[i]) / t.scale[i]);
            }
            for (int i = n; i < CHEB_MAX_FUNCS; i++)
                beyond = fmax(beyond, fmax(fabs(g[i]), fabs(h[i])));
        }
        const char *names[3] = {"error", "error_pairs", "paths_differ"};
        const double *rows[3] = {err, err_pairs, diff};
        for (int r = 0; r < 3; r++) {
            printf(", \"%s\": [", names[r]);
            for (int i = 0; i < n; i++) printf("%.17g%s", rows[r][i], i + 1 < n ? ", " : "]");
        }
        printf(", \"beyond_n\": %.17g", beyond);
    }
    printf("}\n");
    return 0;
}
