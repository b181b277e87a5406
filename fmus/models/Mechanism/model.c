/* Mechanism: the five-bar plant in minimal coordinates chi = (x, y), driven by u on joint 1.
 * State (x, y, xdot, ydot); M_chi chi_dd + n_chi + G_chi = B_chi u (fmus/mechanism). */
#include "../mechanism_params.h"

enum {
    VR_X_START = VR_MECH_END, VR_Y_START, VR_XDOT_START, VR_YDOT_START,
    VR_U,
    VR_X, VR_Y, VR_XDOT, VR_YDOT, VR_Q1, VR_Q2, VR_Q3, VR_Q4, VR_E,
    N_VARS
};

static const VarInfo VARS[N_VARS] = {
    MECH_PARAM_VARS(VAR_TUNABLE),
    {"x_start", CAUS_PARAMETER, VAR_FIXED, -0.0235, -10, 10, "m", "initial end-effector position x (joint D)"},
    {"y_start", CAUS_PARAMETER, VAR_FIXED, 0.175, -10, 10, "m", "initial end-effector position y (joint D)"},
    {"xdot_start", CAUS_PARAMETER, VAR_FIXED, 0, -100, 100, "m/s", "initial end-effector velocity x"},
    {"ydot_start", CAUS_PARAMETER, VAR_FIXED, 0, -100, 100, "m/s", "initial end-effector velocity y"},
    {"u", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e4, 1e4, "N.m", "torque on the actuated joint 1 at A (held over a step)"},
    {"x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "end-effector position x (joint D)"},
    {"y", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "end-effector position y (joint D)"},
    {"xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "end-effector velocity x"},
    {"ydot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "end-effector velocity y"},
    {"q1", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "absolute angle of link 1 (actuated)"},
    {"q2", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 2 relative to link 1"},
    {"q3", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 3 relative to link 2"},
    {"q4", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 4 relative to link 3"},
    {"E", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "J", "total mechanical energy: kinetic + spring"},
};

static const double SCALE[4] = {1e-4, 1e-4, 1e-3, 1e-3}; /* atol = rtol * scale: tight, for energy conservation */

/* Strict: inside N. Otherwise only where the kinematics close (the root functions end a run
 * at the border of N, and CVODE may evaluate trial states just beyond it). */
static int pose_ok(Instance *inst, const MechParams *p, const double chi[2], MechPose *pose,
                   int strict) {
    MechStatus st = mech_pose(p, chi, pose);
    if (st == MECH_OK || (!strict && st != MECH_IK_DYAD1 && st != MECH_IK_DYAD2)) return 1;
    inst_fail(inst, "(x, y) = (%.9g, %.9g) leaves the minimal-form domain: %s", chi[0], chi[1],
              mech_status_text(st));
    return 0;
}

static int initialize(Instance *inst, double t0, double *y0) {
    (void)t0;
    const double *v = inst_values(inst);
    MechParams *p = inst_data(inst);
    MechPose pose;
    mech_params_from_values(v, p);
    y0[0] = v[VR_X_START];
    y0[1] = v[VR_Y_START];
    y0[2] = v[VR_XDOT_START];
    y0[3] = v[VR_YDOT_START];
    if (!pose_ok(inst, p, y0, &pose, 1))
        return inst_fail(inst, "start state (x_start, y_start) = (%.9g, %.9g) is outside the "
                         "reachable workspace: %s", y0[0], y0[1], mech_status_text(mech_pose(p, y0, &pose)));
    /* the minimal form needs a positive definite mass matrix: with every mass and inertia 0
     * (or a combination that gives no inertia in some direction) the motion is undefined */
    MechDynamics dyn;
    mech_dynamics(p, &pose, y0 + 2, &dyn);
    double det = dyn.M[0][0] * dyn.M[1][1] - dyn.M[0][1] * dyn.M[1][0];
    double scale = fabs(dyn.M[0][0]) + fabs(dyn.M[1][1]);
    if (!(dyn.M[0][0] > 0.0 && det > 1e-12 * scale * scale) || !isfinite(dyn.f[0] + dyn.f[1] + dyn.g[0] + dyn.g[1]))
        return inst_fail(inst, "the mass matrix M_chi = [%.6g %.6g; %.6g %.6g] at the start state is "
                         "singular: the links' masses and inertias (m_1 = %g, m_2 = %g, m_3_ref = %g, "
                         "m_4_ref = %g, Jc_1 = %g, Jc_2 = %g, Jc_3_ref = %g, Jc_4_ref = %g) give no "
                         "inertia in some direction", dyn.M[0][0], dyn.M[0][1], dyn.M[1][0],
                         dyn.M[1][1], v[VR_M1], v[VR_M2], v[VR_M3_REF], v[VR_M4_REF], v[VR_JC1],
                         v[VR_JC2], v[VR_JC3_REF], v[VR_JC4_REF]);
    return MODEL_OK;
}

static int retune(Instance *inst) {
    mech_params_from_values(inst_values(inst), inst_data(inst));
    return MODEL_OK;
}

static int rhs(Instance *inst, double t, const double *y, double *ydot) {
    (void)t;
    const MechParams *p = inst_data(inst);
    MechPose pose;
    MechDynamics dyn;
    if (!pose_ok(inst, p, y, &pose, 0)) return MODEL_RECOVERABLE;
    mech_dynamics(p, &pose, y + 2, &dyn);
    double u = inst_values(inst)[VR_U];
    ydot[0] = y[2];
    ydot[1] = y[3];
    ydot[2] = dyn.f[0] + dyn.g[0] * u;
    ydot[3] = dyn.f[1] + dyn.g[1] * u;
    return MODEL_OK;
}

static int outputs(Instance *inst, double t, const double *y) {
    (void)t;
    const MechParams *p = inst_data(inst);
    double *out = inst_out(inst);
    MechPose pose;
    MechDynamics dyn;
    if (!pose_ok(inst, p, y, &pose, 0)) return MODEL_ERROR;
    mech_dynamics(p, &pose, y + 2, &dyn);
    out[VR_X] = y[0];
    out[VR_Y] = y[1];
    out[VR_XDOT] = y[2];
    out[VR_YDOT] = y[3];
    for (int i = 0; i < 4; i++) out[VR_Q1 + i] = pose.q[i];
    out[VR_E] = dyn.kinetic + dyn.potential;
    return MODEL_OK;
}

static int roots(Instance *inst, double t, const double *y, double *g) {
    (void)t;
    mech_margins(inst_data(inst), y, g);
    return MODEL_OK;
}

static int root_failure(Instance *inst, double t, const double *y, int i) {
    (void)t;
    return inst_fail(inst, "(x, y) = (%.9g, %.9g) leaves the minimal-form domain N: %s", y[0],
                     y[1], mech_status_text(mech_margin_status(i)));
}

const ModelSpec MODEL = {
    .name = "Mechanism",
    .token = "{5b1f0e2a-8c1d-4f3e-9a61-7d2c0b9e4a01}",
    .description = "Five-bar linkage A-C-D-E-B with torsional springs (k_b on link 4 at B, k_t at "
                   "joint E), end-effector D, torque u on joint 1; minimal coordinates (x, y) of D, "
                   "no gravity, no damping. Integrated with CVODE (Adams, dense Newton).",
    .vars = VARS,
    .n_vars = N_VARS,
    .n_states = 4,
    .state_scale = SCALE,
    .method = STEP_CVODE_ADAMS,
    .data_size = sizeof(MechParams),
    .default_stop = 1.0,
    .default_step = 1e-3,
    .default_tolerance = 1e-10,
    .initialize = initialize,
    .retune = retune,
    .rhs = rhs,
    .outputs = outputs,
    .n_roots = MECH_N_MARGINS,
    .roots = roots,
    .on_root = root_failure,
};
