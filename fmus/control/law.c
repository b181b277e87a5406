/* The control law and its prediction (law.h). */
#include "law.h"

#include <math.h>
#include <string.h>

#include "control.h"
#include "linalg3.h"
#include "projection.h"

/* the plant's minimal form at st, where y can be controlled */
static int plant_terms(Instance *inst, const LinkageParams *p, const double st[4], LinkageState *s) {
    LinkageStatus ls = lk_state(p, st, st + 2, s);
    if (LINKAGE_NO_POSE(ls))
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "(x, y) = (%.9g, %.9g) is outside the workspace: %s",
                            st[0], st[1], lk_status_text(ls));
    if (s->g[1] == 0.0)
        return inst_fail_as(inst, CAT_DOMAIN_LEFT, "g_y = 0 at (x, y) = (%.9g, %.9g): y cannot be "
                            "controlled", st[0], st[1]);
    return MODEL_OK;
}

int law_evaluate(Instance *inst, const Riccati *r, const double st[4], int *node, Law *o) {
    const Orbit *orbit = r->orbit;
    LinkageState dyn;
    if (plant_terms(inst, orbit->p, st, &dyn) != MODEL_OK) return MODEL_ERROR;
    double x = st[0], xd = st[2];
    o->e = st[1] - orbit->ry;
    o->ed = st[3];
    if (orbit_integral(orbit, x, xd, &o->Iv) != 0) {
        double lo, hi;
        orbit_range(orbit, &lo, &hi);
        return inst_fail_as(inst, CAT_CONTROLLER_RANGE, "x = %.9g is outside the controller's range [%.9g, %.9g] (the orbit's "
                         "x range widened by Delta_1 / 2, within the domain N)", x, lo, hi);
    }
    o->s = project(orbit, x, xd, node, &o->dist);
    riccati_at(r, o->s, o->P);
    const double z[3] = {o->Iv, o->e, o->ed};
    double Pz[3];
    for (int i = 0; i < 3; i++)
        Pz[i] = o->P[sym3(i, 0)] * z[0] + o->P[sym3(i, 1)] * z[1] + o->P[sym3(i, 2)] * z[2];
    /* 2 xd g~_v(x, e) / alpha(x) = 2 xd g_x / g_y at the measured (x, y) */
    double b1 = 2.0 * xd * dyn.g[0] / dyn.g[1];
    o->v = -(b1 * Pz[0] + Pz[2]) / r->Rc;
    o->tau0 = -dyn.f[1] / dyn.g[1];
    o->u = o->tau0 + o->v / dyn.g[1];
    o->f[0] = dyn.f[0], o->f[1] = dyn.f[1], o->g[0] = dyn.g[0], o->g[1] = dyn.g[1];
    return MODEL_OK;
}

/* the plant model with u held: chi_dd = f + g u */
static int plant_rate(Instance *inst, const LinkageParams *p, const double st[4], double u, double ds[4]) {
    LinkageState dyn;
    if (plant_terms(inst, p, st, &dyn) != MODEL_OK) return MODEL_ERROR;
    ds[0] = st[2];
    ds[1] = st[3];
    ds[2] = dyn.f[0] + dyn.g[0] * u;
    ds[3] = dyn.f[1] + dyn.g[1] * u;
    return MODEL_OK;
}

int law_predict(Instance *inst, const LinkageParams *p, const double st[4], const Law *now,
                double dt, double out[4]) {
    int n = (int)ceil(dt / 5e-4);
    const double u = now->u;
    double h = dt / n, s[4], k1[4], k2[4], k3[4], k4[4], tmp[4];
    memcpy(s, st, sizeof s);
    for (int it = 0; it < n; it++) {
        if (it == 0) { /* at st: the law's own plant terms, the values plant_rate computes */
            k1[0] = st[2], k1[1] = st[3];
            k1[2] = now->f[0] + now->g[0] * u;
            k1[3] = now->f[1] + now->g[1] * u;
        } else if (plant_rate(inst, p, s, u, k1) != MODEL_OK) {
            return MODEL_ERROR;
        }
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + 0.5 * h * k1[i];
        if (plant_rate(inst, p, tmp, u, k2) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + 0.5 * h * k2[i];
        if (plant_rate(inst, p, tmp, u, k3) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) tmp[i] = s[i] + h * k3[i];
        if (plant_rate(inst, p, tmp, u, k4) != MODEL_OK) return MODEL_ERROR;
        for (int i = 0; i < 4; i++) s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    memcpy(out, s, sizeof s);
    return MODEL_OK;
}
