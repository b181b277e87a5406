/* 3x3 linear algebra of the controller (linalg3.h). */
#include "linalg3.h"

#include <math.h>

#include "../linkage/linkage.h" /* LINKAGE_PI */

/* eigenvalues of a symmetric 3x3 matrix (closed form); returns the smallest */
double sym3_min_eig(const double p6[6]) {
    double a00 = p6[0], a01 = p6[1], a02 = p6[2], a11 = p6[3], a12 = p6[4], a22 = p6[5];
    double p1 = a01 * a01 + a02 * a02 + a12 * a12;
    if (p1 == 0.0) return fmin(a00, fmin(a11, a22));
    double q = (a00 + a11 + a22) / 3.0;
    double p2 = (a00 - q) * (a00 - q) + (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + 2.0 * p1;
    double p = sqrt(p2 / 6.0);
    double b00 = (a00 - q) / p, b11 = (a11 - q) / p, b22 = (a22 - q) / p;
    double b01 = a01 / p, b02 = a02 / p, b12 = a12 / p;
    double det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) +
                 b02 * (b01 * b12 - b11 * b02);
    double r = fmax(-1.0, fmin(1.0, det / 2.0));
    double phi = acos(r) / 3.0;
    return q + 2.0 * p * cos(phi + 2.0 * LINKAGE_PI / 3.0);
}

/* eigenvalues of a general 3x3 matrix: one real root of the characteristic polynomial by
 * bisection + Newton, the other two from the deflated quadratic; sorted by modulus, largest
 * first, a complex pair with the positive imaginary part first */
void eig3(const double M[9], double re[3], double im[3]) {
    double tr = M[0] + M[4] + M[8];
    double minors = M[0] * M[4] - M[1] * M[3] + M[0] * M[8] - M[2] * M[6] + M[4] * M[8] - M[5] * M[7];
    double det = M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
                 M[2] * (M[3] * M[7] - M[4] * M[6]);
    /* p(l) = l^3 - tr l^2 + minors l - det */
    double a = -tr, b = minors, c = -det;
    double bound = 1.0 + fmax(fabs(a), fmax(fabs(b), fabs(c)));
    double lo = -bound, hi = bound;
    for (int it = 0; it < 200; it++) {
        double mid = 0.5 * (lo + hi);
        double pm = ((mid + a) * mid + b) * mid + c;
        if (pm > 0) hi = mid; else lo = mid;
    }
    double r = 0.5 * (lo + hi);
    for (int it = 0; it < 3; it++) {
        double pv = ((r + a) * r + b) * r + c, dv = (3 * r + 2 * a) * r + b;
        if (dv != 0.0) r -= pv / dv;
    }
    /* l^3 + a l^2 + b l + c = (l - r)(l^2 + p l + q) */
    double pq = a + r, qq = b + r * pq;
    double disc = pq * pq / 4.0 - qq;
    double lr[3], li[3];
    lr[0] = r, li[0] = 0.0;
    if (disc >= 0) {
        double s = sqrt(disc);
        lr[1] = -pq / 2.0 + s, li[1] = 0.0;
        lr[2] = -pq / 2.0 - s, li[2] = 0.0;
    } else {
        double s = sqrt(-disc);
        lr[1] = -pq / 2.0, li[1] = s;
        lr[2] = -pq / 2.0, li[2] = -s;
    }
    int idx[3] = {0, 1, 2};
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++) {
            double mi = hypot(lr[idx[i]], li[idx[i]]), mj = hypot(lr[idx[j]], li[idx[j]]);
            if (mj > mi * (1 + 1e-12) || (fabs(mj - mi) <= 1e-12 * mi && li[idx[j]] > li[idx[i]])) {
                int tmp = idx[i];
                idx[i] = idx[j];
                idx[j] = tmp;
            }
        }
    for (int i = 0; i < 3; i++) re[i] = lr[idx[i]], im[i] = li[idx[i]];
}
