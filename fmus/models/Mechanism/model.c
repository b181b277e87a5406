/* Mechanism: the plant in minimal coordinates chi = (x, y), driven by u on its actuated joint.
 * State (x, y, xdot, ydot); M_chi chi_dd + n_chi + G_chi = B_chi u_a (fmus/linkage/linkage.h,
 * the kernel chosen in sources.mk), u_a the applied torque: u clipped to [-u_max, u_max] when
 * u_max > 0 (the actuator limit; 0 = no limit, u_a = u). Over the communication steps, the
 * input held over each, the model sums the time the demanded |u| exceeds u_max and the
 * integral of u_a^2: exact for the held input. */
#include <stdio.h>
#include <string.h>

#include "../../linkage/linkage.h"
#include "linkage_vars.h"

enum {
    VR_X_START = VR_LINKAGE_END, VR_Y_START, VR_XDOT_START, VR_YDOT_START, VR_U_MAX,
    VR_U,
    VR_X, VR_Y, VR_XDOT, VR_YDOT, VR_Q1, VR_E = VR_Q1 + LINKAGE_N_JOINTS,
    VR_U_APPLIED, VR_T_SATURATED, VR_U_ENERGY,
    N_VARS
};

static const VarInfo VARS[] = {
    LINKAGE_PARAM_VARS(VAR_TUNABLE),
    {"x_start", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_X_START, -10, 10, "m", "initial end-effector position x (" LINKAGE_EFFECTOR ")"},
    {"y_start", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_R_Y, -10, 10, "m", "initial end-effector position y (" LINKAGE_EFFECTOR ")"},
    {"xdot_start", CAUS_PARAMETER, VAR_FIXED, 0, -100, 100, "m/s", "initial end-effector velocity x"},
    {"ydot_start", CAUS_PARAMETER, VAR_FIXED, 0, -100, 100, "m/s", "initial end-effector velocity y"},
    {"u_max", CAUS_PARAMETER, VAR_FIXED, 0, 0, 1e4, "N.m", "actuator limit: the torque applied is u "
     "clipped to [-u_max, u_max]; 0 = no limit"},
    {"u", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e4, 1e4, "N.m", "torque on the actuated " LINKAGE_ACTUATOR " (held over a step)"},
    {"x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "end-effector position x (" LINKAGE_EFFECTOR ")"},
    {"y", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "end-effector position y (" LINKAGE_EFFECTOR ")"},
    {"xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "end-effector velocity x"},
    {"ydot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "end-effector velocity y"},
    LINKAGE_JOINT_VARS,
    {"E", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "J", "total mechanical energy: kinetic + spring"},
    {"u_applied", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N.m", "torque applied over the last "
     "communication step: u clipped to [-u_max, u_max] (u when u_max = 0); at the start, the "
     "clipped u set before initialisation"},
    {"t_saturated", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "s", "time in [start, t] during which "
     "the demanded |u| exceeded u_max > 0: the sum of the communication steps with |u| > u_max "
     "(exact for the held input; 0 without a limit)"},
    {"u_energy", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N2.m2.s", "integral of u_applied^2 "
     "over [start, t]: the sum of u_applied^2 h over the communication steps (exact for the "
     "held input)"},
};
_Static_assert(sizeof VARS / sizeof VARS[0] == N_VARS - VR_FIRST, "VARS and the value references disagree");

/* The model data: the linkage's parameters and what the communication steps sum. */
typedef struct {
    LinkageParams p;
    double u_applied; /* over the last communication step */
    double t_saturated, u_energy;
    double y_out[4];  /* the state of the last outputs, for the deferred ones */
    /* the last right-hand side's state and its f, g (chi_dd = f + g u): the first stage of a
     * step after a new input is the last stage of the step before, at the same state, for a
     * pair with the FSAL property (Dormand-Prince), and the minimal form does not depend on
     * u; cached: valid until the parameters change */
    int cached;
    double y_rhs[4], f_rhs[2], g_rhs[2];
} MechData;

static LinkageParams *params(Instance *inst) { return &((MechData *)inst_data(inst))->p; }

/* The torque applied for the demanded u: clipped to [-u_max, u_max] when u_max > 0 (u itself
 * when there is no limit, so a run without one is the plant of old, bit for bit). */
static double applied(const double *v) {
    double u = v[VR_U], u_max = v[VR_U_MAX];
    return u_max > 0.0 ? fmin(fmax(u, -u_max), u_max) : u;
}

static const double SCALE[4] = {1e-4, 1e-4, 1e-3, 1e-3}; /* atol = rtol * scale: tight, for energy conservation */

/* The minimal form at the state y, wherever the kinematics close (the root functions end a
 * run at the border of N, and CVODE may evaluate trial states just beyond it). */
static int state_ok(Instance *inst, const LinkageParams *p, const double *y, LinkageState *s) {
    LinkageStatus st = lk_state(p, y, y + 2, s);
    if (!LINKAGE_NO_POSE(st)) return 1;
    inst_fail(inst, "(x, y) = (%.9g, %.9g) leaves the minimal-form domain: %s", y[0], y[1],
              lk_status_text(st));
    return 0;
}

/* "m_1 = 0.071, ..., Jc_4_ref = 0.000767": the linkage's masses and inertias (its parameters
 * in kg and kg.m2), for the message of a singular mass matrix */
static const char *inertias(const double *v, char *buf, size_t size) {
    size_t len = 0;
    buf[0] = '\0';
    for (int i = VR_FIRST; i < VR_LINKAGE_END && len < size; i++) {
        const VarInfo *var = model_var(i);
        if (strcmp(var->unit, "kg") != 0 && strcmp(var->unit, "kg.m2") != 0) continue;
        int w = snprintf(buf + len, size - len, "%s%s = %g", len ? ", " : "", var->name, v[i]);
        if (w < 0) break;
        len += (size_t)w;
    }
    return buf;
}

static int initialize(Instance *inst, double t0, double *y0) {
    (void)t0;
    const double *v = inst_values(inst);
    MechData *d = inst_data(inst);
    LinkageParams *p = &d->p;
    LinkageState s;
    /* the declared range refuses these when set; checked here too, for any way in */
    if (!(isfinite(v[VR_U_MAX]) && v[VR_U_MAX] >= 0.0))
        return inst_fail_as(inst, CAT_BAD_PARAMETER, "u_max = %g is not allowed: the actuator limit "
                            "must be a finite torque >= 0 N.m (0 = no limit)", v[VR_U_MAX]);
    d->u_applied = applied(v);
    d->t_saturated = 0.0;
    d->u_energy = 0.0;
    d->cached = 0;
    lk_params_from_values(v, p);
    y0[0] = v[VR_X_START];
    y0[1] = v[VR_Y_START];
    y0[2] = v[VR_XDOT_START];
    y0[3] = v[VR_YDOT_START];
    LinkageStatus st = lk_state(p, y0, y0 + 2, &s);
    if (st != LINKAGE_OK)
        return inst_fail(inst, "start state (x_start, y_start) = (%.9g, %.9g) is outside the "
                         "reachable workspace: %s", y0[0], y0[1], lk_status_text(st));
    /* the minimal form needs a positive definite mass matrix: with every mass and inertia 0
     * (or a combination that gives no inertia in some direction) the motion is undefined */
    double det = s.M[0][0] * s.M[1][1] - s.M[0][1] * s.M[1][0];
    double scale = fabs(s.M[0][0]) + fabs(s.M[1][1]);
    char buf[400];
    if (!(s.M[0][0] > 0.0 && det > 1e-12 * scale * scale) || !isfinite(s.f[0] + s.f[1] + s.g[0] + s.g[1]))
        return inst_fail(inst, "the mass matrix M_chi = [%.6g %.6g; %.6g %.6g] at the start state is "
                         "singular: the links' masses and inertias (%s) give no inertia in some "
                         "direction", s.M[0][0], s.M[0][1], s.M[1][0], s.M[1][1],
                         inertias(v, buf, sizeof buf));
    return MODEL_OK;
}

static int retune(Instance *inst) {
    lk_params_from_values(inst_values(inst), params(inst));
    ((MechData *)inst_data(inst))->cached = 0;
    return MODEL_OK;
}

/* The step [t, t_end] under the held u: exact sums for a zero-order-hold input. */
static int on_comm_step(Instance *inst, double t, double t_end) {
    const double *v = inst_values(inst);
    MechData *d = inst_data(inst);
    double h = t_end - t, ua = applied(v);
    d->u_applied = ua;
    d->u_energy += ua * ua * h;
    if (v[VR_U_MAX] > 0.0 && fabs(v[VR_U]) > v[VR_U_MAX]) d->t_saturated += h;
    return MODEL_OK;
}

static int rhs(Instance *inst, double t, const double *y, double *ydot) {
    (void)t;
    MechData *d = inst_data(inst);
    if (!d->cached || memcmp(y, d->y_rhs, sizeof d->y_rhs) != 0) {
        LinkageState s;
        d->cached = 0;
        if (!state_ok(inst, &d->p, y, &s)) return MODEL_RECOVERABLE;
        memcpy(d->y_rhs, y, sizeof d->y_rhs);
        d->f_rhs[0] = s.f[0], d->f_rhs[1] = s.f[1], d->g_rhs[0] = s.g[0], d->g_rhs[1] = s.g[1];
        d->cached = 1;
    }
    double u = applied(inst_values(inst));
    ydot[0] = y[2];
    ydot[1] = y[3];
    ydot[2] = d->f_rhs[0] + d->g_rhs[0] * u;
    ydot[3] = d->f_rhs[1] + d->g_rhs[1] * u;
    return MODEL_OK;
}

static int outputs(Instance *inst, double t, const double *y) {
    (void)t;
    double *out = inst_out(inst);
    MechData *d = inst_data(inst);
    out[VR_X] = y[0];
    out[VR_Y] = y[1];
    out[VR_XDOT] = y[2];
    out[VR_YDOT] = y[3];
    memcpy(d->y_out, y, sizeof d->y_out);
    out[VR_U_APPLIED] = d->u_applied;
    out[VR_T_SATURATED] = d->t_saturated;
    out[VR_U_ENERGY] = d->u_energy;
    return MODEL_OK;
}

/* The joint angles and the energy at the state of the last outputs: the minimal form's
 * kinematics, as much as a right-hand side costs, so computed only when read (a closed loop
 * that reads the end-effector state only does not pay for them). The parameters are those
 * of that state's step (a tunable one set since takes effect at the next step). */
static int joint_outputs(Instance *inst) {
    const MechData *d = inst_data(inst);
    double *out = inst_out(inst);
    LinkageState s;
    if (!state_ok(inst, &d->p, d->y_out, &s)) return MODEL_ERROR;
    for (int i = 0; i < LINKAGE_N_JOINTS; i++) out[VR_Q1 + i] = s.q[i];
    out[VR_E] = s.kinetic + s.potential;
    return MODEL_OK;
}

static int roots(Instance *inst, double t, const double *y, double *g) {
    (void)t;
    lk_margins(params(inst), y, g);
    return MODEL_OK;
}

static int root_failure(Instance *inst, double t, const double *y, int i) {
    (void)t;
    return inst_fail(inst, "(x, y) = (%.9g, %.9g) leaves the minimal-form domain N: %s", y[0],
                     y[1], lk_status_text(lk_margin_status(i)));
}

/* The integrator: explicit Runge-Kutta (ARKODE ERKStep), one step per communication step
 * where the tolerance allows, since the held input changes at every communication point and
 * a one-step method restarts there at no cost; the plant of old, CVODE Adams, which restarts
 * at order 1 with a tiny step at every change of u, with -DPLANT_METHOD=STEP_CVODE_ADAMS (the
 * reference build of tests/fmus/test_closed_loop_step.py). */
#ifndef PLANT_METHOD
#define PLANT_METHOD STEP_ERK
#endif
#ifndef PLANT_ERK_TABLE
#define PLANT_ERK_TABLE STEPPER_ERK_DP54
#endif
/* for the model description */
#define PLANT_IS_ERK_STEP_ERK 1
#define PLANT_IS_ERK_(m) PLANT_IS_ERK_##m
#define PLANT_IS_ERK(m) PLANT_IS_ERK_(m)
#if PLANT_IS_ERK(PLANT_METHOD) == 1
#define PLANT_INTEGRATOR "Integrated with ARKODE ERKStep (explicit Runge-Kutta, Dormand-Prince 5(4))"
#else
#define PLANT_INTEGRATOR "Integrated with CVODE (Adams, dense Newton)"
#endif

const ModelSpec MODEL = {
    .name = "Mechanism",
    .token = "{5b1f0e2a-8c1d-4f3e-9a61-7d2c0b9e4a01}",
    .description = LINKAGE_DESCRIPTION " Actuator limit u_max (0 = none) on the "
                   "torque u. " PLANT_INTEGRATOR ".",
    .vars = VARS,
    .n_vars = N_VARS - VR_FIRST,
    .n_states = 4,
    .state_scale = SCALE,
    .method = PLANT_METHOD,
    .erk_table = PLANT_ERK_TABLE,
    .comm_first_step = 1,
    .data_size = sizeof(MechData),
    .default_stop = 1.0,
    .default_step = 1e-3,
    .default_tolerance = 1e-10,
    .initialize = initialize,
    .retune = retune,
    .rhs = rhs,
    .outputs = outputs,
    .deferred_first = VR_Q1,
    .deferred_end = VR_E + 1,
    .deferred_outputs = joint_outputs,
    .n_roots = LINKAGE_N_MARGINS,
    .roots = roots,
    .on_root = root_failure,
    .on_comm_step = on_comm_step,
};
