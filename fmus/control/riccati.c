/* The periodic Riccati solution and the closed-loop Floquet multipliers (riccati.h). */
#include "riccati.h"

#include <math.h>
#include <stdio.h>

#include "control.h"
#include "linalg3.h"
#include "transverse.h"

/* ------------------------------------------------------------------ the problems */

/* dP/dt = -(A'P + PA + Qc - P B B' P / Rc) */
static int riccati_rhs(const Riccati *r, double t, const double *p6, double *dp6) {
    double a[3], b1, A[3][3], P[3][3], B[3];
    if (transverse_coefficients(r->orbit, t, a, &b1, NULL) != 0) return -1;
    transverse_A(a, A);
    B[0] = b1, B[1] = 0.0, B[2] = 1.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) P[i][j] = p6[sym3(i, j)];
    double PB[3];
    for (int i = 0; i < 3; i++) PB[i] = P[i][0] * B[0] + P[i][2];
    for (int i = 0; i < 3; i++) {
        for (int j = i; j < 3; j++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) s += A[k][i] * P[k][j] + P[i][k] * A[k][j];
            if (i == j) s += r->Q[i];
            s -= PB[i] * PB[j] / r->Rc;
            dp6[sym3(i, j)] = -s;
        }
    }
    return 0;
}

/* dPhi/dt = (A - B B' P / Rc) Phi, Phi row-major */
static int floquet_rhs(const Riccati *r, double t, const double *phi, double *dphi) {
    double a[3], b1, A[3][3], p6[6], B[3], K[3];
    if (transverse_coefficients(r->orbit, t, a, &b1, NULL) != 0) return -1;
    transverse_A(a, A);
    riccati_at(r, t, p6);
    B[0] = b1, B[1] = 0.0, B[2] = 1.0;
    for (int j = 0; j < 3; j++)
        K[j] = (B[0] * p6[sym3(0, j)] + B[2] * p6[sym3(2, j)]) / r->Rc;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) A[i][j] -= B[i] * K[j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) s += A[i][k] * phi[3 * k + j];
            dphi[3 * i + j] = s;
        }
    return 0;
}

static int pass_rhs(void *user, double t, const double *y, double *dy) {
    return riccati_rhs(user, t, y, dy) == 0 ? STEPPER_CB_OK : STEPPER_CB_RECOVERABLE;
}

static int monodromy_rhs(void *user, double t, const double *y, double *dy) {
    return floquet_rhs(user, t, y, dy) == 0 ? STEPPER_CB_OK : STEPPER_CB_RECOVERABLE;
}

static Stepper *new_stepper(Riccati *r, int n, int (*rhs)(void *, double, const double *, double *)) {
    const StepperConfig config = {
        .method = STEP_CVODE_ADAMS_FP,
        .n = n,
        .n_vector = CONTROL_N_VECTOR,
        .max_steps = CONTROL_MAX_STEPS,
        .native_loop = 1,
    };
    const StepperCallbacks callbacks = {.rhs = rhs};
    return stepper_new(&config, &callbacks, r);
}

int riccati_create(Riccati *r) {
    if (!r->pass) r->pass = new_stepper(r, 6, pass_rhs);
    if (!r->monodromy) r->monodromy = new_stepper(r, 9, monodromy_rhs);
    return r->pass && r->monodromy ? 0 : -1;
}

void riccati_free(Riccati *r) {
    stepper_free(r->pass);
    stepper_free(r->monodromy);
    r->pass = r->monodromy = NULL;
}

void riccati_at(const Riccati *r, double t, double P[6]) {
    int k;
    double s;
    orbit_locate(r->orbit, t, &k, &s);
    for (int j = 0; j < 6; j++)
        P[j] = orbit_hermite(s, r->orbit->h, r->P[k][j], r->dP[k][j], r->P[k + 1][j], r->dP[k + 1][j]);
}

/* ------------------------------------------------------------------ solving */

/* the weights, for the messages of a Riccati failure */
static void weights(const Riccati *r, char *buf, size_t size) {
    snprintf(buf, size, "Qc_I = %g, Qc_e = %g, Qc_edot = %g, Rc = %g", r->Q[0], r->Q[1], r->Q[2], r->Rc);
}

/* backward passes until P(0) = P(T_q), within RICCATI_PASS_RHS evaluations per pass and
 * RICCATI_RHS for all of them */
int riccati_solve(Instance *inst, Riccati *r, const Orbit *o, const double Q[3], double Rc,
                  double tol, int max_passes) {
    r->orbit = o;
    for (int i = 0; i < 3; i++) r->Q[i] = Q[i];
    r->Rc = Rc;
    double PT[6] = {0, 0, 0, 0, 0, 0}, atol[6];
    for (int j = 0; j < 6; j++) atol[j] = 1e-9;
    Stepper *s = r->pass;
    double *y = stepper_y(s);
    char w[160];
    weights(r, w, sizeof w);
    long total = RICCATI_RHS;
    r->residual = HUGE_VAL;
    double before = HUGE_VAL; /* the residual of the pass before */
    int stalled = 0;          /* passes in a row that left the residual as it was */
    for (r->passes = 1; r->passes <= max_passes; r->passes++) {
        long limit = total < RICCATI_PASS_RHS ? total : RICCATI_PASS_RHS;
        for (int j = 0; j < 6; j++) y[j] = PT[j];
        int flag = stepper_start(s, o->T, 1e-11, atol);
        stepper_limit(s, limit);
        if (flag != 0)
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start Riccati pass %d (flag %d)",
                                r->passes, flag);
        for (int k = ORBIT_N; k >= 0; k--) {
            double t = o->T;
            if (k < ORBIT_N) {
                double tk = k == 0 ? 0.0 : k * o->h;
                StepperResult res = stepper_advance(s, tk, 0.0, &t, NULL);
                int budget_hit = res != STEPPER_REACHED && stepper_work_limit(s) == STEPPER_LIMIT_RHS;
                if (budget_hit && limit < RICCATI_PASS_RHS)
                    return inst_fail_as(inst, CAT_WORK_LIMIT, "the periodic Riccati equation did not "
                                        "converge within the work limit of %ld right-hand-side "
                                        "evaluations for all passes (pass %d stopped at t = %.6g of "
                                        "T_q = %.6g; residual %.3g after the pass before): it converges "
                                        "too slowly for these weights (%s)", RICCATI_RHS, r->passes,
                                        t, o->T, r->residual, w);
                if (budget_hit)
                    return inst_fail_as(inst, CAT_WORK_LIMIT, "Riccati pass %d did not reach t = 0 "
                                        "within the work limit of %ld right-hand-side evaluations "
                                        "(stopped at t = %.6g of T_q = %.6g): the equation is too stiff "
                                        "for these weights (%s: is Rc too small or a Qc too large?)",
                                        r->passes, RICCATI_PASS_RHS, t, o->T, w);
                if (res != STEPPER_REACHED)
                    return inst_fail_as(inst, CAT_SOLVER_FAILURE, "Riccati pass %d: CVODE flag %d at "
                                        "t = %.6g of T_q = %.6g (%s): %s", r->passes, stepper_flag(s), t,
                                        o->T, w, stepper_message(s));
            }
            for (int j = 0; j < 6; j++) r->P[k][j] = k == ORBIT_N ? PT[j] : y[j];
        }
        long used, steps;
        stepper_counts(s, &used, &steps);
        total -= used;
        double diff = 0.0, scale = 0.0;
        for (int j = 0; j < 6; j++) {
            if (!isfinite(r->P[0][j]))
                return inst_fail_as(inst, CAT_NON_FINITE, "Riccati pass %d: P(0) is not finite (%s)",
                                    r->passes, w);
            diff = fmax(diff, fabs(r->P[0][j] - PT[j]));
            scale = fmax(scale, fabs(r->P[0][j]));
            PT[j] = r->P[0][j];
        }
        before = r->residual;
        r->residual = scale > 0 ? diff / scale : HUGE_VAL;
        if (r->residual <= tol) break;
        /* P(0) growing by the same amount every pass (residual 1/k): no periodic solution */
        if (r->passes >= 4 && fabs(r->residual * r->passes - 1.0) < 0.02 &&
            fabs(before * (r->passes - 1) - 1.0) < 0.02)
            return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati equation has no periodic "
                                "solution: P(0) grows by the same amount in every backward pass "
                                "(residual %.3g after %d passes, %s), so the transverse linearization "
                                "of this orbit cannot be stabilized with these weights", r->residual,
                                r->passes, w);
        /* stagnation: the passes no longer reduce the residual (rounding at these weights) */
        stalled = r->residual < 1e-3 && r->residual > 0.999 * before ? stalled + 1 : 0;
        if (stalled >= 3)
            return inst_fail_as(inst, CAT_RICCATI, "the backward Riccati passes stagnate at "
                                "max|P(0) - P(T_q)| / max|P(0)| = %.3g > riccati_tolerance = %.3g after "
                                "%d passes (%s): P cannot be resolved to that tolerance; raise "
                                "riccati_tolerance or bring the weights closer together", r->residual,
                                tol, r->passes, w);
        if (total <= 0 && r->passes < max_passes)
            return inst_fail_as(inst, CAT_WORK_LIMIT, "the periodic Riccati equation did not converge "
                                "within the work limit of %ld right-hand-side evaluations for all passes "
                                "(%d passes, residual %.3g > riccati_tolerance = %.3g): it converges too "
                                "slowly for these weights (%s)", RICCATI_RHS, r->passes, r->residual,
                                tol, w);
    }
    if (r->passes <= max_passes) /* converged: dP/dt at the nodes, for the interpolation of P */
        for (int k = 0; k <= ORBIT_N; k++)
            if (riccati_rhs(r, k * o->h, r->P[k], r->dP[k]) != 0)
                return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the periodic Riccati solution: the orbit "
                                    "leaves the domain N at t = %.6g", k * o->h);
    if (r->passes > max_passes) {
        r->passes = max_passes;
        return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati equation did not converge in "
                            "max_passes = %d backward passes: max|P(0) - P(T_q)| / max|P(0)| = %.3g > "
                            "riccati_tolerance = %.3g (%s)", max_passes, r->residual, tol, w);
    }
    r->Pmin = HUGE_VAL;
    for (int k = 0; k <= ORBIT_N; k++) r->Pmin = fmin(r->Pmin, sym3_min_eig(r->P[k]));
    if (!(r->Pmin > 0))
        return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati solution is not positive definite: "
                            "smallest eigenvalue %.6g (%s; is (A, B) controllable?)", r->Pmin, w);
    return MODEL_OK;
}

/* the monodromy matrix of the closed-loop transverse system and its eigenvalues */
int riccati_floquet(Instance *inst, Riccati *r) {
    const Orbit *o = r->orbit;
    Stepper *s = r->monodromy;
    double atol[9], t = 0.0;
    double *phi = stepper_y(s);
    for (int j = 0; j < 9; j++) atol[j] = 1e-13, phi[j] = j % 4 == 0 ? 1.0 : 0.0;
    int flag = stepper_start(s, 0.0, 1e-11, atol);
    stepper_limit(s, FLOQUET_RHS);
    if (flag != 0 || stepper_advance(s, o->T, o->T, &t, NULL) != STEPPER_REACHED) {
        char why[200];
        if (stepper_work_limit(s) == STEPPER_LIMIT_RHS)
            snprintf(why, sizeof why, "the work limit of %ld right-hand-side evaluations was reached",
                     FLOQUET_RHS);
        else
            snprintf(why, sizeof why, "%.150s", stepper_message(s));
        return inst_fail_as(inst, stepper_work_limit(s) == STEPPER_LIMIT_RHS ? CAT_WORK_LIMIT
                            : CAT_SOLVER_FAILURE, "closed-loop monodromy: CVODE flag %d at t = %.6g of "
                            "T_q = %.6g: %s", flag != 0 ? flag : stepper_flag(s), t, o->T, why);
    }
    for (int j = 0; j < 9; j++)
        if (!isfinite(phi[j]))
            return inst_fail_as(inst, CAT_NON_FINITE, "closed-loop monodromy matrix is not finite");
    eig3(phi, r->floq_re, r->floq_im);
    return MODEL_OK;
}
