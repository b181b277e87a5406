/* CVODE and ARKODE ERKStep behind one small interface (see stepper.h). */
#include "stepper.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arkode/arkode_erkstep.h>
#include "erk_tables.h"
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_version.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>
#include <sunmatrix/sunmatrix_dense.h>

struct Stepper {
    StepperConfig cfg;
    StepperCallbacks cb;
    void *user;
    SUNContext ctx;
    void *mem;          /* CVODE or ERKStep memory */
    void *probe;        /* ERKStep: a second memory for one exact step to an output time */
    N_Vector y, atol, scratch, probe_y;
    N_Vector y_done;    /* the state at t_done (the end of the last internal step) */
    SUNMatrix jac;      /* CVODE only */
    SUNLinearSolver ls;
    SUNNonlinearSolver nls; /* fixed-point iteration for STEP_CVODE_ADAMS_FP */
    int initialised;    /* the first start has called *Init (later ones re-initialise) */
    double t;           /* time of stepper_y */
    double t_done;      /* end of the last internal step (reported to on_step) */
    double t_begun;     /* its beginning: the dense output covers [t_begun, t_done] */
    double t_piece;     /* on_step has seen the trajectory up to here (<= t_done, and never
                         * past the target of an advance) */
    int root_pending;   /* a root found past the target, returned once a target reaches it */
    double t_root;
    int *root_which;    /* n_roots: which root functions crossed at t_root */
    long rhs_evals, rhs_budget;
    int stage_limit;    /* rhs_budget holds for every advance until the next start (stepper_limit) */
    int work_limit;     /* the last failure was a work limit: STEPPER_LIMIT_RHS or _STEPS */
    int flag;           /* the integrator's flag of the last advance */
    long steps;         /* internal steps towards target: the work limits hold per target, also
                         * across the returns at roots on the way */
    double target;
    double h0;          /* first step of a start (0: the integrator's estimate) */
    int recoverable;    /* the last failure was a recoverable right-hand side (ERK retries) */
    int retries;        /* ERK: shorter steps tried since the last accepted one */
    char message[256];
};

static void set_message(Stepper *s, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void set_message(Stepper *s, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->message, sizeof s->message, fmt, ap);
    va_end(ap);
}

static int is_cvode(const Stepper *s) { return s->cfg.method != STEP_ERK; }

/* ---------------------------------------------------------------- SUNDIALS callbacks */

#if SUNDIALS_VERSION_MAJOR >= 7
static void on_error(int line, const char *func, const char *file, const char *msg,
                     SUNErrCode code, void *user, SUNContext ctx) {
    (void)line, (void)file, (void)code, (void)ctx;
    Stepper *s = user;
    if (s->message[0] == '\0') set_message(s, "%s: %s", func, msg);
}
#else
static void on_error(int code, const char *module, const char *func, char *msg, void *user) {
    (void)code, (void)module;
    Stepper *s = user;
    if (s->message[0] == '\0') set_message(s, "%s: %s", func, msg);
}
#endif

static int rhs_adapter(sunrealtype t, N_Vector y, N_Vector ydot, void *user) {
    Stepper *s = user;
    if (++s->rhs_evals > s->rhs_budget) {
        if (s->stage_limit)
            set_message(s, "the work limit of %ld right-hand-side evaluations was reached at "
                        "t = %.9g", s->rhs_budget, t);
        else
            set_message(s, "the work limit of %ld right-hand-side evaluations per communication step "
                        "was reached at t = %.9g: the motion is too fast or stiff for this step (take "
                        "shorter communication steps)", s->cfg.max_rhs, t);
        s->work_limit = STEPPER_LIMIT_RHS;
        return -1;
    }
    double *dy = N_VGetArrayPointer(ydot);
    for (int i = s->cfg.n; i < s->cfg.n_vector; i++) dy[i] = 0.0; /* the padding stays zero */
    int rc = s->cb.rhs(s->user, t, N_VGetArrayPointer(y), dy);
    if (rc != STEPPER_CB_OK) {
        s->recoverable = rc == STEPPER_CB_RECOVERABLE;
        return rc;
    }
    for (int i = 0; i < s->cfg.n; i++) {
        if (!isfinite(dy[i])) {
            set_message(s, "the derivative of state %d is not finite at t = %.9g", i, t);
            s->recoverable = 1;
            return STEPPER_CB_RECOVERABLE;
        }
    }
    return 0;
}

static int roots_adapter(sunrealtype t, N_Vector y, sunrealtype *g, void *user) {
    Stepper *s = user;
    return s->cb.roots(s->user, t, N_VGetArrayPointer(y), g) == STEPPER_CB_OK ? 0 : -1;
}

/* ---------------------------------------------------------------- small vectors */

/* z = sum c[i] X[i] for the few states of an FMU: every Runge-Kutta stage is one. The serial
 * vector's version reads and writes z once per term; this one keeps the sums in registers.
 * The same products added in the same order: the same result, bit for bit (but for the sign
 * of a zero: 0 + -0 is +0). */
static inline void combine(int nvec, const sunrealtype *c, N_Vector *X, sunrealtype *z, int n) {
    sunrealtype acc[8] = {0.0};
    for (int i = 0; i < nvec; i++) {
        const sunrealtype *x = NV_DATA_S(X[i]), ci = c[i];
        for (int j = 0; j < n; j++) acc[j] += ci * x[j];
    }
    for (int j = 0; j < n; j++) z[j] = acc[j];
}

#define COMBINE(n) case n: combine(nvec, c, X, z, n); return 0;

static int linear_combination(int nvec, sunrealtype *c, N_Vector *X, N_Vector out) {
    sunrealtype *z = NV_DATA_S(out);
    if (nvec < 1) return -1;
    switch (NV_LENGTH_S(out)) { /* a constant length per case: the loops unrolled */
        COMBINE(1) COMBINE(2) COMBINE(3) COMBINE(4) COMBINE(5) COMBINE(6) COMBINE(7) COMBINE(8)
        default: return N_VLinearCombination_Serial(nvec, c, X, out);
    }
}

/* ---------------------------------------------------------------- life cycle */

Stepper *stepper_new(const StepperConfig *config, const StepperCallbacks *callbacks, void *user) {
    Stepper *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->cfg = *config;
    s->cb = *callbacks;
    s->user = user;
    if (s->cfg.max_rhs <= 0) s->cfg.max_rhs = 30 * s->cfg.max_steps;
    if (s->cfg.n_vector < s->cfg.n) s->cfg.n_vector = s->cfg.n;
    if (s->cfg.native_loop) s->cb.on_step = NULL;
#if SUNDIALS_VERSION_MAJOR >= 7
    if (SUNContext_Create(SUN_COMM_NULL, &s->ctx)) goto fail;
    SUNContext_ClearErrHandlers(s->ctx);
    SUNContext_PushErrHandler(s->ctx, on_error, s);
#else
    if (SUNContext_Create(NULL, &s->ctx)) goto fail;
#endif
    int n = s->cfg.n_vector;
    s->y = N_VNew_Serial(n, s->ctx);
    s->atol = N_VNew_Serial(n, s->ctx);
    s->scratch = N_VNew_Serial(n, s->ctx);
    s->probe_y = N_VNew_Serial(n, s->ctx);
    s->y_done = N_VNew_Serial(n, s->ctx);
    if (!s->y || !s->atol || !s->scratch || !s->probe_y || !s->y_done) goto fail;
    if (s->cfg.n_roots > 0) {
        s->root_which = calloc((size_t)s->cfg.n_roots, sizeof *s->root_which);
        if (!s->root_which) goto fail;
    }
    N_VConst(0.0, s->y);
    /* one loop per linear combination of stages instead of a chain of axpys; the
     * integrators clone their work vectors from y */
    if (N_VEnableFusedOps_Serial(s->y, SUNTRUE) != 0) goto fail;
    s->y->ops->nvlinearcombination = linear_combination;
    if (s->cfg.method == STEP_CVODE_ADAMS_FP) {
        s->nls = SUNNonlinSol_FixedPoint(s->y, 0, s->ctx);
        s->mem = CVodeCreate(CV_ADAMS, s->ctx);
        if (!s->nls || !s->mem) goto fail;
    } else if (is_cvode(s)) {
        s->jac = SUNDenseMatrix(n, n, s->ctx);
        if (!s->jac) goto fail;
        s->ls = SUNLinSol_Dense(s->y, s->jac, s->ctx);
        s->mem = CVodeCreate(s->cfg.method == STEP_CVODE_BDF ? CV_BDF : CV_ADAMS, s->ctx);
        if (!s->ls || !s->mem) goto fail;
    }
    return s;
fail:
    stepper_free(s);
    return NULL;
}

void stepper_free(Stepper *s) {
    if (!s) return;
    if (s->mem) {
        if (is_cvode(s)) CVodeFree(&s->mem);
        else ERKStepFree(&s->mem);
    }
    if (s->probe) ERKStepFree(&s->probe);
    if (s->ls) SUNLinSolFree(s->ls);
    if (s->nls) SUNNonlinSolFree(s->nls);
    if (s->jac) SUNMatDestroy(s->jac);
    if (s->scratch) N_VDestroy(s->scratch);
    if (s->probe_y) N_VDestroy(s->probe_y);
    if (s->y_done) N_VDestroy(s->y_done);
    free(s->root_which);
    if (s->atol) N_VDestroy(s->atol);
    if (s->y) N_VDestroy(s->y);
    if (s->ctx) SUNContext_Free(&s->ctx);
    free(s);
}

double *stepper_y(Stepper *s) { return N_VGetArrayPointer(s->y); }
const char *stepper_message(const Stepper *s) { return s->message; }

static int start_cvode(Stepper *s, double t) {
    int flag;
    if (s->initialised) return CVodeReInit(s->mem, t, s->y);
    flag = CVodeInit(s->mem, rhs_adapter, t, s->y);
    if (flag == CV_SUCCESS) flag = CVodeSetUserData(s->mem, s);
    if (flag == CV_SUCCESS)
        flag = s->nls ? CVodeSetNonlinearSolver(s->mem, s->nls) : CVodeSetLinearSolver(s->mem, s->ls, s->jac);
    if (flag == CV_SUCCESS) flag = CVodeSetMaxNumSteps(s->mem, s->cfg.max_steps);
    if (flag == CV_SUCCESS) flag = CVodeSetMaxHnilWarns(s->mem, -1);
    if (flag == CV_SUCCESS && s->cfg.max_order > 0) flag = CVodeSetMaxOrd(s->mem, s->cfg.max_order);
    if (flag == CV_SUCCESS && s->cfg.n_roots > 0) flag = CVodeRootInit(s->mem, s->cfg.n_roots, roots_adapter);
#if SUNDIALS_VERSION_MAJOR < 7
    if (flag == CV_SUCCESS) flag = CVodeSetErrHandlerFn(s->mem, on_error, s);
#endif
    return flag;
}

/* The Butcher table of the configuration on an ERKStep memory. */
static int set_table(const Stepper *s, void *mem) {
    if (s->cfg.erk_table == STEPPER_ERK_DP54) return ERKStepSetTableNum(mem, ARKODE_DORMAND_PRINCE_7_4_5);
    if (s->cfg.erk_table >= 0) return ERKStepSetTableNum(mem, (ARKODE_ERKTableID)s->cfg.erk_table);
    ARKodeButcherTable table =
        s->cfg.erk_table == STEPPER_ERK_PD87
            ? ARKodeButcherTable_Create(PD87_STAGES, PD87_ORDER, PD87_EMBEDDED_ORDER,
                                        (sunrealtype *)PD87_C, (sunrealtype *)PD87_A,
                                        (sunrealtype *)PD87_B, (sunrealtype *)PD87_D)
            : ARKodeButcherTable_Create(DOP853_STAGES, DOP853_ORDER, DOP853_EMBEDDED_ORDER,
                                        (sunrealtype *)DOP853_C, (sunrealtype *)DOP853_A,
                                        (sunrealtype *)DOP853_B, (sunrealtype *)DOP853_D);
    int flag = table ? ERKStepSetTable(mem, table) : -1; /* ERKStep keeps its own copy */
    ARKodeButcherTable_Free(table);
    return flag;
}

/* Re-initialise the ERKStep memory at (t, y) with first step h0 (ReInit resets the
 * interpolant; the controller and the table persist). */
static int reinit_erk(Stepper *s, double t, double h0) {
    int flag = ERKStepReInit(s->mem, rhs_adapter, t, s->y);
    if (flag == ARK_SUCCESS) flag = ERKStepSetInterpolantDegree(s->mem, 3);
    if (flag == ARK_SUCCESS) flag = ERKStepSetInitStep(s->mem, h0);
    return flag;
}

static int start_erk(Stepper *s, double t) {
    int flag;
    if (s->initialised) return reinit_erk(s, t, s->h0);
    s->mem = ERKStepCreate(rhs_adapter, t, s->y, s->ctx);
    if (!s->mem) return -1;
    flag = ERKStepSetUserData(s->mem, s);
    if (flag == ARK_SUCCESS) flag = set_table(s, s->mem);
    if (flag == ARK_SUCCESS) flag = ERKStepSetMaxNumSteps(s->mem, s->cfg.max_steps);
    if (flag == ARK_SUCCESS) flag = ERKStepSetMaxHnilWarns(s->mem, -1);
    /* cubic Hermite dense output: degrees 4 and 5 cost two more right-hand sides at every
     * evaluation (root finding evaluates it after every step) */
    if (flag == ARK_SUCCESS) flag = ERKStepSetInterpolantDegree(s->mem, 3);
    if (flag == ARK_SUCCESS) flag = ERKStepSetInitStep(s->mem, s->h0);
    if (flag == ARK_SUCCESS && s->cfg.erk_safety > 0.0) {
        /* I controller (ARKODE's method 2), default exponents; no dead band */
        flag = ERKStepSetAdaptivityMethod(s->mem, 2, 1, 0, NULL);
        if (flag == ARK_SUCCESS) flag = ERKStepSetSafetyFactor(s->mem, s->cfg.erk_safety);
        if (flag == ARK_SUCCESS) flag = ERKStepSetFixedStepBounds(s->mem, 1.0, 1.0);
    }
    if (flag == ARK_SUCCESS && s->cfg.n_roots > 0) flag = ERKStepRootInit(s->mem, s->cfg.n_roots, roots_adapter);
    if (flag == ARK_SUCCESS && s->cfg.n_roots > 0) flag = ERKStepSetNoInactiveRootWarn(s->mem);
#if SUNDIALS_VERSION_MAJOR < 7
    if (flag == ARK_SUCCESS) flag = ERKStepSetErrHandlerFn(s->mem, on_error, s);
#endif
    return flag;
}

int stepper_start(Stepper *s, double t, double rtol, const double *atol) {
    s->message[0] = '\0';
    double *y = N_VGetArrayPointer(s->y), *at = N_VGetArrayPointer(s->atol);
    for (int i = s->cfg.n; i < s->cfg.n_vector; i++) y[i] = 0.0, at[i] = 1.0;
    int flag = is_cvode(s) ? start_cvode(s, t) : start_erk(s, t);
    if (flag != 0) {
        if (s->message[0] == '\0') set_message(s, "the integrator could not start (flag %d)", flag);
        return flag;
    }
    s->initialised = 1;
    memcpy(at, atol, sizeof(double) * (size_t)s->cfg.n);
    flag = is_cvode(s) ? CVodeSVtolerances(s->mem, rtol, s->atol)
                       : ERKStepSVtolerances(s->mem, rtol, s->atol);
    if (flag != 0) set_message(s, "the tolerances were refused (flag %d)", flag);
    s->t = s->t_done = s->t_begun = s->t_piece = t;
    s->root_pending = 0;
    s->rhs_evals = 0;
    s->retries = 0;
    s->stage_limit = 0;
    s->target = NAN;
    return flag;
}

void stepper_first_step(Stepper *s, double h0) { s->h0 = h0 > 0.0 ? h0 : 0.0; }

void stepper_limit(Stepper *s, long max_rhs) {
    s->stage_limit = 1;
    s->rhs_budget = s->rhs_evals + max_rhs;
}

/* ---------------------------------------------------------------- stepping */

int stepper_dky(Stepper *s, double t, int k, double *out) {
    N_Vector v = s->scratch;
    int flag = is_cvode(s) ? CVodeGetDky(s->mem, t, k, v) : ERKStepGetDky(s->mem, t, k, v);
    if (flag == 0) memcpy(out, N_VGetArrayPointer(v), sizeof(double) * (size_t)s->cfg.n);
    return flag;
}

static double internal_time(const Stepper *s) {
    double t;
    if (is_cvode(s)) CVodeGetCurrentTime(s->mem, &t);
    else ERKStepGetCurrentTime(s->mem, &t);
    return t;
}

/* y(t_out) for t_out in the last internal step [t_begun, t_done], by one step of the same
 * method from t_begun on a second memory: as accurate as the internal steps (the cubic
 * dense output is only ~1e-5 relative on long steps), and the main integration does not
 * see it. CVODE: its own (order-q) dense output. */
static int output_at(Stepper *s, double t_out, double *y) {
    if (is_cvode(s) || t_out == s->t_done) return stepper_dky(s, t_out, 0, y);
    N_Vector y0 = s->probe_y;
    if (stepper_dky(s, s->t_begun, 0, N_VGetArrayPointer(y0)) != 0) return -1;
    if (t_out == s->t_begun) {
        memcpy(y, N_VGetArrayPointer(y0), sizeof(double) * (size_t)s->cfg.n);
        return 0;
    }
    int flag;
    if (!s->probe) {
        s->probe = ERKStepCreate(rhs_adapter, s->t_begun, y0, s->ctx);
        if (!s->probe) return -1;
        flag = ERKStepSetUserData(s->probe, s);
        if (flag == ARK_SUCCESS) flag = set_table(s, s->probe);
#if SUNDIALS_VERSION_MAJOR < 7
        if (flag == ARK_SUCCESS) flag = ERKStepSetErrHandlerFn(s->probe, on_error, s);
#endif
    } else {
        flag = ERKStepReInit(s->probe, rhs_adapter, s->t_begun, y0);
    }
    if (flag == ARK_SUCCESS) flag = ERKStepSetFixedStep(s->probe, t_out - s->t_begun);
    if (flag == ARK_SUCCESS) flag = ERKStepSetStopTime(s->probe, t_out);
    double t = s->t_begun;
    if (flag == ARK_SUCCESS) flag = ERKStepEvolve(s->probe, t_out, y0, &t, ARK_NORMAL);
    if (flag < 0) return flag;
    memcpy(y, N_VGetArrayPointer(y0), sizeof(double) * (size_t)s->cfg.n);
    return 0;
}

/* ERKStep (SUNDIALS 6) ends the run at a recoverable right-hand-side failure (a stage outside
 * the model's domain, e.g. from a first step too long), where CVODE would retry a shorter
 * step. Do that: restart from the last accepted step, (t, y) as the failed call returns them
 * (SUNDIALS' tn and yn), with a quarter of the step that failed; 0 if the caller should try
 * again. */
#define ERK_RETRIES 12 /* in a row: the step shrinks by 4^12 ~ 1.7e7 before the run fails */

static int retry_shorter(Stepper *s, int flag, double t, double t_stop) {
    if (is_cvode(s) || flag != ARK_UNREC_RHSFUNC_ERR || !s->recoverable ||
        s->retries >= ERK_RETRIES)
        return -1;
    sunrealtype h = 0.0;
    if (ERKStepGetCurrentStep(s->mem, &h) != ARK_SUCCESS || !(h > 0.0)) return -1;
    s->retries++;
    s->recoverable = 0;
    s->message[0] = '\0';
    int rc = reinit_erk(s, t, 0.25 * h);
    if (rc == ARK_SUCCESS) rc = ERKStepSetStopTime(s->mem, t_stop);
    return rc;
}

int stepper_state_at(Stepper *s, double t, double *y) { return output_at(s, t, y); }

void stepper_step(const Stepper *s, double *t_begin, double *t_end) {
    *t_begin = s->t_begun;
    *t_end = s->t_done;
}

/* Show on_step the trajectory from t_piece to t (within the last internal step), whose state
 * is y. */
static int report_piece(Stepper *s, double t, const double *y) {
    if (!(t > s->t_piece)) return STEPPER_CB_OK;
    double t_prev = s->t_piece;
    s->t_piece = t;
    return s->cb.on_step(s->user, t_prev, t, y);
}

/* Note an internal step that ended after t_done (if one did), and show on_step the part of it
 * up to the target t_end (the rest follows once a target lies beyond it). */
static int report_step(Stepper *s, double t_returned, double t_end) {
    double t_cur = internal_time(s);
    if (!(t_cur > s->t_done)) return STEPPER_CB_OK;
    if (!s->cb.on_step) { /* only the interval matters */
        s->t_begun = s->t_done;
        s->t_done = t_cur;
        return STEPPER_CB_OK;
    }
    double *y_end = N_VGetArrayPointer(s->y_done);
    if (t_cur != t_returned) { /* a root return: the step went on past the crossing */
        if (stepper_dky(s, t_cur, 0, y_end) != 0) return STEPPER_CB_FAIL;
    } else {
        memcpy(y_end, N_VGetArrayPointer(s->y), sizeof(double) * (size_t)s->cfg.n);
    }
    s->t_begun = s->t_done;
    s->t_done = t_cur;
    return t_cur <= t_end ? report_piece(s, t_cur, y_end) : STEPPER_CB_OK;
}

/* The work limits hold per target, also across the returns at roots on the way. */
static void new_target(Stepper *s, double t_end) {
    if (t_end == s->target) return;
    s->target = t_end;
    if (!s->stage_limit) s->rhs_budget = s->rhs_evals + s->cfg.max_rhs;
    s->steps = 0;
}

/* The advance ended with the integrator's failure flag. */
static StepperResult failed(Stepper *s, int flag, double t_end) {
    s->flag = flag;
    if (flag == CV_TOO_MUCH_WORK || flag == ARK_TOO_MUCH_WORK) {
        s->work_limit = STEPPER_LIMIT_STEPS;
        set_message(s, "more than %ld internal steps were needed to reach t = %.9g: the motion is "
                    "too fast for this communication step", s->cfg.max_steps, t_end);
    }
    if (s->message[0] == '\0') set_message(s, "integrator flag %d", flag);
    return STEPPER_FAILED;
}

/* native_loop: one call of the integrator's own loop to t_end, forward or backward. */
static StepperResult advance_native(Stepper *s, double t_end, double t_stop, double *t_reached,
                                    int *which) {
    double dir = t_end > s->t ? 1.0 : -1.0;
    if (!((t_stop - t_end) * dir >= 0.0)) {
        set_message(s, "cannot advance from t = %.17g to %.17g with stop time %.17g", s->t, t_end,
                    t_stop);
        return STEPPER_FAILED;
    }
    new_target(s, t_end);
    int flag = is_cvode(s) ? CVodeSetStopTime(s->mem, t_stop) : ERKStepSetStopTime(s->mem, t_stop);
    double t = s->t;
    if (flag == 0) {
        if (is_cvode(s)) flag = CVode(s->mem, t_end, s->y, &t, CV_NORMAL);
        else flag = ERKStepEvolve(s->mem, t_end, s->y, &t, ARK_NORMAL);
    }
    *t_reached = t;
    s->flag = flag;
    if (flag < 0) return failed(s, flag, t_end);
    s->t = t;
    if (flag == CV_ROOT_RETURN) { /* == ARK_ROOT_RETURN */
        if (which) {
            if (is_cvode(s)) CVodeGetRootInfo(s->mem, which);
            else ERKStepGetRootInfo(s->mem, which);
        }
        return STEPPER_ROOT;
    }
    return STEPPER_REACHED; /* at t_end (interpolated, or the stop time) */
}

StepperResult stepper_advance(Stepper *s, double t_end, double t_stop, double *t_reached,
                              int *which) {
    s->message[0] = '\0';
    s->work_limit = 0;
    s->flag = 0;
    *t_reached = s->t;
    if (t_end == s->t) return STEPPER_REACHED; /* a step below the resolution of t */
    if (s->cfg.native_loop) return advance_native(s, t_end, t_stop, t_reached, which);
    /* one internal step at a time when a callback watches the steps or the target may be
     * passed; otherwise SUNDIALS' own loop to the stop time */
    int one_step = s->cb.on_step != NULL || t_stop > t_end;
    if (!(t_stop >= t_end) || (!(t_end > s->t) && !(one_step && t_end >= s->t_begun))) {
        set_message(s, "cannot advance from t = %.17g to %.17g with stop time %.17g", s->t, t_end,
                    t_stop);
        return STEPPER_FAILED;
    }
    new_target(s, t_end);
    int flag = is_cvode(s) ? CVodeSetStopTime(s->mem, t_stop) : ERKStepSetStopTime(s->mem, t_stop);
    double t = s->t;
    while (flag == 0) {
        if (s->root_pending && s->t_root <= t_end) {
            /* a crossing found in a step that passed an earlier target: its time has come */
            s->root_pending = 0;
            if (stepper_dky(s, s->t_root, 0, N_VGetArrayPointer(s->y)) != 0) {
                set_message(s, "no state at the root t = %.17g", s->t_root);
                return STEPPER_FAILED;
            }
            if (which) memcpy(which, s->root_which, sizeof(int) * (size_t)s->cfg.n_roots);
            s->t = *t_reached = s->t_root;
            return STEPPER_ROOT;
        }
        if (one_step && s->t_done > s->t_begun && s->t_done >= t_end) {
            /* the last internal step already passed t_end: the state there, exactly */
            if (output_at(s, t_end, N_VGetArrayPointer(s->y)) != 0) {
                if (s->message[0] == '\0') set_message(s, "no output at t = %.17g", t_end);
                return STEPPER_FAILED;
            }
            s->t = *t_reached = t_end;
            if (s->cb.on_step && report_piece(s, t_end, N_VGetArrayPointer(s->y)) != STEPPER_CB_OK)
                return STEPPER_FAILED;
            return STEPPER_REACHED;
        }
        /* a new internal step follows: on_step first sees the rest of the last one */
        if (s->cb.on_step && report_piece(s, s->t_done, N_VGetArrayPointer(s->y_done)) != STEPPER_CB_OK) {
            *t_reached = s->t;
            return STEPPER_FAILED;
        }
        s->recoverable = 0;
        if (is_cvode(s)) flag = CVode(s->mem, t_stop, s->y, &t, one_step ? CV_ONE_STEP : CV_NORMAL);
        else flag = ERKStepEvolve(s->mem, t_stop, s->y, &t, one_step ? ARK_ONE_STEP : ARK_NORMAL);
        if (flag < 0) {
            if (one_step && retry_shorter(s, flag, t, t_stop) == 0) {
                flag = 0;
                continue;
            }
            break;
        }
        s->retries = 0;
        if (one_step && report_step(s, t, t_end) != STEPPER_CB_OK) {
            *t_reached = t;
            return STEPPER_FAILED;
        }
        if (flag == CV_ROOT_RETURN) { /* == ARK_ROOT_RETURN */
            int *w = t > t_end ? s->root_which : which;
            if (w) {
                if (is_cvode(s)) CVodeGetRootInfo(s->mem, w);
                else ERKStepGetRootInfo(s->mem, w);
            }
            if (t > t_end) { /* past the target (t_stop > t_end): returned at a later one */
                s->root_pending = 1;
                s->t_root = t;
                flag = 0;
                continue;
            }
            s->t = *t_reached = t;
            return STEPPER_ROOT;
        }
        s->t = t;
        if (t >= t_end && t_stop == t_end) { /* CV_TSTOP_RETURN == ARK_TSTOP_RETURN */
            s->t = *t_reached = t_end;
            return STEPPER_REACHED;
        }
        if (++s->steps > s->cfg.max_steps) {
            set_message(s, "more than %ld internal steps were needed to reach t = %.9g: the motion "
                        "is too fast for this communication step", s->cfg.max_steps, t_end);
            s->work_limit = STEPPER_LIMIT_STEPS;
            *t_reached = t;
            return STEPPER_FAILED;
        }
        flag = 0;
    }
    *t_reached = t;
    return failed(s, flag, t_end);
}

int stepper_work_limit(const Stepper *s) { return s->work_limit; }
int stepper_flag(const Stepper *s) { return s->flag; }

void stepper_counts(const Stepper *s, long *rhs_evals, long *steps) {
    *rhs_evals = s->rhs_evals;
    long n = 0;
    if (is_cvode(s)) CVodeGetNumSteps(s->mem, &n);
    else ERKStepGetNumSteps(s->mem, &n);
    *steps = n;
}
