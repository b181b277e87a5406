/* The mechanism on double, plus parameters, status texts, the domain margins and the
 * zero-dynamics centre: the five-bar's implementation of fmus/linkage/linkage.h. */
#include "mechanism.h"

#include <math.h>

#define MREAL double
#define MPOSE MechPose
#define MDYN MechDynamics
#define MSTATE LinkageState
#define MZD LinkageZD
#define MF(name) mech_##name
#define LF(name) lk_##name
#define M_SQRT sqrt
#define M_ATAN2 atan2
#define M_RE(v) (v)
#include "mechanism_kernel.h"

static const LinkageCondition SINGULAR[2] = {
    {"dyad A-C-D", "|sin q2|"},
    {"dyad B-E-D", "|sin q4|"},
};

const LinkageInfo LINKAGE = {
    .name = "five-bar linkage A-C-D-E-B",
    .n_joints = MECH_N_JOINTS,
    .n_margins = MECH_N_MARGINS,
    .n_singular = 2,
    .singular = SINGULAR,
    .singular_min = MECH_SIN_MIN,
};

const char *lk_status_text(LinkageStatus status) {
    switch (status) {
    case MECH_OK: return "ok";
    case MECH_IK_DYAD1: return "end-effector out of reach of links 1-2 (inverse kinematics of dyad A-C-D failed)";
    case MECH_IK_DYAD2: return "end-effector out of reach of links 3-4 (inverse kinematics of dyad B-E-D failed)";
    case MECH_SINGULAR_Q2: return "dyad A-C-D near singular: |sin q2| < 0.02";
    case MECH_SINGULAR_Q4: return "dyad B-E-D near singular: |sin q4| < 0.02";
    case MECH_ALPHA_ZERO: return "alpha = 0 (g_y = 0): the input cannot act on y";
    case MECH_NO_EQUILIBRIUM: return "no equilibrium gamma(x0) = 0 of the zero dynamics near the stroke centre";
    }
    return "unknown mechanism status";
}

void mech_params_default(MechParams *p) {
    *p = (MechParams){
        .A = {-0.19, 0.15},
        .B = {0.0, 0.0},
        .l = {0.080, 0.235, 0.052, 0.135},
        .m_ref = {0.071, 0.195, 0.049, 0.115},
        .Jc_ref = {0.188e-3, 1.041e-3, 0.035e-3, 0.767e-3},
        .delta_ref = 0.02,
        .k_b = 0.0,
        .k_t = 0.0,
        .delta_b = 0.02,
        .delta_t = 0.02,
        /* springs unloaded at the stroke centre chi = (-0.0125, 0.175) */
        .theta4_rest = -1.7122506063179996,
        .q4_rest = -0.7929773792348672,
    };
    mech_params_update(p);
}

void mech_params_update(MechParams *p) {
    p->cos_theta4_rest = cos(p->theta4_rest);
    p->sin_theta4_rest = sin(p->theta4_rest);
    p->cos_q4_rest = cos(p->q4_rest);
    p->sin_q4_rest = sin(p->q4_rest);
    for (int i = 0; i < 4; i++) p->inv_l[i] = 1.0 / p->l[i];
    /* masses and inertias of links 3 (top) and 4 (bottom) scale with their depth */
    const double scale[4] = {1.0, 1.0, p->delta_t / p->delta_ref, p->delta_b / p->delta_ref};
    for (int i = 0; i < 4; i++) {
        p->m[i] = p->m_ref[i] * scale[i];
        p->Jc[i] = p->Jc_ref[i] * scale[i];
    }
    /* c_jk = sum_i m_i a_ij a_ik + delta_jk J_j, a_ij = l_j (j < i), l_i / 2 (j = i) */
    for (int j = 0; j < 4; j++) {
        for (int k = 0; k < 4; k++) {
            double acc = (j == k) ? p->Jc[j] : 0.0;
            for (int i = 0; i < 4; i++) {
                double aij = (j < i) ? p->l[j] : (j == i ? 0.5 * p->l[i] : 0.0);
                double aik = (k < i) ? p->l[k] : (k == i ? 0.5 * p->l[i] : 0.0);
                acc += p->m[i] * aij * aik;
            }
            p->c[j][k] = acc;
        }
    }
}

/* |sin| of the relative angle between two links of a dyad spanning the distance rho,
 * signed so that it is negative when rho is out of reach (law of cosines:
 * rho^2 = la^2 + lb^2 + 2 la lb cos q). */
static double dyad_sin(double rho2, double la, double lb) {
    double cq = (rho2 - la * la - lb * lb) / (2.0 * la * lb);
    double s2 = 1.0 - cq * cq;
    return s2 >= 0.0 ? sqrt(s2) : -sqrt(-s2);
}

static double dist2(const double P[2], const double Q[2]) {
    double dx = Q[0] - P[0], dy = Q[1] - P[1];
    return dx * dx + dy * dy;
}

void lk_margins(const MechParams *p, const double chi[2], double *g) {
    /* closed form from the two distances |D - A| and |B - D|: no inverse kinematics */
    double rho1 = dist2(p->A, chi), rho2 = dist2(chi, p->B);
    double sq2 = dyad_sin(rho1, p->l[0], p->l[1]);
    double sq4 = dyad_sin(rho2, p->l[2], p->l[3]);
    g[0] = sq2;
    g[1] = sq4;
    g[2] = fabs(sq2) - MECH_SIN_MIN + (sq2 < 0.0 ? 2.0 * sq2 : 0.0);
    g[3] = fabs(sq4) - MECH_SIN_MIN + (sq4 < 0.0 ? 2.0 * sq4 : 0.0);
}

double lk_singular_margin(const MechParams *p, const double chi[2], int *which) {
    double rho1 = dist2(p->A, chi), rho2 = dist2(chi, p->B);
    double sq2 = dyad_sin(rho1, p->l[0], p->l[1]);
    double sq4 = dyad_sin(rho2, p->l[2], p->l[3]);
    if (which) *which = sq2 <= sq4 ? 0 : 1;
    return fmin(sq2, sq4);
}

LinkageStatus lk_margin_status(int index) {
    static const MechStatus STATUS[MECH_N_MARGINS] = {MECH_IK_DYAD1, MECH_IK_DYAD2,
                                                      MECH_SINGULAR_Q2, MECH_SINGULAR_Q4};
    return (index >= 0 && index < MECH_N_MARGINS) ? STATUS[index] : MECH_OK;
}

double lk_mass(const MechParams *p) {
    return p->m[0] + p->m[1] + p->m[2] + p->m[3];
}

/* gamma and d gamma / dx at x, the latter by complex step */
static MechStatus gamma_and_slope(const MechParams *p, double x, double ry, LinkageZD *zd,
                                  double *gamma, double *slope) {
    LinkageZDCS cs;
    MechStatus st = lkcs_zd(p, x + I * LINKAGE_CS_STEP, ry, &cs);
    if (st != MECH_OK) return st;
    zd->alpha = creal(cs.alpha);
    zd->beta = creal(cs.beta);
    zd->gamma = creal(cs.gamma);
    *gamma = creal(cs.gamma);
    *slope = cimag(cs.gamma) / LINKAGE_CS_STEP;
    return MECH_OK;
}

LinkageStatus lk_center(const MechParams *p, double x_guess, double ry, double *x0,
                        double *Omega) {
    LinkageZD zd;
    double gamma, slope, x = x_guess;
    if (p->k_b == 0.0 && p->k_t == 0.0) {
        MechStatus st = lk_zd(p, x_guess, ry, &zd);
        *x0 = x_guess;
        *Omega = 0.0;
        return st;
    }
    for (int it = 0; it < 50; it++) {
        MechStatus st = gamma_and_slope(p, x, ry, &zd, &gamma, &slope);
        if (st != MECH_OK) return st;
        if (slope == 0.0) break;
        double dx = gamma / slope;
        x -= dx;
        if (fabs(dx) < 1e-15) break;
    }
    MechStatus st = gamma_and_slope(p, x, ry, &zd, &gamma, &slope);
    if (st != MECH_OK) return st;
    if (!(fabs(gamma) <= 1e-12 * fabs(slope) + 1e-14)) return MECH_NO_EQUILIBRIUM; /* |x - x0| < ~1e-12 m */
    /* gamma(x0) = 0, so d/dx (gamma / alpha) = gamma' / alpha there */
    *x0 = x;
    *Omega = slope / zd.alpha;
    return MECH_OK;
}
