/* OrbitalStabilizer: the transverse-linearization controller of Tilli et al., Sec. 4, after
 * Shiriaev, Perram and Canudas-de-Wit (2005), for the linkage of sources.mk (its kernel
 * implements fmus/linkage/linkage.h).
 *
 *   u = tau_0 + tau_v v,   tau_0 = -f_y / g_y,  tau_v = 1 / g_y           (paper eq. i_o_lin)
 *   v = -(1/Rc) (2 xd g_v(x, e) / alpha(x), 0, 1) P(s) zeta,  zeta = (I, e, ed)   (eq. v_law)
 *
 * Everything is built from the parameters alone at initialisation by the controller's units
 * (fmus/control/control.h), each with its own integrators (core's stepper: CVODE Adams with
 * fixed-point iteration; created once, kept across Reset):
 *  1. the zero-dynamics orbit from (x_start, 0), its period T_q, turning point and ranges,
 *     and its table in time (control/orbit.h);
 *  2. Shiriaev's integral I(x, xd) tabulated in x (control/orbit.h);
 *  3. the periodic Riccati equation of the transverse linearization (control/transverse.h),
 *     backward pass after pass until P(0) = P(T_q) to `riccati_tolerance` (control/riccati.h);
 *  4. the closed-loop Floquet multipliers: the monodromy matrix of A - B B' P / Rc.
 * At every evaluation the state (x, xd) is projected onto the orbit to get the phase s
 * (control/projection.h), so the law (control/law.h) is orbital, not tied to the clock.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../../control/control.h"
#include "../../control/law.h"
#include "../../control/orbit.h"
#include "../../control/riccati.h"
#include "../../control/transverse.h"
#include "../../linkage/linkage.h"
#include "linkage_vars.h"

enum {
    VR_R_Y = VR_LINKAGE_END, VR_X_START, VR_QC_I, VR_QC_E, VR_QC_EDOT, VR_RC,
    VR_DELAY, VR_RIC_TOL, VR_MAX_PASSES,
    VR_IN_X, VR_IN_Y, VR_IN_XDOT, VR_IN_YDOT,
    VR_U, VR_E, VR_EDOT, VR_I, VR_PHASE, VR_DIST, VR_T_Q,
    VR_TAU0, VR_V, VR_X_ORBIT, VR_XDOT_ORBIT,
    VR_G_E, VR_G_EDOT, VR_G_V, VR_ALPHA,
    VR_P11, VR_P12, VR_P13, VR_P22, VR_P23, VR_P33,
    VR_P0_11, VR_P0_12, VR_P0_13, VR_P0_22, VR_P0_23, VR_P0_33,
    VR_P_MIN_EIG, VR_RIC_RESIDUAL, VR_RIC_PASSES,
    VR_FLOQ1_RE, VR_FLOQ1_IM, VR_FLOQ2_RE, VR_FLOQ2_IM, VR_FLOQ3_RE, VR_FLOQ3_IM, VR_FLOQ_MAX,
    VR_T_TURN, VR_X_TURN, VR_DELTA_1, VR_DELTA_2, VR_OMEGA, VR_X0,
    N_VARS
};

#define OUT(n, u, d) {n, CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, u, d}

static const VarInfo VARS[] = {
    LINKAGE_PARAM_VARS(VAR_FIXED),
    {"r_y", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_R_Y, -10, 10, "m", "height of the virtual constraint y = r_y"},
    {"x_start", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_X_START, -10, 10, "m",
     "orbit start x = r_x(t*) at zero velocity: the target orbit is the zero-dynamics orbit through (x_start, 0)"},
    {"Qc_I", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "", "Riccati weight Qc on the transverse coordinate I (Shiriaev's integral)"},
    {"Qc_e", CAUS_PARAMETER, VAR_FIXED, 500, 0, 1e12, "", "Riccati weight Qc on the tracking error e = y - r_y"},
    {"Qc_edot", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "", "Riccati weight Qc on edot = ydot"},
    {"Rc", CAUS_PARAMETER, VAR_FIXED, 1, 1e-12, 1e12, "", "Riccati weight Rc on the input v"},
    {"delay_compensation", CAUS_PARAMETER, VAR_TUNABLE, 0, 0, 0.1, "s",
     "evaluate the law at the state predicted this far ahead (the controller's model, u held); "
     "half the communication step offsets the delay of a zero-order hold; 0 = off"},
    {"riccati_tolerance", CAUS_PARAMETER, VAR_FIXED, 1e-9, 1e-14, 1e-2, "",
     "backward Riccati passes stop when max|P(0) - P(T_q)| <= this times max|P(0)|"},
    {"max_passes", CAUS_PARAMETER, VAR_FIXED, 50, 1, 1000, "",
     "at most this many backward Riccati passes; not converging is an initialisation error"},
    {"x", CAUS_INPUT, VAR_CONTINUOUS, LINKAGE_TASK_X_START, -10, 10, "m", "plant end-effector position x"},
    {"y", CAUS_INPUT, VAR_CONTINUOUS, LINKAGE_TASK_R_Y, -10, 10, "m", "plant end-effector position y"},
    {"xdot", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e3, 1e3, "m/s", "plant end-effector velocity x"},
    {"ydot", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e3, 1e3, "m/s", "plant end-effector velocity y"},
    OUT("u", "N.m", "torque on " LINKAGE_ACTUATED_JOINT ": tau_0 + tau_v v"),
    OUT("e", "m", "tracking error e = y - r_y"),
    OUT("edot", "m/s", "edot = ydot"),
    OUT("I", "m2/s2", "Shiriaev's integral I(x, xdot) of the target orbit (0 on the orbit)"),
    OUT("phase", "", "phase s / T_q in [0, 1) of the orbit point nearest to (x, xdot) in (x/Delta_1, xdot/Delta_2)"),
    OUT("dist", "", "normalized distance d((x, xdot), Gamma_x) of the paper"),
    OUT("T_q", "s", "period of the target orbit"),
    OUT("tau_0", "N.m", "feedforward part tau_0 = -f_y / g_y at the measured state"),
    OUT("v", "m/s2", "the stabilizing input v (= ydd of the partially linearized plant)"),
    OUT("x_orbit", "m", "x of the orbit point at the phase"),
    OUT("xdot_orbit", "m/s", "xdot of the orbit point at the phase"),
    OUT("g_e", "", "g~_e = dF/de on the orbit at the phase (Bperp scale)"),
    OUT("g_edot", "", "g~_edot = dF/dedot on the orbit at the phase"),
    OUT("g_v", "", "g~_v = dF/dv = alpha g_x / g_y on the orbit at the phase"),
    OUT("alpha", "", "alpha(x) of the zero dynamics on the orbit at the phase"),
    OUT("P_11", "", "P(s) at the phase, entry (I, I)"),
    OUT("P_12", "", "P(s) at the phase, entry (I, e)"),
    OUT("P_13", "", "P(s) at the phase, entry (I, edot)"),
    OUT("P_22", "", "P(s) at the phase, entry (e, e)"),
    OUT("P_23", "", "P(s) at the phase, entry (e, edot)"),
    OUT("P_33", "", "P(s) at the phase, entry (edot, edot)"),
    OUT("P0_11", "", "P(0), entry (I, I)"),
    OUT("P0_12", "", "P(0), entry (I, e)"),
    OUT("P0_13", "", "P(0), entry (I, edot)"),
    OUT("P0_22", "", "P(0), entry (e, e)"),
    OUT("P0_23", "", "P(0), entry (e, edot)"),
    OUT("P0_33", "", "P(0), entry (edot, edot)"),
    OUT("P_min_eig", "", "smallest eigenvalue of P(t) over the period (at the table nodes)"),
    OUT("riccati_residual", "", "max|P(0) - P(T_q)| / max|P(0)| after the last backward pass"),
    OUT("riccati_passes", "", "number of backward Riccati passes done"),
    OUT("floquet_1_re", "", "closed-loop characteristic multiplier 1 (largest modulus), real part"),
    OUT("floquet_1_im", "", "closed-loop characteristic multiplier 1, imaginary part"),
    OUT("floquet_2_re", "", "closed-loop characteristic multiplier 2, real part"),
    OUT("floquet_2_im", "", "closed-loop characteristic multiplier 2, imaginary part"),
    OUT("floquet_3_re", "", "closed-loop characteristic multiplier 3 (smallest modulus), real part"),
    OUT("floquet_3_im", "", "closed-loop characteristic multiplier 3, imaginary part"),
    OUT("floquet_max_abs", "", "largest modulus of the closed-loop multipliers (< 1: exponentially orbitally stable)"),
    OUT("t_turn", "s", "time of the right turning point of the orbit (xdot = 0)"),
    OUT("x_turn", "m", "x at the right turning point"),
    OUT("Delta_1", "m", "range of x on the orbit (normalizes d)"),
    OUT("Delta_2", "m/s", "range of xdot on the orbit (normalizes d)"),
    OUT("Omega", "1/s2", "d/dx (gamma/alpha) at the centre x0 (> 0 required)"),
    OUT("x0", "m", "centre of the zero dynamics, gamma(x0) = 0"),
};
_Static_assert(sizeof VARS / sizeof VARS[0] == N_VARS - VR_FIRST, "VARS and the value references disagree");

/* The model's own failure categories (CAT_MODEL + i), declared in <LogCategories>. */
static const CategoryInfo CATEGORIES[CONTROL_N_CATEGORIES] = {
    {"noOrbit", "the parameters give no closed zero-dynamics orbit to stabilize (no centre, "
                "Omega <= 0; x_start at the centre; an orbit that does not close)"},
    {"riccatiFailure", "the periodic Riccati equation has no positive definite periodic solution "
                       "for these weights and this orbit"},
    {"controllerRange", "the measured state is outside the range the controller is built for"},
};

typedef struct {
    LinkageParams p;
    Orbit orbit;
    Riccati riccati;
    double s_last;   /* the phase of the last outputs, for the deferred ones */
    int node_last;   /* the orbit table node nearest to the last measured state (projection) */
} OSData;

/* "k_b = 0.1283, k_t = 0": the linkage's springs (its parameters in N.m/rad), for messages */
static const char *springs(const double *v, char *buf, size_t size) {
    size_t len = 0;
    buf[0] = '\0';
    for (int i = VR_FIRST; i < VR_LINKAGE_END && len < size; i++) {
        const VarInfo *var = model_var(i);
        if (strcmp(var->unit, "N.m/rad") != 0) continue;
        int w = snprintf(buf + len, size - len, "%s%s = %g", len ? ", " : "", var->name, v[i]);
        if (w < 0) break;
        len += (size_t)w;
    }
    return buf;
}

static int initialize(Instance *inst, double t0, double *y0) {
    (void)t0, (void)y0;
    const double *v = inst_values(inst);
    OSData *d = inst_data(inst);
    lk_params_from_values(v, &d->p);
    const double Q[3] = {v[VR_QC_I], v[VR_QC_E], v[VR_QC_EDOT]}, Rc = v[VR_RC];
    static const char *const qname[3] = {"Qc_I", "Qc_e", "Qc_edot"};
    for (int i = 0; i < 3; i++)
        if (!(Q[i] > 0))
            return inst_fail(inst, "%s = %g must be > 0 (Qc positive definite)", qname[i], Q[i]);
    if (!(Rc > 0)) return inst_fail(inst, "Rc = %g must be > 0", Rc);
    if (v[VR_MAX_PASSES] != floor(v[VR_MAX_PASSES]))
        return inst_fail(inst, "max_passes = %.10g must be a whole number of passes", v[VR_MAX_PASSES]);
    d->s_last = 0.0;
    d->node_last = 0;
    if (orbit_create(&d->orbit) != 0 || riccati_create(&d->riccati) != 0)
        return inst_fail_as(inst, CAT_OUT_OF_MEMORY, "could not create the CVODE solver (out of memory?)");
    char buf[200];
    int rc = orbit_build(inst, &d->orbit, &d->p, v[VR_R_Y], v[VR_X_START], springs(v, buf, sizeof buf));
    if (rc == MODEL_OK) rc = orbit_build_integral(inst, &d->orbit);
    if (rc == MODEL_OK)
        rc = riccati_solve(inst, &d->riccati, &d->orbit, Q, Rc, v[VR_RIC_TOL], (int)v[VR_MAX_PASSES]);
    if (rc == MODEL_OK) rc = riccati_floquet(inst, &d->riccati);
    return rc;
}

static void release(Instance *inst) {
    OSData *d = inst_data(inst);
    orbit_free(&d->orbit);
    riccati_free(&d->riccati);
}

static int outputs(Instance *inst, double t, const double *y) {
    (void)t, (void)y;
    const double *v = inst_values(inst);
    OSData *d = inst_data(inst);
    const Orbit *o = &d->orbit;
    const Riccati *r = &d->riccati;
    double *out = inst_out(inst);
    const double st[4] = {v[VR_IN_X], v[VR_IN_Y], v[VR_IN_XDOT], v[VR_IN_YDOT]};
    Law now;
    /* the projection starts its search at the node of the last state (the same phase) */
    int node = d->node_last;
    if (law_evaluate(inst, r, st, &node, &now) != MODEL_OK) return MODEL_ERROR;
    double u = now.u, vv = now.v;
    double dt = v[VR_DELAY];
    if (dt > 0) {
        /* the law at the state predicted dt ahead with the u of the measured state held */
        double ahead[4];
        Law later;
        int node_ahead = node;
        if (law_predict(inst, &d->p, st, &now, dt, ahead) != MODEL_OK) return MODEL_ERROR;
        if (law_evaluate(inst, r, ahead, &node_ahead, &later) != MODEL_OK) return MODEL_ERROR;
        u = later.u, vv = later.v;
    }
    d->node_last = node;
    d->s_last = now.s;
    out[VR_U] = u;
    out[VR_V] = vv;
    out[VR_TAU0] = now.tau0;
    out[VR_E] = now.e;
    out[VR_EDOT] = now.ed;
    out[VR_I] = now.Iv;
    out[VR_PHASE] = now.s / o->T;
    out[VR_DIST] = now.dist;
    out[VR_T_Q] = o->T;
    for (int j = 0; j < 6; j++) {
        out[VR_P11 + j] = now.P[j];
        out[VR_P0_11 + j] = r->P[0][j];
    }
    out[VR_P_MIN_EIG] = r->Pmin;
    out[VR_RIC_RESIDUAL] = r->residual;
    out[VR_RIC_PASSES] = r->passes;
    double mx = 0.0;
    for (int i = 0; i < 3; i++) {
        out[VR_FLOQ1_RE + 2 * i] = r->floq_re[i];
        out[VR_FLOQ1_IM + 2 * i] = r->floq_im[i];
        mx = fmax(mx, hypot(r->floq_re[i], r->floq_im[i]));
    }
    out[VR_FLOQ_MAX] = mx;
    out[VR_T_TURN] = o->t_turn;
    out[VR_X_TURN] = o->x_turn;
    out[VR_DELTA_1] = o->Delta1;
    out[VR_DELTA_2] = o->Delta2;
    out[VR_OMEGA] = o->Omega;
    out[VR_X0] = o->x0;
    return MODEL_OK;
}

/* The orbit point at the phase of the last outputs and the transverse terms there
 * (complex-step derivatives: more than the law itself costs): diagnostics, computed only
 * when read. */
static int orbit_outputs(Instance *inst) {
    const OSData *d = inst_data(inst);
    const Orbit *o = &d->orbit;
    double *out = inst_out(inst), xo, vo;
    Transverse tr;
    orbit_at(o, d->s_last, &xo, &vo);
    if (transverse(&d->p, o->ry, xo, vo, &tr) != 0)
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the orbit point (%.9g, %.9g) at phase %.6g is outside "
                            "the domain N", xo, vo, d->s_last / o->T);
    out[VR_X_ORBIT] = xo;
    out[VR_XDOT_ORBIT] = vo;
    out[VR_G_E] = tr.g_e;
    out[VR_G_EDOT] = tr.g_ed;
    out[VR_G_V] = tr.g_v;
    out[VR_ALPHA] = tr.alpha;
    return MODEL_OK;
}

const ModelSpec MODEL = {
    .name = "OrbitalStabilizer",
    .token = "{3e7a1c52-9b64-4d2f-a8e0-5c1b7f2d9e63}",
    .description = "Orbital stabilizer of the " LINKAGE_NAME "'s zero-dynamics orbit (Tilli et al. "
                   "Sec. 4; Shiriaev, Perram, Canudas-de-Wit 2005): input-output linearization plus a "
                   "transverse-linearization LQR, u = tau_0 + tau_v v, v = -(1/Rc) B(s)' P(s) zeta, "
                   "zeta = (I, e, edot), with the periodic Riccati solution P computed at "
                   "initialisation (CVODE) and the phase s from projecting (x, xdot) onto the orbit.",
    .vars = VARS,
    .n_vars = N_VARS - VR_FIRST,
    .n_states = 0,
    .state_scale = NULL,
    .method = STEP_CVODE_ADAMS,
    .data_size = sizeof(OSData),
    .feedthrough = 1,
    .default_stop = 2.5,
    .default_step = 1e-3,
    .default_tolerance = 1e-10,
    .initialize = initialize,
    .retune = NULL,
    .rhs = NULL,
    .outputs = outputs,
    .timeless_outputs = 1,
    .deferred_first = VR_X_ORBIT,
    .deferred_end = VR_ALPHA + 1,
    .deferred_outputs = orbit_outputs,
    .n_roots = 0,
    .roots = NULL,
    .on_root = NULL,
    .release = release,
    .categories = CATEGORIES,
    .n_categories = (int)(sizeof CATEGORIES / sizeof CATEGORIES[0]),
};
