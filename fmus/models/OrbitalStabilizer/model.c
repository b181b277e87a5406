/* OrbitalStabilizer: the transverse-linearization controller of Tilli et al., Sec. 4, after
 * Shiriaev, Perram and Canudas-de-Wit (2005).
 *
 *   u = tau_0 + tau_v v,   tau_0 = -f_y / g_y,  tau_v = 1 / g_y           (paper eq. i_o_lin)
 *   v = -(1/Rc) (2 xd g_v(x, e) / alpha(x), 0, 1) P(s) zeta,  zeta = (I, e, ed)   (eq. v_law)
 *
 * Everything is built from the parameters alone at initialisation, with this instance's own
 * CVODE memory (Adams, fixed-point iteration; created once, kept across Reset):
 *  1. the zero-dynamics orbit alpha xdd + beta xd^2 + gamma = 0 from (x_start, 0), its period
 *     T_q by root finding (xd = 0 at the right turning point, then the return to x_start),
 *     and the normalizing ranges Delta_1, Delta_2 (roots of xdd give the velocity extremes);
 *  2. the orbit tabulated at N_ORBIT + 1 equally spaced times (cubic Hermite in between);
 *  3. Shiriaev's integral I(x, xd) tabulated in x (two quadratures integrated over x);
 *  4. A(t), B(t) of the transverse linearization in zeta, with the g~ terms as complex-step
 *     derivatives of the mechanism library (exact to rounding), and the periodic Riccati
 *     equation dP/dt = -(A'P + PA + Qc - P B B' P / Rc) integrated backward over [0, T_q],
 *     pass after pass from P(T_q) = 0, until P(0) = P(T_q) to `riccati_tolerance` (relative);
 *  5. the closed-loop Floquet multipliers: the monodromy matrix of A - B B' P / Rc.
 * At every evaluation the state (x, xd) is projected onto the orbit to get the phase s (see
 * project()), so the law is orbital, not tied to the clock.
 */
#include <complex.h>
#include <stdio.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_version.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "../mechanism_params.h"

enum {
    VR_R_Y = VR_MECH_END, VR_X_START, VR_QC_I, VR_QC_E, VR_QC_EDOT, VR_RC,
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

static const VarInfo VARS[N_VARS] = {
    MECH_PARAM_VARS(VAR_FIXED),
    {"r_y", CAUS_PARAMETER, VAR_FIXED, 0.175, -10, 10, "m", "height of the virtual constraint y = r_y"},
    {"x_start", CAUS_PARAMETER, VAR_FIXED, -0.0235, -10, 10, "m",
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
    {"x", CAUS_INPUT, VAR_CONTINUOUS, -0.0235, -10, 10, "m", "plant end-effector position x"},
    {"y", CAUS_INPUT, VAR_CONTINUOUS, 0.175, -10, 10, "m", "plant end-effector position y"},
    {"xdot", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e3, 1e3, "m/s", "plant end-effector velocity x"},
    {"ydot", CAUS_INPUT, VAR_CONTINUOUS, 0, -1e3, 1e3, "m/s", "plant end-effector velocity y"},
    OUT("u", "N.m", "torque on joint 1: tau_0 + tau_v v"),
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

#define N_ORBIT 2048   /* intervals of the orbit and P tables over one period */
#define N_XTAB 1024    /* intervals of the table of I in x: [x_start - Delta_1/2, x_turn + Delta_1/2] */
#define NSTATE 9       /* CVODE vector length: the largest problem (the monodromy matrix) */
#define MAX_STEPS 50000L
#define ALPHA_MARGIN 1e-3
/* Work limits, in right-hand-side evaluations (counted in cv_rhs): a design that CVODE can
 * integrate only with far more work than the default one ends initialisation in an error
 * that names the stage and the likely cause, instead of running for minutes. The default
 * design needs about 550 evaluations per orbit integration, 620 per Riccati pass (3 to 5
 * passes) and 600 for the monodromy matrix; an evaluation costs 1-4 us, so even a design
 * that exhausts every limit returns from ExitInitializationMode within about 1 s. */
#define ORBIT_RHS 100000L   /* each of the two orbit integrations */
#define XTAB_RHS 100000L    /* each side of the table of I */
#define PASS_RHS 60000L     /* one backward Riccati pass */
#define RICCATI_RHS 120000L /* all Riccati passes together */
#define FLOQUET_RHS 60000L  /* the monodromy matrix */
#define N_ORBIT_ROOTS (3 + MECH_N_MARGINS)

typedef enum { PB_ORBIT, PB_SHIRIAEV, PB_RICCATI, PB_FLOQUET } Problem;

typedef struct {
    Instance *inst;
    MechParams p;
    double ry, xs, Q[3], Rc;
    /* CVODE: created at the first initialisation, kept across Reset, freed in release() */
    SUNContext ctx;
    void *cvode;
    N_Vector y, atol;
    SUNNonlinearSolver nls;
    int cv_init;
    Problem problem;
    char cv_msg[256];
    long rhs_left;   /* right-hand-side evaluations left in the current stage */
    int budget_hit;  /* the last CVode call ended because rhs_left ran out */
    /* zero dynamics and orbit */
    double alpha_sign, alpha_start, x0, Omega;
    double T, h, t_turn, x_turn, Delta1, Delta2;
    double ox[N_ORBIT + 1], ov[N_ORBIT + 1], oa[N_ORBIT + 1];
    /* P(t) at the orbit nodes and its derivative */
    double P[N_ORBIT + 1][6], dP[N_ORBIT + 1][6];
    /* I(x, xd) = xd^2 - exp(-2 L(x)) (xd_s^2 - 2 In(x)), L' = beta/alpha, In' = exp(2L) gamma/alpha */
    double xg0, hx;
    int k_lo, k_hi;
    double L[N_XTAB + 1], dL[N_XTAB + 1], In[N_XTAB + 1], dIn[N_XTAB + 1];
    /* results of the design */
    double residual, Pmin;
    int passes;
    double floq_re[3], floq_im[3];
} OSData;

/* The model's own failure categories (CAT_MODEL + i), declared in <LogCategories>. */
enum { CAT_NO_ORBIT = CAT_MODEL, CAT_RICCATI, CAT_CONTROLLER_RANGE };

static const CategoryInfo CATEGORIES[] = {
    {"noOrbit", "the parameters give no closed zero-dynamics orbit to stabilize (no centre, "
                "Omega <= 0; x_start at the centre; an orbit that does not close)"},
    {"riccatiFailure", "the periodic Riccati equation has no positive definite periodic solution "
                       "for these weights and this orbit"},
    {"controllerRange", "the measured state is outside the range the controller is built for"},
};

/* P is stored as its upper triangle: 11 12 13 22 23 33 */
static const int SYM[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

/* ------------------------------------------------------------------ interpolation */

static double hermite(double s, double h, double y0, double m0, double y1, double m1) {
    double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * y1 +
           (s3 - s2) * h * m1;
}

/* t into [0, T) and the table interval k, local coordinate s in [0, 1) */
static void locate(const OSData *d, double t, int *k, double *s) {
    double tw = fmod(t, d->T);
    if (tw < 0) tw += d->T;
    double r = tw / d->h;
    int i = (int)floor(r);
    if (i >= N_ORBIT) i = N_ORBIT - 1;
    if (i < 0) i = 0;
    *k = i;
    *s = r - i;
}

static void orbit_at(const OSData *d, double t, double *x, double *v) {
    int k;
    double s;
    locate(d, t, &k, &s);
    *x = hermite(s, d->h, d->ox[k], d->ov[k], d->ox[k + 1], d->ov[k + 1]);
    *v = hermite(s, d->h, d->ov[k], d->oa[k], d->ov[k + 1], d->oa[k + 1]);
}

static void P_at(const OSData *d, double t, double P[6]) {
    int k;
    double s;
    locate(d, t, &k, &s);
    for (int j = 0; j < 6; j++)
        P[j] = hermite(s, d->h, d->P[k][j], d->dP[k][j], d->P[k + 1][j], d->dP[k + 1][j]);
}

/* ------------------------------------------------------------------ mechanism terms */

/* a / b to first order in the imaginary parts (all a complex step of 1e-30 sees) */
static double complex cs_div(double complex a, double complex b) {
    double br = creal(b);
    return creal(a) / br + I * ((cimag(a) * br - creal(a) * cimag(b)) / (br * br));
}

/* xdd of the partially linearized plant at v = 0: f_x + g_x tau_0 = f_x - g_x f_y / g_y */
static MechStatus xdd_cs(const OSData *d, const double complex chi[2], const double complex chid[2],
                         double complex *xdd) {
    MechPoseCS pose;
    MechDynamicsCS dyn;
    MechStatus st = mechcs_pose(&d->p, chi, &pose);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2) return st;
    mechcs_dynamics(&d->p, &pose, chid, &dyn);
    *xdd = dyn.f[0] - dyn.g[0] * cs_div(dyn.f[1], dyn.g[1]);
    return MECH_OK;
}

typedef struct {
    double alpha, beta, gamma, g_e, g_ed, g_v;
} Transverse;

/* The factorization terms of F(x, xd, e, ed, v) = alpha(x) xdd + beta(x) xd^2 + gamma(x),
 * xdd = f_x + g_x (tau_0 + tau_v v) at y = r_y + e, yd = ed (alpha, beta, gamma at y = r_y):
 * g_e = dF/de, g_ed = dF/ded, g_v = dF/dv = alpha g_x / g_y at e = ed = v = 0. The two
 * derivatives are complex steps of the mechanism library (F is quadratic in ed, so the step
 * in ed is exact too). */
static int transverse(const OSData *d, double x, double xd, Transverse *tr) {
    MechZD zd;
    MechStatus st = mech_zd(&d->p, x, d->ry, &zd);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2) return -1;
    tr->alpha = zd.alpha;
    tr->beta = zd.beta;
    tr->gamma = zd.gamma;
    MechPose pose;
    MechDynamics dyn;
    const double chi[2] = {x, d->ry}, chid[2] = {xd, 0.0};
    mech_pose(&d->p, chi, &pose);
    mech_dynamics(&d->p, &pose, chid, &dyn);
    tr->g_v = zd.alpha * dyn.g[0] / dyn.g[1];
    const double hcs = MECH_CS_STEP;
    double complex xdd;
    const double complex chi_e[2] = {x, d->ry + I * hcs}, chid_0[2] = {xd, 0.0};
    if (xdd_cs(d, chi_e, chid_0, &xdd) != MECH_OK) return -1;
    tr->g_e = zd.alpha * cimag(xdd) / hcs;
    const double complex chi_0[2] = {x, d->ry}, chid_e[2] = {xd, I * hcs};
    if (xdd_cs(d, chi_0, chid_e, &xdd) != MECH_OK) return -1;
    tr->g_ed = zd.alpha * cimag(xdd) / hcs;
    return 0;
}

/* A(t) (first row; rows 2, 3 are (0 0 1), (0 0 0)) and B(t) = (b1, 0, 1) on the orbit */
static int coefficients(const OSData *d, double t, double a[3], double *b1, Transverse *tr_out) {
    double x, v;
    Transverse tr;
    orbit_at(d, t, &x, &v);
    if (transverse(d, x, v, &tr) != 0) return -1;
    a[0] = -2.0 * v * tr.beta / tr.alpha;
    a[1] = 2.0 * v * tr.g_e / tr.alpha;
    a[2] = 2.0 * v * tr.g_ed / tr.alpha;
    *b1 = 2.0 * v * tr.g_v / tr.alpha;
    if (tr_out) *tr_out = tr;
    return 0;
}

static void full_A(const double a[3], double A[3][3]) {
    memset(A, 0, 9 * sizeof(double));
    A[0][0] = a[0];
    A[0][1] = a[1];
    A[0][2] = a[2];
    A[1][2] = 1.0;
}

/* dP/dt = -(A'P + PA + Qc - P B B' P / Rc) */
static int riccati_rhs(const OSData *d, double t, const double *p6, double *dp6) {
    double a[3], b1, A[3][3], P[3][3], B[3];
    if (coefficients(d, t, a, &b1, NULL) != 0) return -1;
    full_A(a, A);
    B[0] = b1, B[1] = 0.0, B[2] = 1.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) P[i][j] = p6[SYM[i][j]];
    double PB[3];
    for (int i = 0; i < 3; i++) PB[i] = P[i][0] * B[0] + P[i][2];
    for (int i = 0; i < 3; i++) {
        for (int j = i; j < 3; j++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) s += A[k][i] * P[k][j] + P[i][k] * A[k][j];
            if (i == j) s += d->Q[i];
            s -= PB[i] * PB[j] / d->Rc;
            dp6[SYM[i][j]] = -s;
        }
    }
    return 0;
}

/* dPhi/dt = (A - B B' P / Rc) Phi, Phi row-major */
static int floquet_rhs(const OSData *d, double t, const double *phi, double *dphi) {
    double a[3], b1, A[3][3], p6[6], B[3], K[3];
    if (coefficients(d, t, a, &b1, NULL) != 0) return -1;
    full_A(a, A);
    P_at(d, t, p6);
    B[0] = b1, B[1] = 0.0, B[2] = 1.0;
    for (int j = 0; j < 3; j++)
        K[j] = (B[0] * p6[SYM[0][j]] + B[2] * p6[SYM[2][j]]) / d->Rc;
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

/* ------------------------------------------------------------------ CVODE */

/* the zero dynamics at x cannot be evaluated, or alpha has changed sign */
static int zd_fails(const OSData *d, double x, MechZD *zd) {
    MechStatus st = mech_zd(&d->p, x, d->ry, zd);
    return st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2 || zd->alpha * d->alpha_sign <= 0.0;
}

static int cv_rhs(sunrealtype t, N_Vector yv, N_Vector ydv, void *user) {
    OSData *d = user;
    if (--d->rhs_left < 0) { /* the stage's work limit: CVode returns CV_RHSFUNC_FAIL */
        d->budget_hit = 1;
        return -1;
    }
    const double *y = N_VGetArrayPointer(yv);
    double *dy = N_VGetArrayPointer(ydv);
    for (int i = 0; i < NSTATE; i++) dy[i] = 0.0;
    MechZD zd;
    switch (d->problem) {
    case PB_ORBIT:
        if (zd_fails(d, y[0], &zd)) return 1;
        dy[0] = y[1];
        dy[1] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
        break;
    case PB_SHIRIAEV: /* the independent variable is x */
        if (zd_fails(d, t, &zd)) return 1;
        dy[0] = zd.beta / zd.alpha;
        dy[1] = exp(2.0 * y[0]) * zd.gamma / zd.alpha;
        break;
    case PB_RICCATI:
        if (riccati_rhs(d, t, y, dy) != 0) return 1;
        break;
    case PB_FLOQUET:
        if (floquet_rhs(d, t, y, dy) != 0) return 1;
        break;
    }
    for (int i = 0; i < NSTATE; i++)
        if (!isfinite(dy[i])) return 1;
    return 0;
}

/* orbit roots: xd, xdd, alpha margin, the domain margins of N */
static int cv_roots(sunrealtype t, N_Vector yv, sunrealtype *g, void *user) {
    (void)t;
    OSData *d = user;
    const double *y = N_VGetArrayPointer(yv);
    MechZD zd;
    const double chi[2] = {y[0], d->ry};
    MechStatus st = mech_zd(&d->p, y[0], d->ry, &zd);
    mech_margins(&d->p, chi, g + 3);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2) {
        g[0] = y[1];
        g[1] = 1.0;
        g[2] = fmin(g[3], g[4]);
        return 0;
    }
    g[0] = y[1];
    g[1] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
    g[2] = d->alpha_sign * zd.alpha / d->alpha_start - ALPHA_MARGIN;
    for (int i = 0; i < N_ORBIT_ROOTS; i++)
        if (!isfinite(g[i])) return -1; /* CVODE's root search cannot end on a NaN */
    return 0;
}

#if SUNDIALS_VERSION_MAJOR >= 7
static void cv_error(int line, const char *func, const char *file, const char *msg, SUNErrCode code,
                     void *user, SUNContext ctx) {
    (void)line, (void)file, (void)code, (void)ctx;
    OSData *d = user;
    snprintf(d->cv_msg, sizeof d->cv_msg, "CVODE %s: %s", func, msg);
}
#else
static void cv_error(int code, const char *module, const char *func, char *msg, void *user) {
    (void)code, (void)module;
    OSData *d = user;
    snprintf(d->cv_msg, sizeof d->cv_msg, "CVODE %s: %s", func, msg);
}
#endif

static void cv_destroy(OSData *d) {
    if (d->cvode) CVodeFree(&d->cvode);
    if (d->nls) SUNNonlinSolFree(d->nls);
    if (d->atol) N_VDestroy(d->atol);
    if (d->y) N_VDestroy(d->y);
    if (d->ctx) SUNContext_Free(&d->ctx);
    d->cvode = NULL, d->nls = NULL, d->atol = NULL, d->y = NULL, d->ctx = NULL;
    d->cv_init = 0;
}

static int cv_create(OSData *d) {
    if (d->cvode) return 0;
#if SUNDIALS_VERSION_MAJOR >= 7
    if (SUNContext_Create(SUN_COMM_NULL, &d->ctx)) return -1;
    SUNContext_ClearErrHandlers(d->ctx);
    SUNContext_PushErrHandler(d->ctx, cv_error, d);
#else
    if (SUNContext_Create(NULL, &d->ctx)) return -1;
#endif
    d->y = N_VNew_Serial(NSTATE, d->ctx);
    d->atol = N_VNew_Serial(NSTATE, d->ctx);
    if (!d->y || !d->atol) return -1;
    d->nls = SUNNonlinSol_FixedPoint(d->y, 0, d->ctx);
    d->cvode = CVodeCreate(CV_ADAMS, d->ctx);
    if (!d->nls || !d->cvode) return -1;
#if SUNDIALS_VERSION_MAJOR < 7
    CVodeSetErrHandlerFn(d->cvode, cv_error, d);
#endif
    return 0;
}

/* Start CVODE on a problem at t0 from y0 (n states; the rest are zero and constant), with
 * a work limit of `rhs` right-hand-side evaluations until the next cv_start or cv_budget. */
static int cv_start(OSData *d, Problem pb, double t0, const double *y0, int n, double rtol,
                    const double *atol, int roots, long rhs) {
    d->problem = pb;
    d->cv_msg[0] = '\0';
    d->rhs_left = rhs;
    d->budget_hit = 0;
    double *y = N_VGetArrayPointer(d->y), *at = N_VGetArrayPointer(d->atol);
    for (int i = 0; i < NSTATE; i++) {
        y[i] = i < n ? y0[i] : 0.0;
        at[i] = i < n ? atol[i] : 1.0;
    }
    int flag;
    if (!d->cv_init) {
        flag = CVodeInit(d->cvode, cv_rhs, t0, d->y);
        if (flag == CV_SUCCESS) flag = CVodeSetUserData(d->cvode, d);
        if (flag == CV_SUCCESS) flag = CVodeSetNonlinearSolver(d->cvode, d->nls);
        if (flag == CV_SUCCESS) flag = CVodeSetMaxNumSteps(d->cvode, MAX_STEPS);
        if (flag == CV_SUCCESS) flag = CVodeSetMaxHnilWarns(d->cvode, -1);
        if (flag != CV_SUCCESS) return flag;
        d->cv_init = 1;
    } else {
        flag = CVodeReInit(d->cvode, t0, d->y);
        if (flag != CV_SUCCESS) return flag;
    }
    flag = CVodeSVtolerances(d->cvode, rtol, d->atol);
    if (flag == CV_SUCCESS) flag = CVodeRootInit(d->cvode, roots ? N_ORBIT_ROOTS : 0, roots ? cv_roots : NULL);
    return flag;
}

/* ------------------------------------------------------------------ small linear algebra */

/* eigenvalues of a symmetric 3x3 matrix (closed form); returns the smallest */
static double sym3_min_eig(const double p6[6]) {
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
    return q + 2.0 * p * cos(phi + 2.0 * MECH_PI / 3.0);
}

/* eigenvalues of a general 3x3 matrix: one real root of the characteristic polynomial by
 * bisection + Newton, the other two from the deflated quadratic; sorted by modulus, largest
 * first, a complex pair with the positive imaginary part first */
static void eig3(const double M[9], double re[3], double im[3]) {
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

/* ------------------------------------------------------------------ initialisation steps */

/* why the CVode call of a stage failed: its work limit, or CVODE's own message */
static const char *cv_why(const OSData *d, char *buf, size_t size, long limit) {
    if (d->budget_hit)
        snprintf(buf, size, "the work limit of %ld right-hand-side evaluations was reached", limit);
    else
        snprintf(buf, size, "%.150s", d->cv_msg[0] ? d->cv_msg : "CVODE failed");
    return buf;
}

static int cv_category(const OSData *d) { return d->budget_hit ? CAT_WORK_LIMIT : CAT_SOLVER_FAILURE; }

/* 1 + 2: the orbit, its period and ranges, the table */
static int build_orbit(Instance *inst, OSData *d) {
    const double y0[2] = {d->xs, 0.0}, atol[2] = {1e-15, 1e-14};
    double period_guess = 2.0 * MECH_PI / sqrt(d->Omega);
    double t_max = 20.0 * period_guess, t = 0.0;
    char why[200];
    int flag = cv_start(d, PB_ORBIT, 0.0, y0, 2, 1e-12, atol, 1, ORBIT_RHS);
    if (flag != CV_SUCCESS)
        return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start the orbit (flag %d) %s", flag, d->cv_msg);
    CVodeSetStopTime(d->cvode, t_max);
    int n_xd_roots = 0;
    double vmax = -INF, vmin = INF;
    const double *y = N_VGetArrayPointer(d->y);
    while (n_xd_roots < 2) {
        flag = CVode(d->cvode, t_max, d->y, &t, CV_NORMAL);
        if (flag == CV_ROOT_RETURN) {
            int found[N_ORBIT_ROOTS] = {0};
            CVodeGetRootInfo(d->cvode, found);
            for (int i = 2; i < N_ORBIT_ROOTS; i++) {
                if (!found[i]) continue;
                if (i == 2)
                    return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the zero-dynamics orbit from x_start = "
                                        "%.9g (r_y = %.9g) reaches alpha = 0 (g_y = 0) at x = %.9g, "
                                        "t = %.6g: it leaves the domain N", d->xs, d->ry, y[0], t);
                return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the zero-dynamics orbit from x_start = %.9g "
                                    "(r_y = %.9g) leaves the domain N at x = %.9g, t = %.6g: %s", d->xs,
                                    d->ry, y[0], t, mech_status_text(mech_margin_status(i - 3)));
            }
            if (found[1]) {
                vmax = fmax(vmax, y[1]);
                vmin = fmin(vmin, y[1]);
            }
            if (found[0]) {
                n_xd_roots++;
                if (n_xd_roots == 1) {
                    d->t_turn = t;
                    d->x_turn = y[0];
                } else {
                    d->T = t;
                }
            }
        } else if (flag == CV_TSTOP_RETURN || flag == CV_SUCCESS) {
            return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.9g does "
                                "not return to xdot = 0 within %.3g s (20 linearized periods, Omega = "
                                "%.6g): no closed orbit", d->xs, t_max, d->Omega);
        } else if (d->budget_hit) {
            return inst_fail_as(inst, CAT_WORK_LIMIT, "the zero-dynamics orbit from x_start = %.9g did "
                                "not return to xdot = 0 within the work limit of %ld right-hand-side "
                                "evaluations (reached t = %.6g of at most %.3g s): the orbit is too slow "
                                "or too fast to resolve (Omega = %.6g at x0 = %.9g; k_b = %g, k_t = %g)",
                                d->xs, ORBIT_RHS, t, t_max, d->Omega, d->x0, d->p.k_b, d->p.k_t);
        } else {
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "the zero-dynamics orbit from x_start = %.9g "
                                "could not be integrated (CVODE flag %d at t = %.6g, x = %.9g): it "
                                "leaves the domain N? %s", d->xs, flag, t, y[0], d->cv_msg);
        }
    }
    if (!(vmax > 0 && vmin < 0))
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.9g has no "
                            "velocity extremes", d->xs);
    double closure = fabs(y[0] - d->xs);
    d->Delta1 = fabs(d->x_turn - d->xs);
    d->Delta2 = vmax - vmin;
    if (d->Delta1 < 1e-9)
        return inst_fail_as(inst, CAT_NO_ORBIT, "x_start = %.9g is the centre of the zero dynamics: "
                            "no orbit", d->xs);
    if (closure > 1e-6 * d->Delta1)
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.12g does not "
                            "close: it returns to xdot = 0 at x = %.12g", d->xs, y[0]);
    /* the table: a second pass, output at t_k = k T / N */
    d->h = d->T / N_ORBIT;
    flag = cv_start(d, PB_ORBIT, 0.0, y0, 2, 1e-12, atol, 0, ORBIT_RHS);
    if (flag != CV_SUCCESS)
        return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not restart the orbit (flag %d)", flag);
    CVodeSetStopTime(d->cvode, d->T);
    MechZD zd;
    for (int k = 0; k <= N_ORBIT; k++) {
        if (k > 0) {
            double tk = k == N_ORBIT ? d->T : k * d->h;
            flag = CVode(d->cvode, tk, d->y, &t, CV_NORMAL);
            if (flag < 0)
                return inst_fail_as(inst, cv_category(d), "orbit table from x_start = %.9g: CVODE flag "
                                    "%d at t = %.6g of T_q = %.6g: %s", d->xs, flag, t, d->T,
                                    cv_why(d, why, sizeof why, ORBIT_RHS));
        }
        d->ox[k] = y[0];
        d->ov[k] = y[1];
        mech_zd(&d->p, y[0], d->ry, &zd);
        d->oa[k] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
    }
    return MODEL_OK;
}

/* 3: L(x), In(x) on the x grid, as far as the domain N allows (at least the orbit) */
static int build_shiriaev(Instance *inst, OSData *d) {
    d->hx = 2.0 * d->Delta1 / N_XTAB;
    double dir = d->x_turn > d->xs ? 1.0 : -1.0;
    int k0 = N_XTAB / 4; /* x_start; x_turn is at 3 N/4 */
    d->hx *= dir;
    d->xg0 = d->xs - k0 * d->hx;
    /* the valid nodes around the orbit */
    int ok[N_XTAB + 1];
    for (int k = 0; k <= N_XTAB; k++) {
        double x = d->xg0 + k * d->hx, g[MECH_N_MARGINS];
        const double chi[2] = {x, d->ry};
        MechZD zd;
        MechStatus st = mech_zd(&d->p, x, d->ry, &zd);
        mech_margins(&d->p, chi, g);
        ok[k] = st == MECH_OK && d->alpha_sign * zd.alpha / d->alpha_start > ALPHA_MARGIN;
        for (int i = 0; i < MECH_N_MARGINS; i++) ok[k] = ok[k] && g[i] > 0;
    }
    d->k_lo = k0;
    while (d->k_lo > 0 && ok[d->k_lo - 1]) d->k_lo--;
    d->k_hi = k0;
    while (d->k_hi < N_XTAB && ok[d->k_hi + 1]) d->k_hi++;
    if (d->k_hi < 3 * N_XTAB / 4 || !ok[k0])
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the domain N does not contain the x range "
                            "[%.9g, %.9g] of the orbit from x_start = %.9g (r_y = %.9g)",
                            fmin(d->xs, d->x_turn), fmax(d->xs, d->x_turn), d->xs, d->ry);
    char why[200];
    /* integrate in x from x_start both ways */
    const double y0[2] = {0.0, 0.0}, atol[2] = {1e-14, 1e-14};
    MechZD zd;
    for (int side = 0; side < 2; side++) {
        int step = side == 0 ? 1 : -1, kend = side == 0 ? d->k_hi : d->k_lo;
        int flag = cv_start(d, PB_SHIRIAEV, d->xs, y0, 2, 1e-12, atol, 0, XTAB_RHS);
        if (flag != CV_SUCCESS)
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start the I table (flag %d)", flag);
        CVodeSetStopTime(d->cvode, d->xg0 + kend * d->hx);
        const double *y = N_VGetArrayPointer(d->y);
        for (int k = k0; step * (kend - k) >= 0; k += step) {
            double xk = d->xg0 + k * d->hx, xr;
            if (k != k0) {
                int f = CVode(d->cvode, xk, d->y, &xr, CV_NORMAL);
                if (f < 0)
                    return inst_fail_as(inst, cv_category(d), "table of Shiriaev's I: CVODE flag %d at "
                                        "x = %.9g: %s", f, xr, cv_why(d, why, sizeof why, XTAB_RHS));
            }
            mech_zd(&d->p, xk, d->ry, &zd);
            d->L[k] = y[0];
            d->In[k] = y[1];
            d->dL[k] = zd.beta / zd.alpha;
            d->dIn[k] = exp(2.0 * y[0]) * zd.gamma / zd.alpha;
        }
    }
    return MODEL_OK;
}

static int shiriaev_I(const OSData *d, double x, double xd, double *Iv) {
    double r = (x - d->xg0) / d->hx;
    if (!(r >= d->k_lo && r <= d->k_hi)) return -1;
    int k = (int)floor(r);
    if (k >= d->k_hi) k = d->k_hi - 1;
    double s = r - k;
    double L = hermite(s, d->hx, d->L[k], d->dL[k], d->L[k + 1], d->dL[k + 1]);
    double In = hermite(s, d->hx, d->In[k], d->dIn[k], d->In[k + 1], d->dIn[k + 1]);
    /* xd_s = 0 at the orbit start */
    *Iv = xd * xd + 2.0 * exp(-2.0 * L) * In;
    return 0;
}

/* the weights, for the messages of a Riccati failure */
static void weights(const OSData *d, char *buf, size_t size) {
    snprintf(buf, size, "Qc_I = %g, Qc_e = %g, Qc_edot = %g, Rc = %g", d->Q[0], d->Q[1], d->Q[2], d->Rc);
}

/* 4: backward passes of the Riccati equation until P(0) = P(T_q), within PASS_RHS
 * evaluations per pass and RICCATI_RHS for all of them */
static int solve_riccati(Instance *inst, OSData *d, double tol, int max_passes) {
    double PT[6] = {0, 0, 0, 0, 0, 0}, atol[6];
    for (int j = 0; j < 6; j++) atol[j] = 1e-9;
    const double *y = N_VGetArrayPointer(d->y);
    char w[160];
    weights(d, w, sizeof w);
    long total = RICCATI_RHS;
    d->residual = INF;
    double before = INF; /* the residual of the pass before */
    int stalled = 0;     /* passes in a row that left the residual as it was */
    for (d->passes = 1; d->passes <= max_passes; d->passes++) {
        long limit = total < PASS_RHS ? total : PASS_RHS;
        int flag = cv_start(d, PB_RICCATI, d->T, PT, 6, 1e-11, atol, 0, limit);
        if (flag != CV_SUCCESS)
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start Riccati pass %d (flag %d)",
                                d->passes, flag);
        CVodeSetStopTime(d->cvode, 0.0);
        for (int k = N_ORBIT; k >= 0; k--) {
            double t = d->T;
            if (k < N_ORBIT) {
                double tk = k == 0 ? 0.0 : k * d->h;
                flag = CVode(d->cvode, tk, d->y, &t, CV_NORMAL);
                if (flag < 0 && d->budget_hit && limit < PASS_RHS)
                    return inst_fail_as(inst, CAT_WORK_LIMIT, "the periodic Riccati equation did not "
                                        "converge within the work limit of %ld right-hand-side "
                                        "evaluations for all passes (pass %d stopped at t = %.6g of "
                                        "T_q = %.6g; residual %.3g after the pass before): it converges "
                                        "too slowly for these weights (%s)", RICCATI_RHS, d->passes,
                                        t, d->T, d->residual, w);
                if (flag < 0 && d->budget_hit)
                    return inst_fail_as(inst, CAT_WORK_LIMIT, "Riccati pass %d did not reach t = 0 "
                                        "within the work limit of %ld right-hand-side evaluations "
                                        "(stopped at t = %.6g of T_q = %.6g): the equation is too stiff "
                                        "for these weights (%s: is Rc too small or a Qc too large?)",
                                        d->passes, PASS_RHS, t, d->T, w);
                if (flag < 0)
                    return inst_fail_as(inst, CAT_SOLVER_FAILURE, "Riccati pass %d: CVODE flag %d at "
                                        "t = %.6g of T_q = %.6g (%s): %s", d->passes, flag, t, d->T, w,
                                        d->cv_msg[0] ? d->cv_msg : "no further detail");
            }
            for (int j = 0; j < 6; j++) d->P[k][j] = k == N_ORBIT ? PT[j] : y[j];
        }
        total -= limit - d->rhs_left;
        double diff = 0.0, scale = 0.0;
        for (int j = 0; j < 6; j++) {
            if (!isfinite(d->P[0][j]))
                return inst_fail_as(inst, CAT_NON_FINITE, "Riccati pass %d: P(0) is not finite (%s)",
                                    d->passes, w);
            diff = fmax(diff, fabs(d->P[0][j] - PT[j]));
            scale = fmax(scale, fabs(d->P[0][j]));
            PT[j] = d->P[0][j];
        }
        before = d->residual;
        d->residual = scale > 0 ? diff / scale : INF;
        if (d->residual <= tol) break;
        /* P(0) growing by the same amount every pass (residual 1/k): no periodic solution */
        if (d->passes >= 4 && fabs(d->residual * d->passes - 1.0) < 0.02 &&
            fabs(before * (d->passes - 1) - 1.0) < 0.02)
            return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati equation has no periodic "
                                "solution: P(0) grows by the same amount in every backward pass "
                                "(residual %.3g after %d passes, %s), so the transverse linearization "
                                "of this orbit cannot be stabilized with these weights", d->residual,
                                d->passes, w);
        /* stagnation: the passes no longer reduce the residual (rounding at these weights) */
        stalled = d->residual < 1e-3 && d->residual > 0.999 * before ? stalled + 1 : 0;
        if (stalled >= 3)
            return inst_fail_as(inst, CAT_RICCATI, "the backward Riccati passes stagnate at "
                                "max|P(0) - P(T_q)| / max|P(0)| = %.3g > riccati_tolerance = %.3g after "
                                "%d passes (%s): P cannot be resolved to that tolerance; raise "
                                "riccati_tolerance or bring the weights closer together", d->residual,
                                tol, d->passes, w);
        if (total <= 0 && d->passes < max_passes)
            return inst_fail_as(inst, CAT_WORK_LIMIT, "the periodic Riccati equation did not converge "
                                "within the work limit of %ld right-hand-side evaluations for all passes "
                                "(%d passes, residual %.3g > riccati_tolerance = %.3g): it converges too "
                                "slowly for these weights (%s)", RICCATI_RHS, d->passes, d->residual,
                                tol, w);
    }
    if (d->passes <= max_passes) /* converged: dP/dt at the nodes, for the interpolation of P */
        for (int k = 0; k <= N_ORBIT; k++)
            if (riccati_rhs(d, k * d->h, d->P[k], d->dP[k]) != 0)
                return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the periodic Riccati solution: the orbit "
                                    "leaves the domain N at t = %.6g", k * d->h);
    if (d->passes > max_passes) {
        d->passes = max_passes;
        return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati equation did not converge in "
                            "max_passes = %d backward passes: max|P(0) - P(T_q)| / max|P(0)| = %.3g > "
                            "riccati_tolerance = %.3g (%s)", max_passes, d->residual, tol, w);
    }
    d->Pmin = INF;
    for (int k = 0; k <= N_ORBIT; k++) d->Pmin = fmin(d->Pmin, sym3_min_eig(d->P[k]));
    if (!(d->Pmin > 0))
        return inst_fail_as(inst, CAT_RICCATI, "the periodic Riccati solution is not positive definite: "
                            "smallest eigenvalue %.6g (%s; is (A, B) controllable?)", d->Pmin, w);
    return MODEL_OK;
}

/* 5: the monodromy matrix of the closed-loop transverse system and its eigenvalues */
static int floquet(Instance *inst, OSData *d) {
    double phi0[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, atol[9], t = 0.0;
    char why[200];
    for (int j = 0; j < 9; j++) atol[j] = 1e-13;
    int flag = cv_start(d, PB_FLOQUET, 0.0, phi0, 9, 1e-11, atol, 0, FLOQUET_RHS);
    if (flag == CV_SUCCESS) flag = CVodeSetStopTime(d->cvode, d->T);
    if (flag == CV_SUCCESS) flag = CVode(d->cvode, d->T, d->y, &t, CV_NORMAL);
    if (flag < 0)
        return inst_fail_as(inst, cv_category(d), "closed-loop monodromy: CVODE flag %d at t = %.6g of "
                            "T_q = %.6g: %s", flag, t, d->T, cv_why(d, why, sizeof why, FLOQUET_RHS));
    const double *phi = N_VGetArrayPointer(d->y);
    for (int j = 0; j < 9; j++)
        if (!isfinite(phi[j]))
            return inst_fail_as(inst, CAT_NON_FINITE, "closed-loop monodromy matrix is not finite");
    eig3(phi, d->floq_re, d->floq_im);
    return MODEL_OK;
}

static int initialize(Instance *inst, double t0, double *y0) {
    (void)t0, (void)y0;
    const double *v = inst_values(inst);
    OSData *d = inst_data(inst);
    d->inst = inst;
    mech_params_from_values(v, &d->p);
    d->ry = v[VR_R_Y];
    d->xs = v[VR_X_START];
    d->Q[0] = v[VR_QC_I], d->Q[1] = v[VR_QC_E], d->Q[2] = v[VR_QC_EDOT];
    d->Rc = v[VR_RC];
    static const char *const qname[3] = {"Qc_I", "Qc_e", "Qc_edot"};
    for (int i = 0; i < 3; i++)
        if (!(d->Q[i] > 0))
            return inst_fail(inst, "%s = %g must be > 0 (Qc positive definite)", qname[i], d->Q[i]);
    if (!(d->Rc > 0)) return inst_fail(inst, "Rc = %g must be > 0", d->Rc);
    if (v[VR_MAX_PASSES] != floor(v[VR_MAX_PASSES]))
        return inst_fail(inst, "max_passes = %.10g must be a whole number of passes", v[VR_MAX_PASSES]);
    if (cv_create(d) != 0)
        return inst_fail_as(inst, CAT_OUT_OF_MEMORY, "could not create the CVODE solver (out of memory?)");

    MechZD zd;
    MechStatus st = mech_zd(&d->p, d->xs, d->ry, &zd);
    if (st != MECH_OK)
        return inst_fail(inst, "the orbit start (x_start, r_y) = (%.9g, %.9g) is outside the domain N: %s",
                         d->xs, d->ry, mech_status_text(st));
    d->alpha_sign = zd.alpha > 0 ? 1.0 : -1.0;
    d->alpha_start = fabs(zd.alpha);
    st = mech_center(&d->p, d->xs, d->ry, &d->x0, &d->Omega);
    if (st != MECH_OK)
        return inst_fail_as(inst, CAT_NO_ORBIT, "no equilibrium of the zero dynamics found from x_start = %.9g: %s", d->xs,
                         mech_status_text(st));
    if (!(d->Omega > 0))
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero dynamics has no centre: Omega = %.6g <= 0 at "
                            "x0 = %.9g (k_b = %g, k_t = %g); there is no periodic orbit to stabilize",
                            d->Omega, d->x0, d->p.k_b, d->p.k_t);
    if (fabs(d->xs - d->x0) <= 1e-9 * fmax(1e-3, fabs(d->x0)))
        return inst_fail_as(inst, CAT_NO_ORBIT, "x_start = %.9g is the centre x0 of the zero dynamics: "
                            "there is no orbit", d->xs);
    int rc = build_orbit(inst, d);
    if (rc == MODEL_OK) rc = build_shiriaev(inst, d);
    if (rc == MODEL_OK) rc = solve_riccati(inst, d, v[VR_RIC_TOL], (int)v[VR_MAX_PASSES]);
    if (rc == MODEL_OK) rc = floquet(inst, d);
    return rc;
}

static void release(Instance *inst) { cv_destroy(inst_data(inst)); }

/* ------------------------------------------------------------------ the control law */

/* Projection onto the orbit (the phase). The orbit point nearest to (x, xd) in the
 * normalized coordinates (x/Delta_1, xd/Delta_2) of the paper's distance d: first the nearest
 * of the N_ORBIT table nodes, then a golden-section search of the squared normalized distance
 * over the two neighbouring intervals on the cubic Hermite interpolant of the orbit. Returns
 * the time s in [0, T_q) of that point; *dist is d((x, xd), Gamma_x). */
static double project(const OSData *d, double x, double xd, double *dist) {
    const double w1 = 1.0 / (d->Delta1 * d->Delta1), w2 = 1.0 / (d->Delta2 * d->Delta2);
    int best = 0;
    double dbest = INF;
    for (int k = 0; k < N_ORBIT; k++) {
        double a = x - d->ox[k], b = xd - d->ov[k], dk = a * a * w1 + b * b * w2;
        if (dk < dbest) dbest = dk, best = k;
    }
    double lo = (best - 1) * d->h, hi = (best + 1) * d->h;
    const double gr = 0.5 * (sqrt(5.0) - 1.0);
    double c = hi - gr * (hi - lo), e = lo + gr * (hi - lo), xo, vo;
    orbit_at(d, c, &xo, &vo);
    double fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    orbit_at(d, e, &xo, &vo);
    double fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    for (int it = 0; it < 60; it++) {
        if (fc < fe) {
            hi = e, e = c, fe = fc;
            c = hi - gr * (hi - lo);
            orbit_at(d, c, &xo, &vo);
            fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        } else {
            lo = c, c = e, fc = fe;
            e = lo + gr * (hi - lo);
            orbit_at(d, e, &xo, &vo);
            fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        }
    }
    double s = 0.5 * (lo + hi), fs;
    orbit_at(d, s, &xo, &vo);
    fs = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    if (dbest < fs) s = best * d->h, fs = dbest; /* never worse than the node */
    *dist = sqrt(fs);
    s = fmod(s, d->T);
    if (s < 0) s += d->T;
    return s;
}

typedef struct {
    double u, v, tau0, e, ed, Iv, s, dist, P[6];
} Law;

static int plant_terms(Instance *inst, const OSData *d, const double st[4], MechDynamics *dyn) {
    MechPose pose;
    MechStatus ms = mech_pose(&d->p, st, &pose);
    if (ms == MECH_IK_DYAD1 || ms == MECH_IK_DYAD2)
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "(x, y) = (%.9g, %.9g) is outside the workspace: %s",
                            st[0], st[1], mech_status_text(ms));
    mech_dynamics(&d->p, &pose, st + 2, dyn);
    if (dyn->g[1] == 0.0)
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "g_y = 0 at (x, y) = (%.9g, %.9g): y cannot be "
                            "controlled", st[0], st[1]);
    return MODEL_OK;
}

static int law(Instance *inst, const OSData *d, const double st[4], Law *o) {
    MechDynamics dyn;
    if (plant_terms(inst, d, st, &dyn) != MODEL_OK) return MODEL_ERROR;
    double x = st[0], xd = st[2];
    o->e = st[1] - d->ry;
    o->ed = st[3];
    if (shiriaev_I(d, x, xd, &o->Iv) != 0)
        return inst_fail_as(inst, CAT_CONTROLLER_RANGE, "x = %.9g is outside the controller's range [%.9g, %.9g] (the orbit's "
                         "x range widened by Delta_1 / 2, within the domain N)", x,
                         fmin(d->xg0 + d->k_lo * d->hx, d->xg0 + d->k_hi * d->hx),
                         fmax(d->xg0 + d->k_lo * d->hx, d->xg0 + d->k_hi * d->hx));
    o->s = project(d, x, xd, &o->dist);
    P_at(d, o->s, o->P);
    const double z[3] = {o->Iv, o->e, o->ed};
    double Pz[3];
    for (int i = 0; i < 3; i++) Pz[i] = o->P[SYM[i][0]] * z[0] + o->P[SYM[i][1]] * z[1] + o->P[SYM[i][2]] * z[2];
    /* 2 xd g~_v(x, e) / alpha(x) = 2 xd g_x / g_y at the measured (x, y) */
    double b1 = 2.0 * xd * dyn.g[0] / dyn.g[1];
    o->v = -(b1 * Pz[0] + Pz[2]) / d->Rc;
    o->tau0 = -dyn.f[1] / dyn.g[1];
    o->u = o->tau0 + o->v / dyn.g[1];
    return MODEL_OK;
}

/* the plant model with u held: chi_dd = f + g u */
static int plant_rate(Instance *inst, const OSData *d, const double st[4], double u, double ds[4]) {
    MechDynamics dyn;
    if (plant_terms(inst, d, st, &dyn) != MODEL_OK) return MODEL_ERROR;
    ds[0] = st[2];
    ds[1] = st[3];
    ds[2] = dyn.f[0] + dyn.g[0] * u;
    ds[3] = dyn.f[1] + dyn.g[1] * u;
    return MODEL_OK;
}

/* the state `dt` ahead under the held u (classical Runge-Kutta, steps of at most 0.5 ms) */
static int predict(Instance *inst, const OSData *d, const double st[4], double u, double dt, double out[4]) {
    int n = (int)ceil(dt / 5e-4);
    double h = dt / n, s[4], k1[4], k2[4], k3[4], k4[4], tmp[4];
    memcpy(s, st, sizeof s);
    for (int it = 0; it < n; it++) {
        if (plant_rate(inst, d, s, u, k1) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + 0.5 * h * k1[i];
        if (plant_rate(inst, d, tmp, u, k2) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + 0.5 * h * k2[i];
        if (plant_rate(inst, d, tmp, u, k3) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + h * k3[i];
        if (plant_rate(inst, d, tmp, u, k4) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    memcpy(out, s, sizeof s);
    return MODEL_OK;
}

static int outputs(Instance *inst, double t, const double *y) {
    (void)t, (void)y;
    const double *v = inst_values(inst);
    const OSData *d = inst_data(inst);
    double *out = inst_out(inst);
    const double st[4] = {v[VR_IN_X], v[VR_IN_Y], v[VR_IN_XDOT], v[VR_IN_YDOT]};
    Law now;
    if (law(inst, d, st, &now) != MODEL_OK) return MODEL_ERROR;
    double u = now.u, vv = now.v;
    double dt = v[VR_DELAY];
    if (dt > 0) {
        /* the law at the state predicted dt ahead with the u of the measured state held */
        double ahead[4];
        Law later;
        if (predict(inst, d, st, now.u, dt, ahead) != MODEL_OK) return MODEL_ERROR;
        if (law(inst, d, ahead, &later) != MODEL_OK) return MODEL_ERROR;
        u = later.u, vv = later.v;
    }
    out[VR_U] = u;
    out[VR_V] = vv;
    out[VR_TAU0] = now.tau0;
    out[VR_E] = now.e;
    out[VR_EDOT] = now.ed;
    out[VR_I] = now.Iv;
    out[VR_PHASE] = now.s / d->T;
    out[VR_DIST] = now.dist;
    out[VR_T_Q] = d->T;
    double xo, vo;
    Transverse tr;
    orbit_at(d, now.s, &xo, &vo);
    if (transverse(d, xo, vo, &tr) != 0)
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the orbit point (%.9g, %.9g) at phase %.6g is outside "
                            "the domain N", xo, vo, now.s / d->T);
    out[VR_X_ORBIT] = xo;
    out[VR_XDOT_ORBIT] = vo;
    out[VR_G_E] = tr.g_e;
    out[VR_G_EDOT] = tr.g_ed;
    out[VR_G_V] = tr.g_v;
    out[VR_ALPHA] = tr.alpha;
    for (int j = 0; j < 6; j++) {
        out[VR_P11 + j] = now.P[j];
        out[VR_P0_11 + j] = d->P[0][j];
    }
    out[VR_P_MIN_EIG] = d->Pmin;
    out[VR_RIC_RESIDUAL] = d->residual;
    out[VR_RIC_PASSES] = d->passes;
    double mx = 0.0;
    for (int i = 0; i < 3; i++) {
        out[VR_FLOQ1_RE + 2 * i] = d->floq_re[i];
        out[VR_FLOQ1_IM + 2 * i] = d->floq_im[i];
        mx = fmax(mx, hypot(d->floq_re[i], d->floq_im[i]));
    }
    out[VR_FLOQ_MAX] = mx;
    out[VR_T_TURN] = d->t_turn;
    out[VR_X_TURN] = d->x_turn;
    out[VR_DELTA_1] = d->Delta1;
    out[VR_DELTA_2] = d->Delta2;
    out[VR_OMEGA] = d->Omega;
    out[VR_X0] = d->x0;
    return MODEL_OK;
}

const ModelSpec MODEL = {
    .name = "OrbitalStabilizer",
    .token = "{3e7a1c52-9b64-4d2f-a8e0-5c1b7f2d9e63}",
    .description = "Orbital stabilizer of the five-bar mechanism's zero-dynamics orbit (Tilli et al. "
                   "Sec. 4; Shiriaev, Perram, Canudas-de-Wit 2005): input-output linearization plus a "
                   "transverse-linearization LQR, u = tau_0 + tau_v v, v = -(1/Rc) B(s)' P(s) zeta, "
                   "zeta = (I, e, edot), with the periodic Riccati solution P computed at "
                   "initialisation (CVODE) and the phase s from projecting (x, xdot) onto the orbit.",
    .vars = VARS,
    .n_vars = N_VARS,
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
    .n_roots = 0,
    .roots = NULL,
    .on_root = NULL,
    .release = release,
    .categories = CATEGORIES,
    .n_categories = (int)(sizeof CATEGORIES / sizeof CATEGORIES[0]),
};
