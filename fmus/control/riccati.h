/* The periodic Riccati equation of the transverse linearization,
 *     dP/dt = -(A'P + PA + Qc - P B B' P / Rc),
 * integrated backward over [0, T_q], pass after pass from P(T_q) = 0, until P(0) = P(T_q) to
 * a relative tolerance; P tabulated at the orbit's nodes (cubic Hermite in between, with
 * dP/dt there). Then the closed-loop Floquet multipliers: the eigenvalues of the monodromy
 * matrix of A - B B' P / Rc over one period. Work limits in right-hand-side evaluations: per
 * pass, for all passes, for the monodromy matrix. */
#ifndef CONTROL_RICCATI_H
#define CONTROL_RICCATI_H

#include "../core/model.h"
#include "../core/stepper.h"
#include "orbit.h"

#define RICCATI_PASS_RHS 60000L  /* one backward Riccati pass */
#define RICCATI_RHS 120000L      /* all Riccati passes together */
#define FLOQUET_RHS 60000L       /* the monodromy matrix */

typedef struct {
    const Orbit *orbit;
    double Q[3], Rc;              /* Qc = diag(Q) */
    /* P(t) at the orbit nodes (upper triangle, linalg3.h) and its derivative */
    double P[ORBIT_N + 1][6], dP[ORBIT_N + 1][6];
    double residual, Pmin;
    int passes;
    double floq_re[3], floq_im[3];
    /* the integrators: created once (riccati_create), kept across Reset (riccati_free) */
    Stepper *pass, *monodromy;
} Riccati;

/* The integrators; nonzero if out of memory. Idempotent. */
int riccati_create(Riccati *r);
void riccati_free(Riccati *r);

/* P on the orbit o with the weights Qc = diag(Q), Rc: at most max_passes passes, until the
 * relative change of P(0) is at most tol. MODEL_OK or MODEL_ERROR (inst_fail_as). */
int riccati_solve(Instance *inst, Riccati *r, const Orbit *o, const double Q[3], double Rc,
                  double tol, int max_passes);
/* The closed-loop monodromy matrix and its eigenvalues (floq_re, floq_im), after riccati_solve. */
int riccati_floquet(Instance *inst, Riccati *r);
/* P at time t on the orbit (periodic). */
void riccati_at(const Riccati *r, double t, double P[6]);

#endif
