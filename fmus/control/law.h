/* The control law at a measured state (Tilli et al. Sec. 4):
 *   u = tau_0 + tau_v v,   tau_0 = -f_y / g_y,  tau_v = 1 / g_y           (paper eq. i_o_lin)
 *   v = -(1/Rc) (2 xd g_v(x, e) / alpha(x), 0, 1) P(s) zeta,  zeta = (I, e, ed)   (eq. v_law)
 * with the phase s from projecting (x, xd) onto the orbit, so the law is orbital, not tied
 * to the clock; and the state a delay ahead under the held u, to evaluate it there. */
#ifndef CONTROL_LAW_H
#define CONTROL_LAW_H

#include "../core/model.h"
#include "orbit.h"
#include "riccati.h"

typedef struct {
    double u, v, tau0, e, ed, Iv, s, dist, P[6];
    double f[2], g[2]; /* the plant's chi_dd = f + g u at the state */
} Law;

/* The law at the plant state st = (x, y, xd, yd); MODEL_ERROR (inst_fail_as) outside the
 * workspace, where g_y = 0, or outside the controller's range in x. *node: where the
 * projection's search starts and the nearest orbit table node found (project). */
int law_evaluate(Instance *inst, const Riccati *r, const double st[4], int *node, Law *out);
/* The state dt ahead of st under the held u = now->u (classical Runge-Kutta, steps of at most
 * 0.5 ms, on the controller's model of the plant; now is the law at st, whose plant terms
 * are the first stage's). */
int law_predict(Instance *inst, const LinkageParams *p, const double st[4], const Law *now,
                double dt, double out[4]);

#endif
