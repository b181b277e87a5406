/* ZeroDynamics: the internal dynamics under perfect tracking of y = r_y,
 *     alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0,
 * started at the reference's turning point (x_c + amplitude, 0), with the reference
 * r_x(s) = x_c + amplitude cos(2 pi s / T_r) and the paper's costs integrated as extra states,
 * so that one doStep over [0, T_r] returns J1 and J2 (paper eqs. 13 and 14). */
#include "../mechanism_params.h"

enum {
    VR_X_C = VR_MECH_END, VR_AMPLITUDE, VR_T_R, VR_R_Y,
    VR_Q_X, VR_Q_V, VR_R, VR_S_X, VR_S_V, VR_L_B, VR_L_T, VR_DELTA_MIN,
    VR_X, VR_XDOT, VR_TAU, VR_R_X, VR_R_XDOT,
    VR_ACCURACY, VR_ENERGY, VR_J1, VR_J2, VR_MASS, VR_M3, VR_M4, VR_OMEGA, VR_X0,
    N_VARS
};

static const VarInfo VARS[N_VARS] = {
    MECH_PARAM_VARS(VAR_FIXED),
    {"x_c", CAUS_PARAMETER, VAR_FIXED, -0.0125, -10, 10, "m", "centre of the reference stroke r_x"},
    {"amplitude", CAUS_PARAMETER, VAR_FIXED, -0.011, -1, 1, "m",
     "signed amplitude A of r_x = x_c + A cos(2 pi t / T_r) (negative: start at the left end)"},
    {"T_r", CAUS_PARAMETER, VAR_FIXED, 0.4579, 1e-3, 1e3, "s", "period of the reference"},
    {"r_y", CAUS_PARAMETER, VAR_FIXED, 0.175, -10, 10, "m", "constant reference height: the virtual constraint y = r_y"},
    {"Q_x", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "1/m2", "weight of the position error eps_1^2 in the running cost"},
    {"Q_v", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "s2/m2", "weight of the velocity error eps_2^2 in the running cost"},
    {"R", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "1/(N2.m2.s)", "weight of the input energy in J1"},
    {"S_x", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "1/m2", "terminal weight of eps_1(t)^2"},
    {"S_v", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "s2/m2", "terminal weight of eps_2(t)^2"},
    {"L_b", CAUS_PARAMETER, VAR_FIXED, 200, 0, 1e12, "1/m2", "mass penalty weight on (delta_b - delta_min)^2 in J2"},
    {"L_t", CAUS_PARAMETER, VAR_FIXED, 200, 0, 1e12, "1/m2", "mass penalty weight on (delta_t - delta_min)^2 in J2"},
    {"delta_min", CAUS_PARAMETER, VAR_FIXED, 0.01, 0, 1, "m", "depth at which the mass penalty of J2 vanishes"},
    {"x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "zero-dynamics position xbar"},
    {"xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "zero-dynamics velocity xbar'"},
    {"tau", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N.m", "feedforward torque tau_0 on the orbit (perfect tracking of y = r_y)"},
    {"r_x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "reference r_x"},
    {"r_xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "reference velocity r_x'"},
    {"accuracy", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "",
     "integral of eps' Q eps from 0 to t plus the terminal term eps(t)' S eps(t)"},
    {"energy", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N2.m2.s", "integral of tau^2 from 0 to t"},
    {"J1", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "", "accuracy + R energy (paper eq. 13 at t = T_r)"},
    {"J2", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "", "J1 + delta' L delta, delta = (delta_b, delta_t) - delta_min (paper eq. 14)"},
    {"mass", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "total moving mass m1 + m2 + m3 + m4"},
    {"m3", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "mass of link 3 at depth delta_t"},
    {"m4", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "mass of link 4 at depth delta_b"},
    {"Omega", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "1/s2",
     "d/dx (gamma/alpha) at x0: the zero dynamics has a centre at (x0, 0) if Omega > 0"},
    {"x0", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "equilibrium of the zero dynamics, gamma(x0) = 0"},
};

/* x, xdot, running accuracy cost, running energy */
static const double SCALE[4] = {1e-3, 1e-2, 1e-3, 1e-4};

typedef struct {
    MechParams p;
    double t0, omega_r; /* reference phase origin and 2 pi / T_r */
    double alpha_sign;  /* sign of alpha at the start: a change of sign leaves the domain N */
    double alpha_start; /* |alpha| at the start */
    double x0, Omega;
} ZDData;

/* alpha is held away from zero by this fraction of |alpha| at the start: the orbit ends
 * (infeasible design) when |alpha| falls below it, before g_y = 0 makes xdd blow up. */
#define ALPHA_MARGIN 1e-3

/* The zero dynamics at x, failing only where it cannot be evaluated (the root functions
 * end a run at the border of N; CVODE may try states just beyond it). */
static int zd_at(Instance *inst, const ZDData *d, double x, double ry, MechZD *zd) {
    MechStatus st = mech_zd(&d->p, x, ry, zd);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2)
        return inst_fail(inst, "the orbit leaves the domain N at x = %.9g, y = r_y = %.9g: %s", x,
                         ry, mech_status_text(st));
    if (zd->alpha * d->alpha_sign <= 0.0)
        return inst_fail(inst, "alpha changes sign at x = %.9g (g_y = 0): the orbit leaves the "
                         "domain N", x);
    return MODEL_OK;
}

static void reference(const Instance *inst, const ZDData *d, double t, double *r, double *rd) {
    const double *v = inst_values(inst);
    double phase = d->omega_r * (t - d->t0);
    *r = v[VR_X_C] + v[VR_AMPLITUDE] * cos(phase);
    *rd = -v[VR_AMPLITUDE] * d->omega_r * sin(phase);
}

static int initialize(Instance *inst, double t0, double *y0) {
    const double *v = inst_values(inst);
    ZDData *d = inst_data(inst);
    MechZD zd;
    mech_params_from_values(v, &d->p);
    d->t0 = t0;
    d->omega_r = 2.0 * MECH_PI / v[VR_T_R];
    y0[0] = v[VR_X_C] + v[VR_AMPLITUDE];
    y0[1] = 0.0;
    y0[2] = 0.0;
    y0[3] = 0.0;
    MechStatus st = mech_zd(&d->p, y0[0], v[VR_R_Y], &zd);
    if (st != MECH_OK)
        return inst_fail(inst, "start (x, y) = (x_c + amplitude, r_y) = (%.9g, %.9g) is outside "
                         "the domain N: %s", y0[0], v[VR_R_Y], mech_status_text(st));
    d->alpha_sign = zd.alpha > 0.0 ? 1.0 : -1.0;
    d->alpha_start = fabs(zd.alpha);
    st = mech_center(&d->p, v[VR_X_C], v[VR_R_Y], &d->x0, &d->Omega);
    if (st != MECH_OK)
        return inst_fail(inst, "equilibrium of the zero dynamics near x_c = %.9g: %s", v[VR_X_C],
                         mech_status_text(st));
    return MODEL_OK;
}

static int rhs(Instance *inst, double t, const double *y, double *ydot) {
    const double *v = inst_values(inst);
    const ZDData *d = inst_data(inst);
    MechZD zd;
    if (zd_at(inst, d, y[0], v[VR_R_Y], &zd) != MODEL_OK) return MODEL_RECOVERABLE;
    double xd2 = y[1] * y[1];
    double tau = (zd.tau_a * xd2 + zd.tau_b) / zd.alpha;
    double r, rd;
    reference(inst, d, t, &r, &rd);
    double e1 = y[0] - r, e2 = y[1] - rd;
    ydot[0] = y[1];
    ydot[1] = -(zd.beta * xd2 + zd.gamma) / zd.alpha;
    ydot[2] = v[VR_Q_X] * e1 * e1 + v[VR_Q_V] * e2 * e2;
    ydot[3] = tau * tau;
    return MODEL_OK;
}

static int outputs(Instance *inst, double t, const double *y) {
    const double *v = inst_values(inst);
    const ZDData *d = inst_data(inst);
    double *out = inst_out(inst);
    MechZD zd;
    if (zd_at(inst, d, y[0], v[VR_R_Y], &zd) != MODEL_OK) return MODEL_ERROR;
    double r, rd;
    reference(inst, d, t, &r, &rd);
    double e1 = y[0] - r, e2 = y[1] - rd;
    double db = v[VR_DELTA_B] - v[VR_DELTA_MIN], dt = v[VR_DELTA_T] - v[VR_DELTA_MIN];
    out[VR_X] = y[0];
    out[VR_XDOT] = y[1];
    out[VR_TAU] = (zd.tau_a * y[1] * y[1] + zd.tau_b) / zd.alpha;
    out[VR_R_X] = r;
    out[VR_R_XDOT] = rd;
    out[VR_ACCURACY] = y[2] + v[VR_S_X] * e1 * e1 + v[VR_S_V] * e2 * e2;
    out[VR_ENERGY] = y[3];
    out[VR_J1] = out[VR_ACCURACY] + v[VR_R] * y[3];
    out[VR_J2] = out[VR_J1] + v[VR_L_B] * db * db + v[VR_L_T] * dt * dt;
    out[VR_MASS] = mech_total_mass(&d->p);
    out[VR_M3] = d->p.m[2];
    out[VR_M4] = d->p.m[3];
    out[VR_OMEGA] = d->Omega;
    out[VR_X0] = d->x0;
    return MODEL_OK;
}

static int roots(Instance *inst, double t, const double *y, double *g) {
    (void)t;
    const ZDData *d = inst_data(inst);
    const double ry = inst_values(inst)[VR_R_Y];
    const double chi[2] = {y[0], ry};
    double alpha;
    mech_margins(&d->p, chi, g);
    MechStatus st = mech_alpha(&d->p, y[0], ry, &alpha);
    g[MECH_N_MARGINS] = (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2)
                            ? fmin(g[0], g[1])
                            : d->alpha_sign * alpha / d->alpha_start - ALPHA_MARGIN;
    return MODEL_OK;
}

static int root_failure(Instance *inst, double t, const double *y, int i) {
    (void)t;
    if (i == MECH_N_MARGINS)
        return inst_fail(inst, "alpha reaches zero at x = %.9g (g_y = 0, the input cannot hold y = r_y): "
                         "the orbit leaves the domain N", y[0]);
    return inst_fail(inst, "the orbit leaves the domain N at x = %.9g: %s", y[0],
                     mech_status_text(mech_margin_status(i)));
}

const ModelSpec MODEL = {
    .name = "ZeroDynamics",
    .token = "{9d4c7b36-2e58-4a0f-b1c3-6f8e2d5a7c02}",
    .description = "Zero dynamics of the five-bar mechanism under the virtual constraint y = r_y "
                   "(alpha xdd + beta xd^2 + gamma = 0), from (x_c + amplitude, 0), with the "
                   "feedforward torque and the costs J1, J2 of Tilli et al. integrated inside "
                   "(CVODE Adams, dense Newton).",
    .vars = VARS,
    .n_vars = N_VARS,
    .n_states = 4,
    .state_scale = SCALE,
    .stiff = 0,
    /* at rtol 1e-10 the orbit stays at Adams orders <= 8 (J1 unchanged to the last bit on
     * the benchmark's designs), and allowing 12 costs ~12 % of an evaluation */
    .max_order = 8,
    .data_size = sizeof(ZDData),
    .default_stop = 0.4579,
    .default_step = 0.4579 / 100,
    .default_tolerance = 1e-10,
    .initialize = initialize,
    .retune = NULL,
    .rhs = rhs,
    .outputs = outputs,
    .n_roots = MECH_N_MARGINS + 1,
    .roots = roots,
    .root_failure = root_failure,
};
