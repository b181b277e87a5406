/* The toy kernel of linkage_vars.h: every function of fmus/linkage/linkage.h. */
#include <math.h>

#include "linkage_vars.h"

enum { TOY_OUT = LINKAGE_UNREACHABLE, TOY_RIM = LINKAGE_DEAD_POINT };

static const LinkageCondition RIM[1] = {{"the workspace rim", "1 - |chi|^2 / R^2"}};

const LinkageInfo LINKAGE = {
    .name = "toy point mass",
    .n_joints = 1,
    .n_margins = 1,
    .n_singular = 1,
    .singular = RIM,
    .singular_min = TOY_SIN_MIN,
};

void lk_params_from_values(const double *v, LinkageParams *p) {
    *p = (LinkageParams){v[VR_TOY_M], v[VR_TOY_KX], v[VR_TOY_KY], v[VR_TOY_XR], v[VR_TOY_YR],
                         v[VR_TOY_B], v[VR_TOY_R]};
}

double lk_mass(const LinkageParams *p) { return p->m; }

double lk_structure_cost(double j1, const double *v, const double *cost) {
    double dm = v[VR_TOY_M] - 1.0;
    return j1 + cost[0] * dm * dm;
}

void lk_structure_outputs(const LinkageParams *p, double *out) { out[0] = p->ky / p->kx; }

static double rim(const LinkageParams *p, double x, double y) { return 1.0 - (x * x + y * y) / (p->R * p->R); }

static LinkageStatus status_at(double margin) {
    return margin <= 0.0 ? TOY_OUT : margin < TOY_SIN_MIN ? TOY_RIM : LINKAGE_OK;
}

LinkageStatus lk_state(const LinkageParams *p, const double chi[2], const double chid[2], LinkageState *s) {
    LinkageStatus st = status_at(rim(p, chi[0], chi[1]));
    if (LINKAGE_NO_POSE(st)) return st;
    *s = (LinkageState){0};
    s->q[0] = atan2(chi[1], chi[0]);
    s->M[0][0] = s->M[1][1] = p->m;
    s->G[0] = p->kx * (chi[0] - p->xr);
    s->G[1] = p->ky * (chi[1] - p->yr);
    s->B[0] = p->b;
    s->B[1] = 1.0;
    for (int a = 0; a < 2; a++) {
        s->f[a] = -s->G[a] / p->m;
        s->g[a] = s->B[a] / p->m;
    }
    s->kinetic = 0.5 * p->m * (chid[0] * chid[0] + chid[1] * chid[1]);
    s->potential = 0.5 * (s->G[0] * (chi[0] - p->xr) + s->G[1] * (chi[1] - p->yr));
    return st;
}

LinkageStatus lkcs_state(const LinkageParams *p, const double complex chi[2],
                         const double complex chid[2], LinkageStateCS *s) {
    LinkageStatus st = status_at(rim(p, creal(chi[0]), creal(chi[1])));
    if (LINKAGE_NO_POSE(st)) return st;
    *s = (LinkageStateCS){0};
    s->q[0] = atan2(creal(chi[1]), creal(chi[0])); /* the real part is enough here */
    s->M[0][0] = s->M[1][1] = p->m;
    s->G[0] = p->kx * (chi[0] - p->xr);
    s->G[1] = p->ky * (chi[1] - p->yr);
    s->B[0] = p->b;
    s->B[1] = 1.0;
    for (int a = 0; a < 2; a++) {
        s->f[a] = -s->G[a] / p->m;
        s->g[a] = s->B[a] / p->m;
    }
    s->kinetic = 0.5 * p->m * (chid[0] * chid[0] + chid[1] * chid[1]);
    s->potential = 0.5 * (s->G[0] * (chi[0] - p->xr) + s->G[1] * (chi[1] - p->yr));
    return st;
}

/* B_perp = (1, -b): alpha = m, beta = 0, gamma = k_x (x - x_r) - b k_y (r_y - y_r) */
LinkageStatus lk_zd(const LinkageParams *p, double x, double ry, LinkageZD *zd) {
    LinkageStatus st = status_at(rim(p, x, ry));
    if (LINKAGE_NO_POSE(st)) return st;
    zd->alpha = p->m;
    zd->beta = 0.0;
    zd->gamma = p->kx * (x - p->xr) - p->b * p->ky * (ry - p->yr);
    zd->tau_a = 0.0;
    zd->tau_b = p->m * p->ky * (ry - p->yr);
    return st;
}

LinkageStatus lkcs_zd(const LinkageParams *p, double complex x, double ry, LinkageZDCS *zd) {
    LinkageStatus st = status_at(rim(p, creal(x), ry));
    if (LINKAGE_NO_POSE(st)) return st;
    zd->alpha = p->m;
    zd->beta = 0.0;
    zd->gamma = p->kx * (x - p->xr) - p->b * p->ky * (ry - p->yr);
    zd->tau_a = 0.0;
    zd->tau_b = p->m * p->ky * (ry - p->yr);
    return st;
}

LinkageStatus lk_center(const LinkageParams *p, double x_guess, double ry, double *x0, double *Omega) {
    if (p->kx == 0.0) {
        *x0 = x_guess;
        *Omega = 0.0;
        return status_at(rim(p, x_guess, ry));
    }
    *x0 = p->xr + p->b * p->ky * (ry - p->yr) / p->kx;
    *Omega = p->kx / p->m;
    return status_at(rim(p, *x0, ry));
}

void lk_margins(const LinkageParams *p, const double chi[2], double *g) { g[0] = rim(p, chi[0], chi[1]); }

LinkageStatus lk_margin_status(int i) { return i == 0 ? TOY_OUT : LINKAGE_OK; }

double lk_singular_margin(const LinkageParams *p, const double chi[2], int *which) {
    if (which) *which = 0;
    return rim(p, chi[0], chi[1]);
}

const char *lk_status_text(LinkageStatus status) {
    switch (status) {
    case LINKAGE_OK: return "ok";
    case TOY_OUT: return "the point is outside the workspace disc";
    case TOY_RIM: return "the point is at the rim of the workspace disc";
    }
    return "unknown toy status";
}
