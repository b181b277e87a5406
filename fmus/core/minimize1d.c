#include "minimize1d.h"

#include <math.h>

#define GOLDEN 0.3819660112501051 /* (3 - sqrt 5) / 2 */

double minimize1d(ScalarFn f, void *ctx, double a, double b, double tol, int max_evals,
                  double *fmin) {
    double x = a + GOLDEN * (b - a), w = x, v = x;
    double fx = f(ctx, x), fw = fx, fv = fx;
    double d = 0.0, e = 0.0;
    int evals = 1;
    while (evals < max_evals) {
        double m = 0.5 * (a + b);
        double tol1 = tol + 1e-15 * fabs(x), tol2 = 2.0 * tol1;
        if (fabs(x - m) <= tol2 - 0.5 * (b - a)) break;
        int golden = 1;
        if (fabs(e) > tol1) { /* try a parabola through x, w, v */
            double r = (x - w) * (fx - fv), q = (x - v) * (fx - fw), p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if (q > 0.0) p = -p;
            q = fabs(q);
            double e_old = e;
            e = d;
            if (fabs(p) < fabs(0.5 * q * e_old) && p > q * (a - x) && p < q * (b - x)) {
                d = p / q;
                double u = x + d;
                if (u - a < tol2 || b - u < tol2) d = x < m ? tol1 : -tol1;
                golden = 0;
            }
        }
        if (golden) {
            e = (x < m) ? b - x : a - x;
            d = GOLDEN * e;
        }
        double u = x + (fabs(d) >= tol1 ? d : (d > 0.0 ? tol1 : -tol1));
        double fu = f(ctx, u);
        evals++;
        if (fu <= fx) {
            if (u < x) b = x; else a = x;
            v = w, fv = fw;
            w = x, fw = fx;
            x = u, fx = fu;
        } else {
            if (u < x) a = u; else b = u;
            if (fu <= fw || w == x) {
                v = w, fv = fw;
                w = u, fw = fu;
            } else if (fu <= fv || v == x || v == w) {
                v = u, fv = fu;
            }
        }
    }
    *fmin = fx;
    return x;
}
