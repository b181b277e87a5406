/* ZeroDynamics: the internal dynamics under perfect tracking of y = r_y,
 *     alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0,
 * started at the reference's turning point (x_c + amplitude, 0), with the reference
 * r_x(s) = x_c + amplitude cos(2 pi s / T_r) and the paper's costs integrated as extra states
 * under the integrator's error control, so that one doStep over [0, T_r] returns J1 and J2
 * (paper eqs. 13 and 14).
 *
 * Conditioning. tau_0 = (tau_a xd^2 + tau_b) / alpha and xdd = -(beta xd^2 + gamma) / alpha:
 * where |alpha| comes close to zero on the orbit (g_y -> 0) the torque spikes and the error of
 * the integration grows (the table's error and the step control's, amplified by 1 / alpha).
 * So every output point estimates the relative error of its accuracy, energy, J1 and tau_peak
 * (estimated_error) and the design is accepted when it is at most accept_error, else rejected
 * (illConditioned, the estimate in the message): where alpha_margin = min |alpha| / max |alpha|
 * over the x swept so far is at least CHECK_BELOW the estimate is the bound measured over the
 * whole box; below it the costs are solved again from the start at a tolerance CHECK_TIGHTEN
 * times tighter, from the integrator's own first step, and 1.5 x the difference is the estimate;
 * where that is above accept_error the second solution is checked the same way by a third
 * one, and its costs are the outputs. Added to either: the table's error amplified by
 * 1 / alpha_margin (docs/accuracy.md sec. 2).
 * A design whose alpha changes sign, or whose dyad_margin = min(|sin q2|, |sin q4|) falls below
 * dyad_margin_min, is rejected. Both margins depend on x alone (y = r_y), so they are computed
 * exactly over the swept interval (turning points from a root function on xd, minimised by
 * Brent's method), not sampled; alpha_margin_min (default 0: off) still rejects below it.
 * tau_peak = max |tau| over [0, t]: the stages flag the steps near the running maximum,
 * Brent's method locates it on the dense output of that step, and an interior maximum takes
 * its value from the state there as accurate as the steps.
 *
 * Speed. alpha, beta, gamma, tau_a, tau_b are smooth functions of x alone: they are fitted once
 * per run by a Chebyshev series over the stroke the orbit is expected to sweep (checked to
 * 1e-12 of their size, core/chebyshev.h) and the right-hand side evaluates the series there;
 * outside that interval, or if the fit is not accepted, it evaluates the mechanism directly.
 */
#include "../../core/chebyshev.h"
#include "../../core/minimize1d.h"
#include "../../linkage/linkage.h"
#include "linkage_vars.h"

#include <stdio.h> /* arkode_butcher.h needs FILE */

#include <arkode/arkode_butcher_erk.h>

enum {
    VR_X_C = VR_LINKAGE_END, VR_AMPLITUDE, VR_T_R, VR_R_Y,
    VR_Q_X, VR_Q_V, VR_R, VR_S_X, VR_S_V,
    VR_STRUCTURE_COST, /* the kernel's parameters of J2's structure cost */
    VR_ALPHA_MARGIN_MIN = VR_STRUCTURE_COST + LINKAGE_N_STRUCTURE_COST, VR_DYAD_MARGIN_MIN,
    VR_ACCEPT_ERROR,
    VR_X, VR_XDOT, VR_TAU, VR_R_X, VR_R_XDOT,
    VR_ACCURACY, VR_ENERGY, VR_J1, VR_J2, VR_MASS,
    VR_STRUCTURE_OUT, /* the kernel's structure outputs (link masses) */
    VR_OMEGA = VR_STRUCTURE_OUT + LINKAGE_N_STRUCTURE_OUTPUTS, VR_X0,
    VR_TAU_PEAK, VR_ALPHA_MARGIN, VR_DYAD_MARGIN, VR_ESTIMATED_ERROR,
    N_VARS
};


static const VarInfo VARS[] = {
    LINKAGE_PARAM_VARS(VAR_FIXED),
    {"x_c", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_X_C, -10, 10, "m", "centre of the reference stroke r_x"},
    {"amplitude", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_AMPLITUDE, -1, 1, "m",
     "signed amplitude A of r_x = x_c + A cos(2 pi t / T_r) (negative: start at the left end)"},
    {"T_r", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_T_R, 1e-3, 1e3, "s", "period of the reference"},
    {"r_y", CAUS_PARAMETER, VAR_FIXED, LINKAGE_TASK_R_Y, -10, 10, "m", "constant reference height: the virtual constraint y = r_y"},
    {"Q_x", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "1/(m2.s)", "weight of the position error eps_1^2 in the running cost"},
    {"Q_v", CAUS_PARAMETER, VAR_FIXED, 100, 0, 1e12, "s/m2", "weight of the velocity error eps_2^2 in the running cost"},
    {"R", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "1/(N2.m2.s)", "weight of the input energy in J1"},
    {"S_x", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "1/m2", "terminal weight of eps_1(t)^2"},
    {"S_v", CAUS_PARAMETER, VAR_FIXED, 10, 0, 1e12, "s2/m2", "terminal weight of eps_2(t)^2"},
    LINKAGE_STRUCTURE_COST_VARS,
    {"alpha_margin_min", CAUS_PARAMETER, VAR_FIXED, 0, 0, 1, "",
     "reject the design (ill-conditioned) when min |alpha| / max |alpha| over the orbit falls below "
     "this (0: no minimum; accept_error decides)"},
    {"dyad_margin_min", CAUS_PARAMETER, VAR_FIXED, LINKAGE_SINGULAR_MIN, LINKAGE_SINGULAR_MIN, 1, "",
     "reject the design when " LINKAGE_SINGULAR_MIN_TEXT " on the orbit falls below this (" LINKAGE_SINGULAR_CAUSE ")"},
    {"accept_error", CAUS_PARAMETER, VAR_FIXED, 1e-6, 1e-12, 1, "",
     "reject the design (ill-conditioned) when estimated_error exceeds this"},
    {"x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "zero-dynamics position xbar"},
    {"xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "zero-dynamics velocity xbar'"},
    {"tau", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N.m", "feedforward torque tau_0 on the orbit (perfect tracking of y = r_y)"},
    {"r_x", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "reference r_x"},
    {"r_xdot", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m/s", "reference velocity r_x'"},
    {"accuracy", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "",
     "integral of eps' Q eps from 0 to t plus the terminal term eps(t)' S eps(t)"},
    {"energy", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N2.m2.s", "integral of tau^2 from 0 to t"},
    {"J1", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "", "accuracy + R energy (paper eq. 13 at t = T_r)"},
    {"J2", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "", "J1 + " LINKAGE_STRUCTURE_COST_TEXT " (paper eq. 14)"},
    {"mass", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "total moving mass " LINKAGE_MASS_TEXT},
    LINKAGE_STRUCTURE_OUTPUT_VARS,
    {"Omega", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "1/s2",
     "d/dx (gamma/alpha) at x0: the zero dynamics has a centre at (x0, 0) if Omega > 0"},
    {"x0", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "m", "equilibrium of the zero dynamics, gamma(x0) = 0"},
    {"tau_peak", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "N.m", "largest |tau| from 0 to t (peak actuator torque)"},
    {"alpha_margin", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "",
     "min |alpha| / max |alpha| over the x the orbit has swept from 0 to t (1: uniform, 0: g_y = 0)"},
    {"dyad_margin", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "",
     LINKAGE_SINGULAR_TEXT " over the x the orbit has swept from 0 to t (0: " LINKAGE_SINGULAR_ZERO ")"},
    {"estimated_error", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "",
     "estimated relative error of accuracy, energy, J1 and tau_peak at t (the largest of the four)"},
};
_Static_assert(sizeof VARS / sizeof VARS[0] == N_VARS - VR_FIRST, "VARS and the value references disagree");

/* The model's own failure categories (CAT_MODEL + i), declared in <LogCategories>: the
 * pipeline tells a rejected design's cause by them, not by the message's words. */
enum { CAT_ILL_CONDITIONED = CAT_MODEL, CAT_DEAD_POINT };
static const CategoryInfo CATEGORIES[] = {
    {"illConditioned", "the design's zero dynamics come so near g_y = 0 that the costs are not "
                       "resolved: estimated_error above accept_error (or alpha_margin below "
                       "alpha_margin_min)"},
    {"deadPoint", "the orbit brings a dyad within dyad_margin_min of its dead point, or out "
                  "of reach"},
};

/* x, xdot, running accuracy cost, running energy */
static const double SCALE[4] = {1e-3, 1e-2, 1e-3, 1e-4};

/* Exact extremes over a closed x interval of the two domain margins. */
typedef struct {
    double lo, hi;                 /* the interval; lo > hi: empty */
    double alpha_min, alpha_max;   /* of |alpha| */
    double x_alpha_min;
    double dyad_min;               /* of min(|sin q2|, |sin q4|), negative out of reach */
    double x_dyad_min;
} Extremes;

/* A second solution of the same run (the error estimate's): from the start to each output
 * point (stepping on to the stop time as the FMU's own does) at its own tighter tolerance, from the integrator's own first step (the FMU's first
 * step, sized for the box, can pass the error test wrongly where |alpha| is smallest at the
 * start: measured, a 10 % error in energy that no tolerance removes); its peak |tau| over its
 * steps as the FMU's (step ends, interior maxima from the state as accurate as the steps). */
#define CHECK_RUNGS 2
typedef struct {
    Stepper *stepper;         /* created when first needed, kept across Reset */
    Instance *inst;
    int started;              /* since the last initialize */
    double t, rtol;           /* where it is, its tolerance */
    double tau_peak, tau_last;
    double step_end, step_ts, step_tau; /* as ZDData's: the step on_step's pieces lie in */
} Check;

/* The outputs the estimate is about, and the state's, at one output point of one solution. */
typedef struct {
    double accuracy, energy, J1, tau_peak;
    double x, xdot, tau;
} Costs;

typedef struct {
    LinkageParams p;
    double ry, t0, omega_r;   /* reference phase origin and 2 pi / T_r */
    double alpha_sign;        /* sign of alpha at the start: a change of sign leaves N */
    double x0, Omega;
    double x_lo, x_hi;        /* the x the orbit has swept so far */
    int lo_turn, hi_turn;     /* that end is a turning point's x (from the state as accurate as
                               * the steps: the start, or on_root's) */
    Extremes ext;             /* exact margins over [ext.lo, ext.hi] (lazily extended) */
    double tau_peak;          /* max |tau| over the pieces of the trajectory so far */
    double tau_last;          /* |tau| at the end of the last piece */
    double step_end;          /* the end of the internal step whose pieces on_step sees */
    double step_ts, step_tau; /* its interior maximum of |tau| and where (NAN: none above its ends) */
    ChebTable table;          /* alpha, beta, gamma, tau_a, tau_b over the expected stroke */
    /* stage samples since the last accepted step: they say which steps to look at */
    double stage_tau_max, stage_alpha_min, stage_alpha_max;
    double y0[4], tau_start;  /* the start, for the checks */
    Check check[CHECK_RUNGS];
} ZDData;

/* ---------------------------------------------------------------- zero dynamics in x */

/* The zero-dynamics terms at x: from the Chebyshev table where it holds, else directly. */
static LinkageStatus zd_terms(const ZDData *d, double x, LinkageZD *zd) {
    if (d->table.n && x >= d->table.a && x <= d->table.b) {
        double v[CHEB_MAX_FUNCS];
        cheb_eval(&d->table, x, v);
        zd->alpha = v[0], zd->beta = v[1], zd->gamma = v[2], zd->tau_a = v[3], zd->tau_b = v[4];
        return LINKAGE_OK;
    }
    return lk_zd(&d->p, x, d->ry, zd);
}

static int zd_vector(void *ctx, double x, double *out) {
    const ZDData *d = ctx;
    LinkageZD zd;
    if (LINKAGE_NO_POSE(lk_zd(&d->p, x, d->ry, &zd))) return -1;
    out[0] = zd.alpha, out[1] = zd.beta, out[2] = zd.gamma, out[3] = zd.tau_a, out[4] = zd.tau_b;
    return 0;
}

/* The orbit from the turning point x_s swings past the centre x0 to about its mirror image
 * 2 x0 - x_s (less, for the asymmetric orbits of the case study): fit over the swing with
 * room to spare, and over less if that reaches where the terms are not smooth enough. */
static void fit_table(ZDData *d, double x_s) {
    d->table.n = 0;
    double swing = d->x0 - x_s;
    if (!(d->Omega > 0.0) || !(fabs(swing) > 1e-9)) return;
    const double reach[2] = {2.1, 1.6}; /* 2.1: 99 % of the box's orbits sweep less */
    for (int i = 0; i < 2; i++) {
        double lo = x_s - 0.05 * swing, hi = x_s + reach[i] * swing;
        if (cheb_fit(&d->table, zd_vector, d, 5, fmin(lo, hi), fmax(lo, hi)) == 0) return;
    }
}

/* ---------------------------------------------------------------- margins in x */

static double abs_alpha(const ZDData *d, double x) {
    LinkageZD zd;
    return LINKAGE_NO_POSE(zd_terms(d, x, &zd)) ? 0.0 : fabs(zd.alpha);
}

static double dyad_at(const ZDData *d, double x) {
    const double chi[2] = {x, d->ry};
    return lk_singular_margin(&d->p, chi, NULL);
}

static double f_alpha(void *ctx, double x) { return abs_alpha(ctx, x); }
static double f_alpha_neg(void *ctx, double x) { return -abs_alpha(ctx, x); }
static double f_dyad(void *ctx, double x) { return dyad_at(ctx, x); }

#define GRID_DX 1e-3   /* grid spacing before refinement (alpha varies on a scale of mm) */
#define GRID_MAX 64
#define X_TOL 1e-9     /* m: Brent's tolerance in x (1e-6 of the stroke: at an interior minimum the
                        * value is off by ~1e-12 relative; at an end of the interval it is the
                        * grid's exact value) */

/* The smallest f on [a, b]: the best of a grid, refined by Brent in its two cells. */
static double grid_min(ScalarFn f, void *ctx, const double *xs, const double *fs, int m,
                       double *x_at) {
    int k = 0;
    for (int i = 1; i < m; i++)
        if (fs[i] < fs[k]) k = i;
    double best = fs[k], xb = xs[k];
    double a = xs[k > 0 ? k - 1 : 0], b = xs[k < m - 1 ? k + 1 : m - 1];
    if (b > a) {
        double fv, xv = minimize1d(f, ctx, a, b, X_TOL, 60, &fv);
        if (fv < best) best = fv, xb = xv;
    }
    *x_at = xb;
    return best;
}

static void piece_extremes(ZDData *d, double a, double b, Extremes *e) {
    int m = 2 + (int)ceil((b - a) / GRID_DX);
    if (m > GRID_MAX) m = GRID_MAX;
    double xs[GRID_MAX], fa[GRID_MAX], fan[GRID_MAX], fd[GRID_MAX];
    for (int i = 0; i < m; i++) {
        xs[i] = (i == m - 1) ? b : a + (b - a) * (double)i / (double)(m - 1);
        fa[i] = abs_alpha(d, xs[i]);
        fan[i] = -fa[i];
        fd[i] = dyad_at(d, xs[i]);
    }
    double x_max;
    e->lo = a, e->hi = b;
    e->alpha_min = grid_min(f_alpha, d, xs, fa, m, &e->x_alpha_min);
    e->alpha_max = -grid_min(f_alpha_neg, d, xs, fan, m, &x_max);
    e->dyad_min = grid_min(f_dyad, d, xs, fd, m, &e->x_dyad_min);
}

static void merge(Extremes *into, const Extremes *e) {
    if (into->lo > into->hi) {
        *into = *e;
        return;
    }
    into->lo = fmin(into->lo, e->lo);
    into->hi = fmax(into->hi, e->hi);
    if (e->alpha_min < into->alpha_min) into->alpha_min = e->alpha_min, into->x_alpha_min = e->x_alpha_min;
    into->alpha_max = fmax(into->alpha_max, e->alpha_max);
    if (e->dyad_min < into->dyad_min) into->dyad_min = e->dyad_min, into->x_dyad_min = e->x_dyad_min;
}

/* Extend the exact margins to the swept interval [x_lo, x_hi]. */
static void update_extremes(ZDData *d) {
    Extremes piece;
    if (d->ext.lo > d->ext.hi) {
        piece_extremes(d, d->x_lo, d->x_hi, &piece);
        merge(&d->ext, &piece);
        return;
    }
    if (d->x_lo < d->ext.lo) {
        piece_extremes(d, d->x_lo, d->ext.lo, &piece);
        merge(&d->ext, &piece);
    }
    if (d->x_hi > d->ext.hi) {
        piece_extremes(d, d->ext.hi, d->x_hi, &piece);
        merge(&d->ext, &piece);
    }
}

/* Extend the swept interval to x; nonzero if x lies outside it. */
static int sweep(ZDData *d, double x) {
    int outside = x < d->x_lo || x > d->x_hi;
    if (x < d->x_lo) d->x_lo = x, d->lo_turn = 0;
    if (x > d->x_hi) d->x_hi = x, d->hi_turn = 0;
    return outside;
}

/* The design's conditioning over the orbit so far: MODEL_ERROR naming the cause. */
static int check_margins(Instance *inst, ZDData *d) {
    const double *v = inst_values(inst);
    update_extremes(d);
    const Extremes *e = &d->ext;
    if (e->dyad_min < v[VR_DYAD_MARGIN_MIN]) {
        const double chi[2] = {e->x_dyad_min, d->ry};
        int which = 0;
        lk_singular_margin(&d->p, chi, &which);
        const LinkageCondition *c = &LINKAGE.singular[which];
        if (e->dyad_min <= 0.0)
            return inst_fail_as(inst, CAT_DEAD_POINT, "the orbit leaves the domain N at x = %.9g (y = r_y = %.9g): the "
                             "end-effector is out of reach of %s", e->x_dyad_min, d->ry, c->part);
        return inst_fail_as(inst, CAT_DEAD_POINT, "%s near its dead point at x = %.9g: %s = %.4g < "
                         "dyad_margin_min = %g", c->part, e->x_dyad_min, c->measure, e->dyad_min,
                         v[VR_DYAD_MARGIN_MIN]);
    }
    double margin = e->alpha_max > 0.0 ? e->alpha_min / e->alpha_max : 0.0;
    if (margin < v[VR_ALPHA_MARGIN_MIN])
        return inst_fail_as(inst, CAT_ILL_CONDITIONED, "ill-conditioned design: |alpha| falls to %.3g %% of its largest "
                         "value on the orbit at x = %.9g (alpha_margin = %.4g < alpha_margin_min = "
                         "%g; g_y -> 0, the feedforward torque spikes)",
                         100.0 * margin, e->x_alpha_min, margin, v[VR_ALPHA_MARGIN_MIN]);
    return MODEL_OK;
}

/* ---------------------------------------------------------------- dynamics */

/* The zero dynamics at x, failing only where it cannot be evaluated (the margins end a run
 * before the border of N; the integrator may try stages just beyond it). */
static int zd_at(Instance *inst, const ZDData *d, double x, LinkageZD *zd) {
    LinkageStatus st = zd_terms(d, x, zd);
    if (LINKAGE_NO_POSE(st))
        return inst_fail(inst, "the orbit leaves the domain N at x = %.9g, y = r_y = %.9g: %s", x,
                         d->ry, lk_status_text(st));
    if (zd->alpha * d->alpha_sign <= 0.0)
        return inst_fail(inst, "alpha changes sign at x = %.9g (g_y = 0): the orbit leaves the "
                         "domain N", x);
    return MODEL_OK;
}

static double tau_of(const LinkageZD *zd, double xd) { return (zd->tau_a * xd * xd + zd->tau_b) / zd->alpha; }

static void reference(const Instance *inst, const ZDData *d, double t, double *r, double *rd) {
    const double *v = inst_values(inst);
    double phase = d->omega_r * (t - d->t0);
    *r = v[VR_X_C] + v[VR_AMPLITUDE] * cos(phase);
    *rd = -v[VR_AMPLITUDE] * d->omega_r * sin(phase);
}

static void reset_stage_samples(ZDData *d) {
    d->stage_tau_max = 0.0;
    d->stage_alpha_min = HUGE_VAL;
}

static int initialize(Instance *inst, double t0, double *y0) {
    const double *v = inst_values(inst);
    ZDData *d = inst_data(inst);
    LinkageZD zd;
    lk_params_from_values(v, &d->p);
    d->ry = v[VR_R_Y];
    d->t0 = t0;
    d->omega_r = 2.0 * LINKAGE_PI / v[VR_T_R];
    y0[0] = v[VR_X_C] + v[VR_AMPLITUDE];
    y0[1] = 0.0;
    y0[2] = 0.0;
    y0[3] = 0.0;
    LinkageStatus st = lk_zd(&d->p, y0[0], d->ry, &zd);
    if (st != LINKAGE_OK)
        return inst_fail(inst, "start (x, y) = (x_c + amplitude, r_y) = (%.9g, %.9g) is outside "
                         "the domain N: %s", y0[0], d->ry, lk_status_text(st));
    d->alpha_sign = zd.alpha > 0.0 ? 1.0 : -1.0;
    d->stage_alpha_max = fabs(zd.alpha);
    d->tau_peak = d->tau_last = d->tau_start = fabs(tau_of(&zd, 0.0));
    for (int i = 0; i < 4; i++) d->y0[i] = y0[i];
    for (int r = 0; r < CHECK_RUNGS; r++) d->check[r].started = 0;
    d->step_end = d->step_ts = NAN;
    d->x_lo = d->x_hi = y0[0];
    d->lo_turn = d->hi_turn = 1; /* the start is a turning point */
    d->ext.lo = 1.0, d->ext.hi = 0.0; /* empty */
    reset_stage_samples(d);
    st = lk_center(&d->p, v[VR_X_C], d->ry, &d->x0, &d->Omega);
    if (st != LINKAGE_OK)
        return inst_fail(inst, "equilibrium of the zero dynamics near x_c = %.9g: %s", v[VR_X_C],
                         lk_status_text(st));
    fit_table(d, y0[0]);
    return MODEL_OK;
}

/* About the steps the 8th-order pair takes at the start (the turning point) at the study's
 * tolerance; SUNDIALS' first-order estimate starts near 1e-13 s and needs ~15 steps to get
 * there. A first step too long is only rejected and shortened. */
static double first_step(Instance *inst) { return 4e-3 * inst_values(inst)[VR_T_R]; }

/* y' from the terms at x = y[0]; |tau| there. */
static double derivatives(const Instance *inst, const ZDData *d, const LinkageZD *zd, double t,
                          const double *y, double *ydot) {
    const double *v = inst_values(inst);
    double xd2 = y[1] * y[1];
    double tau = (zd->tau_a * xd2 + zd->tau_b) / zd->alpha;
    double r, rd;
    reference(inst, d, t, &r, &rd);
    double e1 = y[0] - r, e2 = y[1] - rd;
    ydot[0] = y[1];
    ydot[1] = -(zd->beta * xd2 + zd->gamma) / zd->alpha;
    ydot[2] = v[VR_Q_X] * e1 * e1 + v[VR_Q_V] * e2 * e2;
    ydot[3] = tau * tau;
    return fabs(tau);
}

static int rhs(Instance *inst, double t, const double *y, double *ydot) {
    ZDData *d = inst_data(inst);
    LinkageZD zd;
    if (zd_at(inst, d, y[0], &zd) != MODEL_OK) return MODEL_RECOVERABLE;
    /* comparisons, not fmax/fmin (library calls at -O2; the values are finite here) */
    const double at = derivatives(inst, d, &zd, t, y, ydot), aa = fabs(zd.alpha);
    if (at > d->stage_tau_max) d->stage_tau_max = at;
    if (aa < d->stage_alpha_min) d->stage_alpha_min = aa;
    if (aa > d->stage_alpha_max) d->stage_alpha_max = aa;
    return MODEL_OK;
}

/* One solution's last internal step: the FMU's own (stepper NULL: the instance's) or a
 * check's (its stepper). */
typedef struct {
    Instance *inst;
    const ZDData *d;
    Stepper *stepper;
} Traj;

static int traj_dense(const Traj *c, double t, double *y) {
    return c->stepper ? stepper_dky(c->stepper, t, 0, y) : inst_dense(c->inst, t, y);
}

static int traj_state_at(const Traj *c, double t, double *y) {
    return c->stepper ? stepper_state_at(c->stepper, t, y) : inst_state_at(c->inst, t, y);
}

/* |tau| at the state y of that solution; -1 where it cannot be evaluated. */
static double traj_abs_tau(const Traj *c, const double *y) {
    LinkageZD zd;
    if (LINKAGE_NO_POSE(zd_terms(c->d, y[0], &zd)) || zd.alpha == 0.0) return -1.0;
    return fabs(tau_of(&zd, y[1]));
}

/* -|tau| on the dense output of the last step (for Brent's method). */
static double neg_abs_tau(void *ctx, double t) {
    const Traj *c = ctx;
    double y[4];
    if (traj_dense(c, t, y) != 0) return 0.0;
    return -fmax(traj_abs_tau(c, y), 0.0);
}

/* a step this short (of T_r) after the first: the orbit runs into a singularity in finite time
 * (xdd ~ -beta xd^2 / alpha grows without bound), where the steps only shrink further */
#define STALL_STEP 1e-11

static double tau_of_state(const ZDData *d, const double *y) {
    LinkageZD zd;
    return LINKAGE_NO_POSE(zd_terms(d, y[0], &zd)) || zd.alpha == 0.0 ? NAN : tau_of(&zd, y[1]);
}

#define TAU_REFINE 0.99 /* refine a step whose stages came within 1 % of the running peak */
#define DENSE_REL_ERROR 1e-5 /* bound on the cubic dense output's relative error in |tau| */
#define ENDS_PROBE 1e-4 /* of the step: where the slope of |tau| at its ends is sampled */
#define T_TOL 1e-7      /* s: Brent's tolerance in t (|tau| is flat at an interior maximum: 1e-7 s
                         * off it changes |tau| by ~(1e-7 omega)^2 / 2, < 1e-8 for omega < 1e3
                         * rad/s; a maximum at a step's end is that end's value, exact) */

/* The interior maximum of |tau| over the internal step [t0, t1] of a solution (|tau| = tau0 at
 * t0, tau1 at t1), into *ts and *tau_ts; *ts = NAN if there is none above its ends or none that
 * may come near `peak` (the running peak up to where the piece that asks ends), or if the
 * step's stages did not come near it (stages_near: 0). */
static void interior_maximum(const Traj *c, double t0, double t1, double tau0, double tau1,
                             double peak, int stages_near, double *ts, double *tau_ts) {
    *ts = NAN;
    /* an interior maximum only where |tau| rises into the step from both ends (the dense output
     * has the ends' slopes exactly; on a step |tau| is smooth and has at most one turning
     * point of each kind), else the larger end is the step's maximum */
    const double dt = ENDS_PROBE * (t1 - t0);
    if (!(stages_near && -neg_abs_tau((void *)c, t0 + dt) > tau0 &&
          -neg_abs_tau((void *)c, t1 - dt) > tau1))
        return;
    double f, t_max = minimize1d(neg_abs_tau, (void *)c, t0, t1, T_TOL, 60, &f);
    /* an interior maximum above both ends that may be the peak: the cubic dense output
     * locates it, and its value comes from the state there as accurate as the steps
     * (|tau| is flat at a maximum, so the location's error hardly matters; the dense
     * output's error in the value would: up to ~1e-6 on long steps) */
    double ye[4];
    if (-f > fmax(tau0, tau1) && -f > (1.0 - DENSE_REL_ERROR) * peak &&
        traj_state_at(c, t_max, ye) == 0) {
        const double v = traj_abs_tau(c, ye);
        if (v >= 0.0) *ts = t_max, *tau_ts = v;
    }
}

/* A piece [t_prev, t] of the trajectory (never past the communication point): the swept x, the
 * margins' early verdict and the peak torque over it. A piece that starts an internal step
 * looks at the whole step once (its stage samples, its interior maximum of |tau|); each piece
 * takes from that only what lies inside it. */
static int on_step(Instance *inst, double t_prev, double t, const double *y) {
    ZDData *d = inst_data(inst);
    const double *v = inst_values(inst);
    double t0, t1;
    inst_step(inst, &t0, &t1);
    const int first_piece = !(t1 == d->step_end); /* then t_prev = t0 */
    if (first_piece && t1 - t0 < STALL_STEP * v[VR_T_R] && t1 > d->t0 + STALL_STEP * v[VR_T_R])
        return inst_fail_as(inst, CAT_ILL_CONDITIONED, "ill-conditioned design: the orbit runs "
                            "away at t = %.9g (x = %.9g, xdot = %.4g m/s, tau = %.4g N m): the "
                            "steps shrink to %.3g s, no integrator resolves it", t, y[0], y[1],
                            tau_of_state(d, y), t1 - t0);
    /* the dyad at new ground only (where the orbit comes back, the exact check at the end
     * covers it: the verdict is the same, only found later) */
    const int new_ground = sweep(d, y[0]);
    if ((new_ground && dyad_at(d, y[0]) < v[VR_DYAD_MARGIN_MIN]) ||
        (first_piece && d->stage_alpha_min < 0.5 * v[VR_ALPHA_MARGIN_MIN] * d->stage_alpha_max)) {
        /* well past a margin: stop now and say exactly where (the margins are exact) */
        if (check_margins(inst, d) != MODEL_OK) return MODEL_ERROR;
    }
    LinkageZD zd;
    if (zd_at(inst, d, y[0], &zd) != MODEL_OK) return MODEL_ERROR;
    const double tau_end = fabs(tau_of(&zd, y[1]));
    if (first_piece) {
        double tau1 = tau_end, y1[4];
        LinkageZD z1;
        if (t < t1) /* the step's end (the dense output is exact there) */
            tau1 = inst_dense(inst, t1, y1) == 0 && !LINKAGE_NO_POSE(zd_terms(d, y1[0], &z1)) &&
                   z1.alpha != 0.0 ? fabs(tau_of(&z1, y1[1])) : tau_end;
        d->step_end = t1;
        /* the peak with the piece's end: a step's own end when the piece is the whole step
         * (never one past the communication point) */
        const Traj traj = {inst, d, NULL};
        const double peak = fmax(d->tau_peak, tau_end);
        interior_maximum(&traj, t0, t1, d->tau_last, tau1, peak,
                         d->stage_tau_max >= TAU_REFINE * peak, &d->step_ts, &d->step_tau);
        reset_stage_samples(d);
    }
    d->tau_peak = fmax(d->tau_peak, tau_end);
    if (d->step_ts >= t_prev && d->step_ts <= t) d->tau_peak = fmax(d->tau_peak, d->step_tau);
    d->tau_last = tau_end;
    return MODEL_OK;
}

static int roots(Instance *inst, double t, const double *y, double *g) {
    (void)inst, (void)t;
    g[0] = y[1]; /* xd = 0: a turning point, an end of the swept interval */
    return MODEL_OK;
}

/* A turning point: an end of the swept interval. y, from the cubic dense output, is off by up
 * to ~1e-6 of the stroke on a long step: x comes from the state there as accurate as the steps.
 * Except where it repeats a turning point already taken so (within TURN_REPEAT of the stroke
 * of an end that is one): the zero dynamics conserve Shiriaev's integral, so the orbit turns
 * at the same x on each side, to within the integration's error. */
#define TURN_REPEAT 1e-4
static int on_root(Instance *inst, double t, const double *y, int i) {
    (void)i;
    ZDData *d = inst_data(inst);
    const double band = TURN_REPEAT * (d->x_hi - d->x_lo);
    if ((d->hi_turn && y[0] >= d->x_hi - band) || (d->lo_turn && y[0] <= d->x_lo + band))
        return MODEL_OK;
    double ye[4];
    const double x = inst_state_at(inst, t, ye) == 0 ? ye[0] : y[0];
    sweep(d, x);
    if (x >= d->x_hi) d->hi_turn = 1;
    if (x <= d->x_lo) d->lo_turn = 1;
    return MODEL_OK;
}

/* ---------------------------------------------------------------- the error estimate */

#define CHECK_BELOW 0.4      /* alpha_margin below which the costs are checked by solving again
                              * (above it every design of the box is within the bound below) */
#define BOX_ERROR_PER_TOL 2.5e3 /* the relative error of the costs per unit of tolerance at
                              * alpha_margin >= CHECK_BELOW: worst 4.7e-7 at 2e-10 over the box
                              * (tests/fmus/test_zd_box_accuracy.py), with room */
#define CHECK_TIGHTEN 10.0   /* each check's tolerance against the solution it checks */
#define CHECK_SAFETY 1.5     /* the difference to the check, times this, is the estimate: an
                              * error in proportion to the tolerance makes the difference
                              * 1 - 1 / CHECK_TIGHTEN of the error (measured: 0.89-0.93) */
#define CHECK_RTOL_MIN 1e-14 /* tighter, the rounding of the steps would dominate */
#define CHECK_MAX_STEPS 200000L
#define CHECK_MAX_RHS 2000000L

/* The costs at t of a solution whose state is y. */
static void costs_at(const Instance *inst, const LinkageZD *zd, double t, const double *y,
                     Costs *c) {
    const double *v = inst_values(inst);
    double r, rd;
    reference(inst, inst_data((Instance *)inst), t, &r, &rd);
    double e1 = y[0] - r, e2 = y[1] - rd;
    c->accuracy = y[2] + v[VR_S_X] * e1 * e1 + v[VR_S_V] * e2 * e2;
    c->energy = y[3];
    c->J1 = c->accuracy + v[VR_R] * y[3];
    c->x = y[0], c->xdot = y[1];
    c->tau = tau_of(zd, y[1]);
}

static const char *const COST_NAMES[4] = {"accuracy", "energy", "J1", "tau_peak"};

/* The largest relative difference of the four costs of a from those of b (which: its name). */
static double rel_difference(const Costs *a, const Costs *b, int *which) {
    const double pa[4] = {a->accuracy, a->energy, a->J1, a->tau_peak};
    const double pb[4] = {b->accuracy, b->energy, b->J1, b->tau_peak};
    double worst = 0.0;
    *which = 0;
    for (int i = 0; i < 4; i++) {
        const double e = fabs(pa[i] - pb[i]);
        double rel = e > 0.0 ? (pb[i] != 0.0 ? e / fabs(pb[i]) : HUGE_VAL) : 0.0;
        if (!(e == e)) rel = HUGE_VAL; /* NaN */
        if (rel > worst) worst = rel, *which = i;
    }
    return worst;
}

static int check_rhs(void *user, double t, const double *y, double *ydot) {
    Check *c = user;
    const ZDData *d = inst_data(c->inst);
    LinkageZD zd;
    if (LINKAGE_NO_POSE(zd_terms(d, y[0], &zd)) || zd.alpha * d->alpha_sign <= 0.0)
        return STEPPER_CB_RECOVERABLE; /* a stage past the border: a shorter step */
    derivatives(c->inst, d, &zd, t, y, ydot);
    return STEPPER_CB_OK;
}

/* A piece [t_prev, t] of a check's trajectory: its peak |tau|, as on_step's for the FMU's own
 * (a piece that starts an internal step looks at the whole step once). */
static int check_step(void *user, double t_prev, double t, const double *y) {
    Check *c = user;
    const Traj traj = {c->inst, inst_data(c->inst), c->stepper};
    const double tau_end = traj_abs_tau(&traj, y);
    if (tau_end < 0.0) return STEPPER_CB_FAIL;
    double t0, t1;
    stepper_step(c->stepper, &t0, &t1);
    if (!(t1 == c->step_end)) { /* the first piece of the step: t_prev = t0 */
        double tau1 = tau_end, y1[4];
        if (t < t1 && stepper_dky(c->stepper, t1, 0, y1) == 0) tau1 = fmax(traj_abs_tau(&traj, y1), 0.0);
        c->step_end = t1;
        interior_maximum(&traj, t0, t1, c->tau_last, tau1, fmax(c->tau_peak, tau_end), 1,
                         &c->step_ts, &c->step_tau);
    }
    c->tau_peak = fmax(c->tau_peak, tau_end);
    if (c->step_ts >= t_prev && c->step_ts <= t) c->tau_peak = fmax(c->tau_peak, c->step_tau);
    c->tau_last = tau_end;
    return STEPPER_CB_OK;
}

/* Check `rung` from the start to t (started where first needed, then kept in step): its
 * costs at t; nonzero if it failed (stepper_message says why). */
static int check_costs(Instance *inst, ZDData *d, int rung, double t, Costs *out) {
    Check *c = &d->check[rung];
    if (!c->stepper) {
        const StepperConfig config = {
            .method = STEP_ERK, .n = 4, .erk_table = STEPPER_ERK_PD87, .erk_safety = 0.8,
            .max_steps = CHECK_MAX_STEPS, .max_rhs = CHECK_MAX_RHS,
        };
        const StepperCallbacks callbacks = {.rhs = check_rhs, .on_step = check_step};
        c->stepper = stepper_new(&config, &callbacks, c);
        if (!c->stepper) return -1;
    }
    c->inst = inst;
    if (!c->started) {
        c->rtol = fmax(inst_tolerance(inst) / pow(CHECK_TIGHTEN, rung + 1), CHECK_RTOL_MIN);
        double atol[4];
        for (int i = 0; i < 4; i++) stepper_y(c->stepper)[i] = d->y0[i], atol[i] = c->rtol * SCALE[i];
        stepper_first_step(c->stepper, 0.0); /* SUNDIALS estimate: independent of the first_step guess */
        if (stepper_start(c->stepper, d->t0, c->rtol, atol) != 0) return -1;
        c->t = d->t0;
        c->tau_peak = c->tau_last = d->tau_start;
        c->step_end = c->step_ts = NAN;
        c->started = 1;
    }
    if (t > c->t) {
        double reached;
        /* stepping on to the stop time as the FMU's own integration does: the same steps
         * whatever the communication points */
        const double t_stop = fmax(t, inst_step_limit(inst));
        if (stepper_advance(c->stepper, t, t_stop, &reached, NULL) != STEPPER_REACHED) return -1;
        c->t = t;
    }
    const double *y = stepper_y(c->stepper);
    LinkageZD zd;
    if (LINKAGE_NO_POSE(zd_terms(d, y[0], &zd)) || zd.alpha == 0.0) return -1;
    costs_at(inst, &zd, t, y, out);
    out->tau_peak = fmax(c->tau_peak, fabs(out->tau));
    return 0;
}

/* The estimate of got's relative error at t (into *estimate); got becomes the costs of the
 * solution the estimate is about. MODEL_ERROR (illConditioned) where it exceeds accept_error
 * at a point that decides: from T_r on (the costs are those over [0, T_r]) or at the defined
 * stop time; before, the estimate is only reported (a partial integral may be less accurate
 * than the whole), so that one doStep and many decide alike. */
static int verify(Instance *inst, ZDData *d, double t, Costs *got, double *estimate) {
    const double *v = inst_values(inst);
    const double accept = v[VR_ACCEPT_ERROR];
    const double margin = d->ext.alpha_min / d->ext.alpha_max;
    /* the table's error, relative to the largest |f|, in tau ~ 1 / alpha and in tau^2: every
     * solution shares it (outside the table's interval the terms are exact) */
    const double table = d->table.n ? 2.0 * d->table.max_error / margin : 0.0;
    const double bound = BOX_ERROR_PER_TOL * inst_tolerance(inst) + table;
    *estimate = 0.0;
    if (t == d->t0) return MODEL_OK; /* nothing integrated yet */
    if (margin >= CHECK_BELOW && bound <= accept) {
        *estimate = bound;
        return MODEL_OK;
    }
    const int decides = t >= v[VR_T_R] * (1.0 - 1e-12) || t >= inst_step_limit(inst);
    Costs cur = *got;
    int which = 0;
    for (int r = 0; r < CHECK_RUNGS; r++) {
        Costs next;
        if (check_costs(inst, d, r, t, &next) != 0)
            return inst_fail_as(inst, CAT_ILL_CONDITIONED, "ill-conditioned design: the costs "
                                "cannot be verified (alpha_margin = %.4g): their check at rtol %g "
                                "failed: %s", margin, d->check[r].rtol,
                                stepper_message(d->check[r].stepper));
        *estimate = CHECK_SAFETY * rel_difference(&cur, &next, &which) + table;
        if (*estimate <= accept) {
            *got = cur;
            return MODEL_OK;
        }
        cur = next;
    }
    if (!decides) {
        *got = cur;
        return MODEL_OK;
    }
    return inst_fail_as(inst, CAT_ILL_CONDITIONED, "ill-conditioned design: the costs are not "
                        "resolved: estimated relative error %.3g (of %s) > accept_error = %g at t "
                        "= %.9g (alpha_margin = %.4g: |alpha| falls to %.3g %% of its largest value on "
                        "the orbit at x = %.9g; g_y -> 0, the feedforward torque spikes to %.4g "
                        "N m)", *estimate, COST_NAMES[which], accept, t, margin, 100.0 * margin, d->ext.x_alpha_min,
                        cur.tau_peak);
}

static int outputs(Instance *inst, double t, const double *y) {
    const double *v = inst_values(inst);
    ZDData *d = inst_data(inst);
    double *out = inst_out(inst);
    LinkageZD zd;
    /* the margins over the x the orbit has swept on [0, t]: the ends of the pieces (t among
     * them, and a tiny step's Euler state) and the turning points up to t */
    if (zd_at(inst, d, y[0], &zd) != MODEL_OK) return MODEL_ERROR;
    sweep(d, y[0]);
    if (check_margins(inst, d) != MODEL_OK) return MODEL_ERROR;
    Costs got;
    costs_at(inst, &zd, t, y, &got);
    got.tau_peak = fmax(d->tau_peak, fabs(got.tau));
    double estimate;
    if (verify(inst, d, t, &got, &estimate) != MODEL_OK) return MODEL_ERROR;
    double r, rd;
    reference(inst, d, t, &r, &rd);
    out[VR_X] = got.x;
    out[VR_XDOT] = got.xdot;
    out[VR_TAU] = got.tau;
    out[VR_R_X] = r;
    out[VR_R_XDOT] = rd;
    out[VR_ACCURACY] = got.accuracy;
    out[VR_ENERGY] = got.energy;
    out[VR_J1] = got.J1;
    out[VR_J2] = lk_structure_cost(out[VR_J1], v, v + VR_STRUCTURE_COST);
    out[VR_MASS] = lk_mass(&d->p);
    lk_structure_outputs(&d->p, out + VR_STRUCTURE_OUT);
    out[VR_OMEGA] = d->Omega;
    out[VR_X0] = d->x0;
    out[VR_TAU_PEAK] = got.tau_peak;
    out[VR_ALPHA_MARGIN] = d->ext.alpha_min / d->ext.alpha_max;
    out[VR_DYAD_MARGIN] = d->ext.dyad_min;
    out[VR_ESTIMATED_ERROR] = estimate;
    return MODEL_OK;
}

static void release(Instance *inst) {
    ZDData *d = inst_data(inst);
    for (int r = 0; r < CHECK_RUNGS; r++) {
        stepper_free(d->check[r].stepper);
        d->check[r].stepper = NULL;
    }
}

#ifndef ZD_METHOD /* the benchmark builds a CVODE variant: -DZD_METHOD=STEP_CVODE_ADAMS */
#define ZD_METHOD STEP_ERK
#endif

const ModelSpec MODEL = {
    .name = "ZeroDynamics",
    .token = "{9d4c7b36-2e58-4a0f-b1c3-6f8e2d5a7c02}",
    .description = "Zero dynamics of the " LINKAGE_NAME " under the virtual constraint y = r_y "
                   "(alpha xdd + beta xd^2 + gamma = 0), from (x_c + amplitude, 0), with the "
                   "feedforward torque and the costs J1, J2 of Tilli et al. integrated inside "
                   "(ARKODE, explicit 8th-order Runge-Kutta pair), with an estimate of their error. "
                   "Designs whose costs are not resolved to accept_error (alpha near zero on the "
                   "orbit), whose alpha changes sign, or with " LINKAGE_SINGULAR_CAUSE " on the "
                   "orbit are rejected.",
    .vars = VARS,
    .n_vars = N_VARS - VR_FIRST,
    .n_states = 4,
    .state_scale = SCALE,
    .method = ZD_METHOD,
    .max_order = 8,
#ifndef ZD_TABLE
#define ZD_TABLE STEPPER_ERK_PD87
#endif
    .erk_table = ZD_TABLE,
    /* an I controller: over the box ~120 step attempts per design, 5 % rejected, against
     * ~160 with ARKODE's default PID controller (safety 0.96 would reject 23 %) */
    .erk_safety = 0.8,
    .data_size = sizeof(ZDData),
    .default_stop = LINKAGE_TASK_T_R,
    .default_step = LINKAGE_TASK_T_R / 100,
    /* accuracy and energy to better than 1e-6 over the whole design box at this tolerance
     * (measured against the SciPy model: tests/fmus/test_zd_box_accuracy.py) */
    .default_tolerance = 2e-10,
    .initialize = initialize,
    .first_step = first_step,
    .retune = NULL,
    .rhs = rhs,
    .outputs = outputs,
    .n_roots = 1,
    .roots = roots,
    .on_root = on_root,
    .on_step = on_step,
    .release = release,
    .categories = CATEGORIES,
    .n_categories = (int)(sizeof CATEGORIES / sizeof CATEGORIES[0]),
};
