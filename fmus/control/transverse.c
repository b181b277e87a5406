/* The transverse linearization along the orbit (transverse.h). */
#include "transverse.h"

#include <string.h>

/* a / b to first order in the imaginary parts (all a complex step of 1e-30 sees) */
static double complex cs_div(double complex a, double complex b) {
    double br = creal(b);
    return creal(a) / br + I * ((cimag(a) * br - creal(a) * cimag(b)) / (br * br));
}

/* xdd of the partially linearized plant at v = 0: f_x + g_x tau_0 = f_x - g_x f_y / g_y */
static int xdd_cs(const LinkageParams *p, const double complex chi[2], const double complex chid[2],
                  double complex *xdd) {
    LinkageStateCS s;
    if (LINKAGE_NO_POSE(lkcs_state(p, chi, chid, &s))) return -1;
    *xdd = s.f[0] - s.g[0] * cs_div(s.f[1], s.g[1]);
    return 0;
}

int transverse(const LinkageParams *p, double ry, double x, double xd, Transverse *tr) {
    LinkageZD zd;
    if (LINKAGE_NO_POSE(lk_zd(p, x, ry, &zd))) return -1;
    tr->alpha = zd.alpha;
    tr->beta = zd.beta;
    tr->gamma = zd.gamma;
    LinkageState s;
    const double chi[2] = {x, ry}, chid[2] = {xd, 0.0};
    if (LINKAGE_NO_POSE(lk_state(p, chi, chid, &s))) return -1;
    tr->g_v = zd.alpha * s.g[0] / s.g[1];
    const double hcs = LINKAGE_CS_STEP;
    double complex xdd;
    const double complex chi_e[2] = {x, ry + I * hcs}, chid_0[2] = {xd, 0.0};
    if (xdd_cs(p, chi_e, chid_0, &xdd) != 0) return -1;
    tr->g_e = zd.alpha * cimag(xdd) / hcs;
    const double complex chi_0[2] = {x, ry}, chid_e[2] = {xd, I * hcs};
    if (xdd_cs(p, chi_0, chid_e, &xdd) != 0) return -1;
    tr->g_ed = zd.alpha * cimag(xdd) / hcs;
    return 0;
}

int transverse_coefficients(const Orbit *o, double t, double a[3], double *b1, Transverse *tr_out) {
    double x, v;
    Transverse tr;
    orbit_at(o, t, &x, &v);
    if (transverse(o->p, o->ry, x, v, &tr) != 0) return -1;
    a[0] = -2.0 * v * tr.beta / tr.alpha;
    a[1] = 2.0 * v * tr.g_e / tr.alpha;
    a[2] = 2.0 * v * tr.g_ed / tr.alpha;
    *b1 = 2.0 * v * tr.g_v / tr.alpha;
    if (tr_out) *tr_out = tr;
    return 0;
}

void transverse_A(const double a[3], double A[3][3]) {
    memset(A, 0, 9 * sizeof(double));
    A[0][0] = a[0];
    A[0][1] = a[1];
    A[0][2] = a[2];
    A[1][2] = 1.0;
}
