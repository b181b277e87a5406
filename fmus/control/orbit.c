/* The target orbit and its tables (orbit.h). */
#include "orbit.h"

#include <math.h>
#include <stdio.h>

#include "control.h"

#define N_ROOTS_MAX (3 + LINKAGE_MAX_MARGINS)

/* ------------------------------------------------------------------ the problems */

/* the zero dynamics at x cannot be evaluated, or alpha has changed sign */
static int zd_fails(const Orbit *o, double x, LinkageZD *zd) {
    LinkageStatus st = lk_zd(o->p, x, o->ry, zd);
    return LINKAGE_NO_POSE(st) || zd->alpha * o->alpha_sign <= 0.0;
}

/* (x, xd)' on the orbit */
static int orbit_rhs(void *user, double t, const double *y, double *dy) {
    (void)t;
    const Orbit *o = user;
    LinkageZD zd;
    if (zd_fails(o, y[0], &zd)) return STEPPER_CB_RECOVERABLE;
    dy[0] = y[1];
    dy[1] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
    return STEPPER_CB_OK;
}

/* orbit roots: xd, xdd, alpha margin, the domain margins of N */
static int orbit_roots(void *user, double t, const double *y, double *g) {
    (void)t;
    const Orbit *o = user;
    LinkageZD zd;
    const double chi[2] = {y[0], o->ry};
    LinkageStatus st = lk_zd(o->p, y[0], o->ry, &zd);
    lk_margins(o->p, chi, g + 3);
    if (LINKAGE_NO_POSE(st)) {
        g[0] = y[1];
        g[1] = 1.0;
        g[2] = lk_singular_margin(o->p, chi, NULL);
        return STEPPER_CB_OK;
    }
    g[0] = y[1];
    g[1] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
    g[2] = o->alpha_sign * zd.alpha / o->alpha_start - ORBIT_ALPHA_MARGIN;
    for (int i = 0; i < 3 + LINKAGE.n_margins; i++)
        if (!isfinite(g[i])) return STEPPER_CB_FAIL; /* CVODE's root search cannot end on a NaN */
    return STEPPER_CB_OK;
}

/* (L, In)' in x: the independent variable is x */
static int integral_rhs(void *user, double x, const double *y, double *dy) {
    const Orbit *o = user;
    LinkageZD zd;
    if (zd_fails(o, x, &zd)) return STEPPER_CB_RECOVERABLE;
    dy[0] = zd.beta / zd.alpha;
    dy[1] = exp(2.0 * y[0]) * zd.gamma / zd.alpha;
    return STEPPER_CB_OK;
}

static Stepper *new_stepper(Orbit *o, int n_roots, int (*rhs)(void *, double, const double *, double *),
                            int (*roots)(void *, double, const double *, double *)) {
    const StepperConfig config = {
        .method = STEP_CVODE_ADAMS_FP,
        .n = 2,
        .n_vector = CONTROL_N_VECTOR,
        .n_roots = n_roots,
        .max_steps = CONTROL_MAX_STEPS,
        .native_loop = 1,
    };
    const StepperCallbacks callbacks = {.rhs = rhs, .roots = roots};
    return stepper_new(&config, &callbacks, o);
}

int orbit_create(Orbit *o) {
    if (!o->period) o->period = new_stepper(o, 3 + LINKAGE.n_margins, orbit_rhs, orbit_roots);
    if (!o->table) o->table = new_stepper(o, 0, orbit_rhs, NULL);
    if (!o->integral) o->integral = new_stepper(o, 0, integral_rhs, NULL);
    return o->period && o->table && o->integral ? 0 : -1;
}

void orbit_free(Orbit *o) {
    stepper_free(o->period);
    stepper_free(o->table);
    stepper_free(o->integral);
    o->period = o->table = o->integral = NULL;
}

/* (Re)start stepper s at t0 from y0 (2 states) with a work limit of rhs evaluations. */
static int start(Stepper *s, double t0, const double y0[2], double rtol, const double atol[2],
                 long rhs) {
    double *y = stepper_y(s);
    y[0] = y0[0];
    y[1] = y0[1];
    int flag = stepper_start(s, t0, rtol, atol);
    stepper_limit(s, rhs);
    return flag;
}

/* why an integration of a stage failed: its work limit, or the integrator's own message */
static const char *why(const Stepper *s, char *buf, size_t size, long limit) {
    if (stepper_work_limit(s) == STEPPER_LIMIT_RHS)
        snprintf(buf, size, "the work limit of %ld right-hand-side evaluations was reached", limit);
    else
        snprintf(buf, size, "%.150s", stepper_message(s));
    return buf;
}

static int category(const Stepper *s) {
    return stepper_work_limit(s) == STEPPER_LIMIT_RHS ? CAT_WORK_LIMIT : CAT_SOLVER_FAILURE;
}

/* ------------------------------------------------------------------ building */

/* 1 + 2: the orbit, its period and ranges, the table */
static int build(Instance *inst, Orbit *o, const char *springs) {
    const double y0[2] = {o->xs, 0.0}, atol[2] = {1e-15, 1e-14};
    double period_guess = 2.0 * LINKAGE_PI / sqrt(o->Omega);
    double t_max = 20.0 * period_guess, t = 0.0;
    char buf[200];
    int flag = start(o->period, 0.0, y0, 1e-12, atol, ORBIT_RHS);
    if (flag != 0)
        return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start the orbit (flag %d) %s", flag,
                            stepper_message(o->period));
    int n_xd_roots = 0;
    double vmax = -HUGE_VAL, vmin = HUGE_VAL;
    const double *y = stepper_y(o->period);
    while (n_xd_roots < 2) {
        int found[N_ROOTS_MAX] = {0};
        StepperResult r = stepper_advance(o->period, t_max, t_max, &t, found);
        if (r == STEPPER_ROOT) {
            for (int i = 2; i < 3 + LINKAGE.n_margins; i++) {
                if (!found[i]) continue;
                if (i == 2)
                    return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the zero-dynamics orbit from x_start = "
                                        "%.9g (r_y = %.9g) reaches alpha = 0 (g_y = 0) at x = %.9g, "
                                        "t = %.6g: it leaves the domain N", o->xs, o->ry, y[0], t);
                return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the zero-dynamics orbit from x_start = %.9g "
                                    "(r_y = %.9g) leaves the domain N at x = %.9g, t = %.6g: %s", o->xs,
                                    o->ry, y[0], t, lk_status_text(lk_margin_status(i - 3)));
            }
            if (found[1]) {
                vmax = fmax(vmax, y[1]);
                vmin = fmin(vmin, y[1]);
            }
            if (found[0]) {
                n_xd_roots++;
                if (n_xd_roots == 1) {
                    o->t_turn = t;
                    o->x_turn = y[0];
                } else {
                    o->T = t;
                }
            }
        } else if (r == STEPPER_REACHED) {
            return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.9g does "
                                "not return to xdot = 0 within %.3g s (20 linearized periods, Omega = "
                                "%.6g): no closed orbit", o->xs, t_max, o->Omega);
        } else if (stepper_work_limit(o->period) == STEPPER_LIMIT_RHS) {
            return inst_fail_as(inst, CAT_WORK_LIMIT, "the zero-dynamics orbit from x_start = %.9g did "
                                "not return to xdot = 0 within the work limit of %ld right-hand-side "
                                "evaluations (reached t = %.6g of at most %.3g s): the orbit is too slow "
                                "or too fast to resolve (Omega = %.6g at x0 = %.9g; %s)",
                                o->xs, ORBIT_RHS, t, t_max, o->Omega, o->x0, springs);
        } else {
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "the zero-dynamics orbit from x_start = %.9g "
                                "could not be integrated (CVODE flag %d at t = %.6g, x = %.9g): it "
                                "leaves the domain N? %s", o->xs, stepper_flag(o->period), t, y[0],
                                stepper_message(o->period));
        }
    }
    if (!(vmax > 0 && vmin < 0))
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.9g has no "
                            "velocity extremes", o->xs);
    double closure = fabs(y[0] - o->xs);
    o->Delta1 = fabs(o->x_turn - o->xs);
    o->Delta2 = vmax - vmin;
    if (o->Delta1 < 1e-9)
        return inst_fail_as(inst, CAT_NO_ORBIT, "x_start = %.9g is the centre of the zero dynamics: "
                            "no orbit", o->xs);
    if (closure > 1e-6 * o->Delta1)
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero-dynamics orbit from x_start = %.12g does not "
                            "close: it returns to xdot = 0 at x = %.12g", o->xs, y[0]);
    /* the table: a second pass, output at t_k = k T / N */
    o->h = o->T / ORBIT_N;
    flag = start(o->table, 0.0, y0, 1e-12, atol, ORBIT_RHS);
    if (flag != 0)
        return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not restart the orbit (flag %d)", flag);
    y = stepper_y(o->table);
    LinkageZD zd;
    for (int k = 0; k <= ORBIT_N; k++) {
        if (k > 0) {
            double tk = k == ORBIT_N ? o->T : k * o->h;
            if (stepper_advance(o->table, tk, o->T, &t, NULL) != STEPPER_REACHED)
                return inst_fail_as(inst, category(o->table), "orbit table from x_start = %.9g: CVODE flag "
                                    "%d at t = %.6g of T_q = %.6g: %s", o->xs, stepper_flag(o->table),
                                    t, o->T, why(o->table, buf, sizeof buf, ORBIT_RHS));
        }
        o->ox[k] = y[0];
        o->ov[k] = y[1];
        lk_zd(o->p, y[0], o->ry, &zd);
        o->oa[k] = -(zd.beta * y[1] * y[1] + zd.gamma) / zd.alpha;
    }
    for (int j = 0; j < ORBIT_NB; j++) {
        const int k0 = j * ORBIT_BLOCK;
        o->bx_lo[j] = o->bx_hi[j] = o->ox[k0];
        o->bv_lo[j] = o->bv_hi[j] = o->ov[k0];
        for (int k = k0 + 1; k < k0 + ORBIT_BLOCK; k++) {
            o->bx_lo[j] = fmin(o->bx_lo[j], o->ox[k]), o->bx_hi[j] = fmax(o->bx_hi[j], o->ox[k]);
            o->bv_lo[j] = fmin(o->bv_lo[j], o->ov[k]), o->bv_hi[j] = fmax(o->bv_hi[j], o->ov[k]);
        }
    }
    for (int g = 0; g < ORBIT_NG; g++) {
        const int j0 = g * ORBIT_GROUP;
        o->gx_lo[g] = o->bx_lo[j0], o->gx_hi[g] = o->bx_hi[j0];
        o->gv_lo[g] = o->bv_lo[j0], o->gv_hi[g] = o->bv_hi[j0];
        for (int j = j0 + 1; j < j0 + ORBIT_GROUP; j++) {
            o->gx_lo[g] = fmin(o->gx_lo[g], o->bx_lo[j]), o->gx_hi[g] = fmax(o->gx_hi[g], o->bx_hi[j]);
            o->gv_lo[g] = fmin(o->gv_lo[g], o->bv_lo[j]), o->gv_hi[g] = fmax(o->gv_hi[g], o->bv_hi[j]);
        }
    }
    return MODEL_OK;
}

int orbit_build(Instance *inst, Orbit *o, const LinkageParams *p, double ry, double xs,
                const char *springs) {
    o->p = p;
    o->ry = ry;
    o->xs = xs;
    LinkageZD zd;
    LinkageStatus st = lk_zd(p, xs, ry, &zd);
    if (st != LINKAGE_OK)
        return inst_fail(inst, "the orbit start (x_start, r_y) = (%.9g, %.9g) is outside the domain N: %s",
                         xs, ry, lk_status_text(st));
    o->alpha_sign = zd.alpha > 0 ? 1.0 : -1.0;
    o->alpha_start = fabs(zd.alpha);
    st = lk_center(p, xs, ry, &o->x0, &o->Omega);
    if (st != LINKAGE_OK)
        return inst_fail_as(inst, CAT_NO_ORBIT, "no equilibrium of the zero dynamics found from x_start = %.9g: %s",
                            xs, lk_status_text(st));
    if (!(o->Omega > 0))
        return inst_fail_as(inst, CAT_NO_ORBIT, "the zero dynamics has no centre: Omega = %.6g <= 0 at "
                            "x0 = %.9g (%s); there is no periodic orbit to stabilize", o->Omega, o->x0,
                            springs);
    if (fabs(xs - o->x0) <= 1e-9 * fmax(1e-3, fabs(o->x0)))
        return inst_fail_as(inst, CAT_NO_ORBIT, "x_start = %.9g is the centre x0 of the zero dynamics: "
                            "there is no orbit", xs);
    return build(inst, o, springs);
}

/* 3: L(x), In(x) on the x grid, as far as the domain N allows (at least the orbit) */
int orbit_build_integral(Instance *inst, Orbit *o) {
    o->hx = 2.0 * o->Delta1 / ORBIT_NX;
    double dir = o->x_turn > o->xs ? 1.0 : -1.0;
    int k0 = ORBIT_NX / 4; /* x_start; x_turn is at 3 N/4 */
    o->hx *= dir;
    o->xg0 = o->xs - k0 * o->hx;
    /* the valid nodes around the orbit */
    int ok[ORBIT_NX + 1];
    for (int k = 0; k <= ORBIT_NX; k++) {
        double x = o->xg0 + k * o->hx, g[LINKAGE_MAX_MARGINS];
        const double chi[2] = {x, o->ry};
        LinkageZD zd;
        LinkageStatus st = lk_zd(o->p, x, o->ry, &zd);
        lk_margins(o->p, chi, g);
        ok[k] = st == LINKAGE_OK && o->alpha_sign * zd.alpha / o->alpha_start > ORBIT_ALPHA_MARGIN;
        for (int i = 0; i < LINKAGE.n_margins; i++) ok[k] = ok[k] && g[i] > 0;
    }
    o->k_lo = k0;
    while (o->k_lo > 0 && ok[o->k_lo - 1]) o->k_lo--;
    o->k_hi = k0;
    while (o->k_hi < ORBIT_NX && ok[o->k_hi + 1]) o->k_hi++;
    if (o->k_hi < 3 * ORBIT_NX / 4 || !ok[k0])
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "the domain N does not contain the x range "
                            "[%.9g, %.9g] of the orbit from x_start = %.9g (r_y = %.9g)",
                            fmin(o->xs, o->x_turn), fmax(o->xs, o->x_turn), o->xs, o->ry);
    char buf[200];
    /* integrate in x from x_start both ways */
    const double y0[2] = {0.0, 0.0}, atol[2] = {1e-14, 1e-14};
    LinkageZD zd;
    for (int side = 0; side < 2; side++) {
        int step = side == 0 ? 1 : -1, kend = side == 0 ? o->k_hi : o->k_lo;
        int flag = start(o->integral, o->xs, y0, 1e-12, atol, INTEGRAL_RHS);
        if (flag != 0)
            return inst_fail_as(inst, CAT_SOLVER_FAILURE, "CVODE could not start the I table (flag %d)", flag);
        double x_end = o->xg0 + kend * o->hx;
        const double *y = stepper_y(o->integral);
        for (int k = k0; step * (kend - k) >= 0; k += step) {
            double xk = o->xg0 + k * o->hx, xr;
            if (k != k0 && stepper_advance(o->integral, xk, x_end, &xr, NULL) != STEPPER_REACHED)
                return inst_fail_as(inst, category(o->integral), "table of Shiriaev's I: CVODE flag %d at "
                                    "x = %.9g: %s", stepper_flag(o->integral), xr,
                                    why(o->integral, buf, sizeof buf, INTEGRAL_RHS));
            lk_zd(o->p, xk, o->ry, &zd);
            o->L[k] = y[0];
            o->In[k] = y[1];
            o->dL[k] = zd.beta / zd.alpha;
            o->dIn[k] = exp(2.0 * y[0]) * zd.gamma / zd.alpha;
        }
    }
    return MODEL_OK;
}

/* ------------------------------------------------------------------ evaluation */

void orbit_locate(const Orbit *o, double t, int *k, double *s) {
    double tw = fmod(t, o->T);
    if (tw < 0) tw += o->T;
    double r = tw / o->h;
    int i = (int)floor(r);
    if (i >= ORBIT_N) i = ORBIT_N - 1;
    if (i < 0) i = 0;
    *k = i;
    *s = r - i;
}

void orbit_at(const Orbit *o, double t, double *x, double *v) {
    int k;
    double s;
    orbit_locate(o, t, &k, &s);
    *x = orbit_hermite(s, o->h, o->ox[k], o->ov[k], o->ox[k + 1], o->ov[k + 1]);
    *v = orbit_hermite(s, o->h, o->ov[k], o->oa[k], o->ov[k + 1], o->oa[k + 1]);
}

int orbit_integral(const Orbit *o, double x, double xd, double *Iv) {
    double r = (x - o->xg0) / o->hx;
    if (!(r >= o->k_lo && r <= o->k_hi)) return -1;
    int k = (int)floor(r);
    if (k >= o->k_hi) k = o->k_hi - 1;
    double s = r - k;
    double L = orbit_hermite(s, o->hx, o->L[k], o->dL[k], o->L[k + 1], o->dL[k + 1]);
    double In = orbit_hermite(s, o->hx, o->In[k], o->dIn[k], o->In[k + 1], o->dIn[k + 1]);
    /* xd_s = 0 at the orbit start */
    *Iv = xd * xd + 2.0 * exp(-2.0 * L) * In;
    return 0;
}

void orbit_range(const Orbit *o, double *lo, double *hi) {
    *lo = fmin(o->xg0 + o->k_lo * o->hx, o->xg0 + o->k_hi * o->hx);
    *hi = fmax(o->xg0 + o->k_lo * o->hx, o->xg0 + o->k_hi * o->hx);
}
