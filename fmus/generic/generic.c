/* The generic kernel on double, plus the parameters' helpers, the status texts, the domain
 * margins and the zero-dynamics centre: fmus/linkage/linkage.h from generated tables. */
#include "generic.h"

#include <math.h>

#define MREAL double
#define MPOSE GenPose
#define MSTATE LinkageState
#define MZD LinkageZD
#define GF(name) gen_##name
#define LF(name) lk_##name
#define M_SQRT sqrt
#define M_ATAN2 atan2
#define M_RE(v) (v)
#include "generic_kernel.h"

void gen_set_link(LinkageParams *p, int i, double length, double mass, double inertia,
                  double along, double across) {
    p->l[i] = length;
    p->inv_l[i] = 1.0 / length;
    p->m[i] = mass;
    p->J[i] = inertia;
    p->along[i] = along;
    p->across[i] = across;
}

void gen_add_point_mass(LinkageParams *p, int i, double mass, double along, double across) {
    double m = p->m[i] + mass;
    if (m <= 0.0) return;
    /* the new centre, and both parts' inertia about it */
    double na = (p->m[i] * p->along[i] + mass * along) / m;
    double nc = (p->m[i] * p->across[i] + mass * across) / m;
    double d0 = (p->along[i] - na) * (p->along[i] - na) + (p->across[i] - nc) * (p->across[i] - nc);
    double d1 = (along - na) * (along - na) + (across - nc) * (across - nc);
    p->J[i] += p->m[i] * d0 + mass * d1;
    p->m[i] = m;
    p->along[i] = na;
    p->across[i] = nc;
}

void gen_add_spring(LinkageParams *p, GenAngle angle, double k, double rest) {
    if (p->n_springs >= GEN_MAX_SPRINGS) return; /* the generator allows no more */
    int j = p->n_springs++;
    p->spring_angle[j] = angle;
    p->k[j] = k;
    p->rest[j] = rest;
    p->cos_rest[j] = cos(rest);
    p->sin_rest[j] = sin(rest);
}

const char *lk_status_text(LinkageStatus status) {
    int d = status & 0xff;
    switch (LINKAGE_CLASS(status)) {
    case LINKAGE_OK: return "ok";
    case LINKAGE_UNREACHABLE: if (d < GEN_MAX_DYADS && GEN_TEXTS.unreachable[d]) return GEN_TEXTS.unreachable[d]; break;
    case LINKAGE_DEAD_POINT: if (d < GEN_MAX_DYADS && GEN_TEXTS.dead_point[d]) return GEN_TEXTS.dead_point[d]; break;
    case LINKAGE_ALPHA_ZERO: return GEN_TEXTS.alpha_zero;
    case LINKAGE_NO_EQUILIBRIUM: return GEN_TEXTS.no_equilibrium;
    }
    return "unknown mechanism status";
}

double lk_mass(const LinkageParams *p) {
    double m = 0.0;
    for (int i = 0; i < 2 * p->n_dyads; i++) m += p->m[i];
    return m;
}

/* |sin| of a dyad's joint angle when its links span the distance rho, negative when rho is
 * out of reach (law of cosines: rho^2 = la^2 + lb^2 + 2 la lb cos q) */
static double dyad_sin(double rho2, double la, double lb) {
    double cq = (rho2 - la * la - lb * lb) / (2.0 * la * lb);
    double s2 = 1.0 - cq * cq;
    return s2 >= 0.0 ? sqrt(s2) : -sqrt(-s2);
}

static void dyad_sins(const LinkageParams *p, const double chi[2], double *sq) {
    for (int d = 0; d < p->n_dyads; d++) {
        double dx = chi[0] - p->pivot[d][0], dy = chi[1] - p->pivot[d][1];
        sq[d] = dyad_sin(dx * dx + dy * dy, p->l[2 * d], p->l[2 * d + 1]);
    }
}

/* closed form from the distances chi - pivot: no inverse kinematics; one margin per dyad
 * out of reach, then one per dead point */
void lk_margins(const LinkageParams *p, const double chi[2], double *g) {
    double sq[GEN_MAX_DYADS];
    dyad_sins(p, chi, sq);
    for (int d = 0; d < p->n_dyads; d++) {
        g[d] = sq[d];
        g[p->n_dyads + d] = fabs(sq[d]) - p->singular_min + (sq[d] < 0.0 ? 2.0 * sq[d] : 0.0);
    }
}

double lk_singular_margin(const LinkageParams *p, const double chi[2], int *which) {
    double sq[GEN_MAX_DYADS];
    dyad_sins(p, chi, sq);
    int w = 0;
    for (int d = 1; d < p->n_dyads; d++)
        if (sq[d] < sq[w]) w = d;
    if (which) *which = w;
    return sq[w];
}

LinkageStatus lk_margin_status(int index) {
    if (index < 0 || index >= LINKAGE.n_margins) return LINKAGE_OK;
    int nd = LINKAGE.n_margins / 2;
    return index < nd ? LINKAGE_UNREACHABLE + index : LINKAGE_DEAD_POINT + (index - nd);
}

/* gamma and d gamma / dx at x, the latter by complex step */
static LinkageStatus gamma_and_slope(const LinkageParams *p, double x, double ry, LinkageZD *zd,
                                     double *gamma, double *slope) {
    LinkageZDCS cs;
    LinkageStatus st = lkcs_zd(p, x + I * LINKAGE_CS_STEP, ry, &cs);
    if (st != LINKAGE_OK) return st;
    zd->alpha = creal(cs.alpha);
    zd->beta = creal(cs.beta);
    zd->gamma = creal(cs.gamma);
    *gamma = creal(cs.gamma);
    *slope = cimag(cs.gamma) / LINKAGE_CS_STEP;
    return LINKAGE_OK;
}

static int has_potential(const LinkageParams *p) {
    for (int j = 0; j < p->n_springs; j++)
        if (p->k[j] != 0.0) return 1;
    return p->gravity[0] != 0.0 || p->gravity[1] != 0.0;
}

LinkageStatus lk_center(const LinkageParams *p, double x_guess, double ry, double *x0,
                        double *Omega) {
    LinkageZD zd;
    double gamma, slope, x = x_guess;
    if (!has_potential(p)) {
        LinkageStatus st = lk_zd(p, x_guess, ry, &zd);
        *x0 = x_guess;
        *Omega = 0.0;
        return st;
    }
    for (int it = 0; it < 50; it++) {
        LinkageStatus st = gamma_and_slope(p, x, ry, &zd, &gamma, &slope);
        if (st != LINKAGE_OK) return st;
        if (slope == 0.0) break;
        double dx = gamma / slope;
        x -= dx;
        if (fabs(dx) < 1e-15) break;
    }
    LinkageStatus st = gamma_and_slope(p, x, ry, &zd, &gamma, &slope);
    if (st != LINKAGE_OK) return st;
    if (!(fabs(gamma) <= 1e-12 * fabs(slope) + 1e-14)) return LINKAGE_NO_EQUILIBRIUM;
    /* gamma(x0) = 0, so d/dx (gamma / alpha) = gamma' / alpha there */
    *x0 = x;
    *Omega = slope / zd.alpha;
    return LINKAGE_OK;
}
