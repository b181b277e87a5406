/* The transverse linearization of the partially linearized plant along the orbit
 * (Shiriaev, Perram, Canudas-de-Wit 2005; Tilli et al. Sec. 4), in zeta = (I, e, edot):
 *     zeta' = A(t) zeta + B(t) v,   A = [a; 0 0 1; 0 0 0],  B = (b1, 0, 1),
 * from the factorization of F(x, xd, e, ed, v) = alpha(x) xdd + beta(x) xd^2 + gamma(x) with
 * xdd = f_x + g_x (tau_0 + tau_v v) at y = r_y + e, yd = ed (alpha, beta, gamma at y = r_y). */
#ifndef CONTROL_TRANSVERSE_H
#define CONTROL_TRANSVERSE_H

#include "../linkage/linkage.h"
#include "orbit.h"

typedef struct {
    double alpha, beta, gamma;
    double g_e, g_ed, g_v; /* dF/de, dF/ded, dF/dv = alpha g_x / g_y at e = ed = v = 0 */
} Transverse;

/* The terms at (x, xd) on y = ry; the two derivatives are complex steps of the linkage's
 * minimal form (F is quadratic in ed, so the step in ed is exact too). Nonzero if the
 * kinematics fail there. */
int transverse(const LinkageParams *p, double ry, double x, double xd, Transverse *tr);
/* The first row a of A(t) and b1 of B(t) on the orbit at time t (and the terms there, if
 * tr is not NULL). Nonzero if the orbit point is outside the domain. */
int transverse_coefficients(const Orbit *o, double t, double a[3], double *b1, Transverse *tr);
/* The full A from its first row. */
void transverse_A(const double a[3], double A[3][3]);

#endif
