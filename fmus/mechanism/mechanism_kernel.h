/* The mechanism equations, written once over a scalar type MREAL.
 *
 * Included by mechanism.c (MREAL = double) and mechanism_cs.c (MREAL = double complex, for
 * complex-step derivatives). The includer defines:
 *   MREAL, MPOSE, MDYN, MSTATE, MZD  scalar and struct types
 *   MF(name)                        the five-bar's own function name for this scalar type
 *   LF(name)                        the interface's (linkage.h) function name for it
 *   M_SQRT M_ATAN2 M_RE             the two elementary functions it needs, and the real part
 * Branch decisions (domain checks, angle wrapping) look at the real part only, so the
 * complex instantiation differentiates the same branch as the real one.
 */

static MREAL MF(wrap)(MREAL a) {
    /* to (-pi, pi] by whole turns; the shift is a constant, so derivatives pass through */
    double re = M_RE(a);
    double k = floor((MECH_PI - re) / (2.0 * MECH_PI));
    return a + 2.0 * MECH_PI * k;
}

static void MF(inv2)(const MREAL a[2][2], MREAL out[2][2]) {
    MREAL det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    out[0][0] = a[1][1] / det;
    out[0][1] = -a[0][1] / det;
    out[1][0] = -a[1][0] / det;
    out[1][1] = a[0][0] / det;
}

/* One dyad: the unit direction (c, s) of the link of length la at the pivot P that reaches
 * the point Q through a second link of length lb, on the "+" branch (turned by the angle
 * b = acos(cos b) counter-clockwise from Q - P). Algebraic: no trigonometric call. Returns
 * 0 if Q is out of reach. */
static int MF(dyad_direction)(const MREAL P[2], const MREAL Q[2], double la, double lb, MREAL *c,
                              MREAL *s) {
    MREAL dx = Q[0] - P[0], dy = Q[1] - P[1];
    MREAL rho = M_SQRT(dx * dx + dy * dy);
    if (M_RE(rho) <= 0.0) return 0;
    MREAL ir = 1.0 / rho;
    MREAL cb = (la * la + rho * rho - lb * lb) * (0.5 / la) * ir;
    if (!(fabs(M_RE(cb)) < 1.0)) return 0;
    MREAL sb = M_SQRT(1.0 - cb * cb);
    *c = (dx * cb - dy * sb) * ir;
    *s = (dy * cb + dx * sb) * ir;
    return 1;
}

MechStatus MF(pose)(const MechParams *p, const MREAL chi[2], MPOSE *pose) {
    const double *l = p->l;
    const MREAL A[2] = {p->A[0], p->A[1]};
    const MREAL B[2] = {p->B[0], p->B[1]};
    MREAL th[4];

    /* every trigonometric term later on is a product of these four (cos, sin) pairs */
    MREAL *c = pose->cos_th, *s = pose->sin_th;

    /* dyad 1: A -> C -> D */
    if (!MF(dyad_direction)(A, chi, l[0], l[1], &c[0], &s[0])) return MECH_IK_DYAD1;
    pose->C[0] = A[0] + l[0] * c[0];
    pose->C[1] = A[1] + l[0] * s[0];
    c[1] = (chi[0] - pose->C[0]) / l[1];
    s[1] = (chi[1] - pose->C[1]) / l[1];

    /* dyad 2: D -> E -> B (the link at D points from D towards B) */
    if (!MF(dyad_direction)(chi, B, l[2], l[3], &c[2], &s[2])) return MECH_IK_DYAD2;
    pose->E[0] = chi[0] + l[2] * c[2];
    pose->E[1] = chi[1] + l[2] * s[2];
    c[3] = (B[0] - pose->E[0]) / l[3];
    s[3] = (B[1] - pose->E[1]) / l[3];

    for (int i = 0; i < 4; i++) th[i] = M_ATAN2(s[i], c[i]);
    for (int i = 0; i < 4; i++) pose->th[i] = th[i];
    pose->q[0] = th[0];
    for (int i = 1; i < 4; i++) pose->q[i] = MF(wrap)(th[i] - th[i - 1]);

    /* dD = K1 (dth1, dth2) = K2 (dth3, dth4) */
    MREAL K1[2][2] = {{-l[0] * s[0], -l[1] * s[1]}, {l[0] * c[0], l[1] * c[1]}};
    MREAL K2[2][2] = {{l[2] * s[2], l[3] * s[3]}, {-l[2] * c[2], -l[3] * c[3]}};
    pose->sin_q2 = s[1] * c[0] - c[1] * s[0];
    pose->sin_q4 = s[3] * c[2] - c[3] * s[2];
    MF(inv2)(K1, pose->K1inv);
    MF(inv2)(K2, pose->K2inv);
    for (int j = 0; j < 2; j++) {
        pose->Jth[0][j] = pose->K1inv[0][j];
        pose->Jth[1][j] = pose->K1inv[1][j];
        pose->Jth[2][j] = pose->K2inv[0][j];
        pose->Jth[3][j] = pose->K2inv[1][j];
    }
    if (fabs(M_RE(pose->sin_q2)) < MECH_SIN_MIN) return MECH_SINGULAR_Q2;
    if (fabs(M_RE(pose->sin_q4)) < MECH_SIN_MIN) return MECH_SINGULAR_Q4;
    return MECH_OK;
}

/* The minimal form at the pose and chi_d into dyn (all but q), with the link rates thd and the
 * velocity-product terms omega_th (th_dd = J_th chi_dd + omega_th). */
static void MF(minimal_form)(const MechParams *p, const MPOSE *pose, const MREAL chid[2], MSTATE *dyn,
                             MREAL thd[4], MREAL omega_th[4]) {
    const double *l = p->l;
    const MREAL *th = pose->th;
    MREAL h[4], dV[4], Mth[4][4];

    for (int i = 0; i < 4; i++) thd[i] = pose->Jth[i][0] * chid[0] + pose->Jth[i][1] * chid[1];

    /* velocity-product term: th_dd = J_th chi_dd + omega_th */
    const MREAL *c = pose->cos_th, *s = pose->sin_th;
    MREAL w12[2] = {l[0] * c[0] * thd[0] * thd[0] + l[1] * c[1] * thd[1] * thd[1],
                    l[0] * s[0] * thd[0] * thd[0] + l[1] * s[1] * thd[1] * thd[1]};
    MREAL w34[2] = {-l[2] * c[2] * thd[2] * thd[2] - l[3] * c[3] * thd[3] * thd[3],
                    -l[2] * s[2] * thd[2] * thd[2] - l[3] * s[3] * thd[3] * thd[3]};
    for (int i = 0; i < 2; i++) {
        omega_th[i] = pose->K1inv[i][0] * w12[0] + pose->K1inv[i][1] * w12[1];
        omega_th[2 + i] = pose->K2inv[i][0] * w34[0] + pose->K2inv[i][1] * w34[1];
    }

    /* open chain cut at B, absolute angles: M_th and the centripetal terms */
    MREAL kinetic = 0.0;
    for (int j = 0; j < 4; j++) {
        h[j] = 0.0;
        for (int k = 0; k < 4; k++) {
            /* cos and sin of th_j - th_k from the products of the pairs */
            MREAL cd = c[j] * c[k] + s[j] * s[k], sd = s[j] * c[k] - c[j] * s[k];
            Mth[j][k] = p->c[j][k] * cd;
            h[j] += p->c[j][k] * sd * thd[k] * thd[k];
        }
    }
    for (int j = 0; j < 4; j++) {
        for (int k = 0; k < 4; k++) {
            h[j] += Mth[j][k] * omega_th[k];
            kinetic += 0.5 * thd[j] * Mth[j][k] * thd[k];
        }
    }

    /* springs: k_b on the absolute angle of link 4, k_t on the joint angle q4 at E */
    MREAL wb = MF(wrap)(th[3] - p->theta4_rest);
    MREAL wt = MF(wrap)(pose->q[3] - p->q4_rest);
    dV[0] = 0.0;
    dV[1] = 0.0;
    dV[2] = -p->k_t * wt;
    dV[3] = p->k_b * wb + p->k_t * wt;

    for (int a = 0; a < 2; a++) {
        dyn->n[a] = 0.0;
        dyn->G[a] = 0.0;
        for (int j = 0; j < 4; j++) {
            dyn->n[a] += pose->Jth[j][a] * h[j];
            dyn->G[a] += pose->Jth[j][a] * dV[j];
        }
        for (int b = 0; b < 2; b++) {
            MREAL acc = 0.0;
            for (int j = 0; j < 4; j++)
                for (int k = 0; k < 4; k++) acc += pose->Jth[j][a] * Mth[j][k] * pose->Jth[k][b];
            dyn->M[a][b] = acc;
        }
        dyn->B[a] = pose->Jth[0][a];
    }

    MREAL Minv[2][2];
    MF(inv2)(dyn->M, Minv);
    for (int a = 0; a < 2; a++) {
        dyn->f[a] = -(Minv[a][0] * (dyn->n[0] + dyn->G[0]) + Minv[a][1] * (dyn->n[1] + dyn->G[1]));
        dyn->g[a] = Minv[a][0] * dyn->B[0] + Minv[a][1] * dyn->B[1];
    }
    dyn->kinetic = kinetic;
    dyn->potential = 0.5 * p->k_b * wb * wb + 0.5 * p->k_t * wt * wt;
}

void MF(dynamics)(const MechParams *p, const MPOSE *pose, const MREAL chid[2], MDYN *dyn) {
    MREAL omega_th[4];
    MF(minimal_form)(p, pose, chid, &dyn->s, dyn->thd, omega_th);
    for (int i = 0; i < 4; i++) dyn->s.q[i] = pose->q[i];
    for (int i = 4; i < LINKAGE_MAX_JOINTS; i++) dyn->s.q[i] = 0.0;
    dyn->omega_q[0] = omega_th[0];
    for (int i = 1; i < 4; i++) dyn->omega_q[i] = omega_th[i] - omega_th[i - 1];
}

LinkageStatus LF(state)(const MechParams *p, const MREAL chi[2], const MREAL chid[2], MSTATE *s) {
    MPOSE pose;
    MREAL thd[4], omega_th[4];
    LinkageStatus st = MF(pose)(p, chi, &pose);
    if (LINKAGE_NO_POSE(st)) return st;
    MF(minimal_form)(p, &pose, chid, s, thd, omega_th);
    for (int i = 0; i < 4; i++) s->q[i] = pose.q[i];
    for (int i = 4; i < LINKAGE_MAX_JOINTS; i++) s->q[i] = 0.0;
    return st;
}


/* The dyad directions at chi and what the zero dynamics needs of the pose: J_th = d th / d chi
 * and sin q2, sin q4 (no angle: the springs below work on sines and cosines). */
static MechStatus MF(dyads)(const MechParams *p, const MREAL chi[2], MREAL c[4], MREAL s[4],
                            MREAL Jth[4][2], MREAL *sin_q2, MREAL *sin_q4) {
    const double *l = p->l;
    const MREAL A[2] = {p->A[0], p->A[1]};
    const MREAL B[2] = {p->B[0], p->B[1]};
    if (!MF(dyad_direction)(A, chi, l[0], l[1], &c[0], &s[0])) return MECH_IK_DYAD1;
    c[1] = (chi[0] - (A[0] + l[0] * c[0])) * p->inv_l[1];
    s[1] = (chi[1] - (A[1] + l[0] * s[0])) * p->inv_l[1];
    if (!MF(dyad_direction)(chi, B, l[2], l[3], &c[2], &s[2])) return MECH_IK_DYAD2;
    c[3] = (B[0] - (chi[0] + l[2] * c[2])) * p->inv_l[3];
    s[3] = (B[1] - (chi[1] + l[2] * s[2])) * p->inv_l[3];
    /* K1 = [l1 e_perp1, l2 e_perp2], K2 = -[l3 e_perp3, l4 e_perp4]; J_th = [K1^-1; K2^-1] */
    *sin_q2 = s[1] * c[0] - c[1] * s[0];
    *sin_q4 = s[3] * c[2] - c[3] * s[2];
    MREAL r1 = 1.0 / *sin_q2, r2 = 1.0 / *sin_q4; /* det K1 = l1 l2 sin q2, det K2 = l3 l4 sin q4 */
    const double *il = p->inv_l;
    Jth[0][0] = c[1] * r1 * il[0], Jth[0][1] = s[1] * r1 * il[0];
    Jth[1][0] = -c[0] * r1 * il[1], Jth[1][1] = -s[0] * r1 * il[1];
    Jth[2][0] = -c[3] * r2 * il[2], Jth[2][1] = -s[3] * r2 * il[2];
    Jth[3][0] = c[2] * r2 * il[3], Jth[3][1] = s[2] * r2 * il[3];
    if (fabs(M_RE(*sin_q2)) < MECH_SIN_MIN) return MECH_SINGULAR_Q2;
    if (fabs(M_RE(*sin_q4)) < MECH_SIN_MIN) return MECH_SINGULAR_Q4;
    return MECH_OK;
}

/* The zero dynamics needs only the first column of M_chi, n_chi at chi_d = e1, G_chi and
 * B_chi: computed directly, about three times cheaper than mech_pose + mech_dynamics (the
 * same equations; the tests hold the two against each other and against docs/case_study.md
 * sec. 7). */
LinkageStatus LF(zd)(const MechParams *p, MREAL x, double ry, MZD *zd) {
    const double *l = p->l;
    const MREAL chi[2] = {x, ry};
    MREAL c[4], s[4], Jth[4][2], sin_q2, sin_q4;
    MechStatus st = MF(dyads)(p, chi, c, s, Jth, &sin_q2, &sin_q4);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2) return st;

    /* chi_d = e1: th_d = J_th e1 and the velocity-product term omega_th */
    MREAL thd[4], sq[4], om[4];
    for (int i = 0; i < 4; i++) thd[i] = Jth[i][0], sq[i] = thd[i] * thd[i];
    MREAL w12x = l[0] * c[0] * sq[0] + l[1] * c[1] * sq[1], w12y = l[0] * s[0] * sq[0] + l[1] * s[1] * sq[1];
    MREAL w34x = -l[2] * c[2] * sq[2] - l[3] * c[3] * sq[3], w34y = -l[2] * s[2] * sq[2] - l[3] * s[3] * sq[3];
    /* omega_th12 = K1^-1 w12, omega_th34 = K2^-1 w34 (K^-1 rows are the rows of J_th) */
    om[0] = Jth[0][0] * w12x + Jth[0][1] * w12y;
    om[1] = Jth[1][0] * w12x + Jth[1][1] * w12y;
    om[2] = Jth[2][0] * w34x + Jth[2][1] * w34y;
    om[3] = Jth[3][0] * w34x + Jth[3][1] * w34y;

    /* v = M_th th_d, h = M_th omega_th + centripetal terms, from cos/sin of th_j - th_k */
    MREAL v[4], h[4];
    for (int j = 0; j < 4; j++) {
        v[j] = p->c[j][j] * thd[j];
        h[j] = p->c[j][j] * om[j];
    }
    for (int j = 0; j < 4; j++) {
        for (int k = j + 1; k < 4; k++) {
            MREAL cd = c[j] * c[k] + s[j] * s[k], sd = s[j] * c[k] - c[j] * s[k];
            MREAL cc = p->c[j][k] * cd, cs = p->c[j][k] * sd;
            v[j] += cc * thd[k], v[k] += cc * thd[j];
            h[j] += cc * om[k] + cs * sq[k];
            h[k] += cc * om[j] - cs * sq[j];
        }
    }

    /* springs: th4 - theta4_rest and q4 - q4_rest, wrapped to (-pi, pi] by atan2 */
    MREAL cq4 = c[3] * c[2] + s[3] * s[2];
    MREAL wb = M_ATAN2(s[3] * p->cos_theta4_rest - c[3] * p->sin_theta4_rest,
                       c[3] * p->cos_theta4_rest + s[3] * p->sin_theta4_rest);
    MREAL wt = M_ATAN2(sin_q4 * p->cos_q4_rest - cq4 * p->sin_q4_rest,
                       cq4 * p->cos_q4_rest + sin_q4 * p->sin_q4_rest);
    MREAL dV2 = -p->k_t * wt, dV3 = p->k_b * wb + p->k_t * wt;

    MREAL M00 = 0.0, M10 = 0.0, n0 = 0.0, n1 = 0.0;
    for (int j = 0; j < 4; j++) {
        M00 += Jth[j][0] * v[j];
        M10 += Jth[j][1] * v[j];
        n0 += Jth[j][0] * h[j];
        n1 += Jth[j][1] * h[j];
    }
    MREAL G0 = Jth[2][0] * dV2 + Jth[3][0] * dV3, G1 = Jth[2][1] * dV2 + Jth[3][1] * dV3;
    /* Bperp = (B2, -B1) annihilates B_chi = grad_chi th1 and fixes the scale of alpha, beta, gamma */
    MREAL b1 = Jth[0][0], b2 = Jth[0][1];
    zd->alpha = b2 * M00 - b1 * M10;
    zd->beta = b2 * n0 - b1 * n1;
    zd->gamma = b2 * G0 - b1 * G1;
    zd->tau_a = M00 * n1 - M10 * n0;
    zd->tau_b = M00 * G1 - M10 * G0;
    if (st != MECH_OK) return st;
    if (M_RE(zd->alpha) == 0.0) return MECH_ALPHA_ZERO;
    return MECH_OK;
}

MechStatus MF(alpha)(const MechParams *p, MREAL x, double ry, MREAL *alpha) {
    MPOSE pose;
    const MREAL chi[2] = {x, ry};
    MechStatus st = MF(pose)(p, chi, &pose);
    if (st == MECH_IK_DYAD1 || st == MECH_IK_DYAD2) return st;
    const MREAL *c = pose.cos_th, *s = pose.sin_th;
    /* first column of M_chi = J_th^T M_th J_th e1 */
    MREAL v[4], m0[2] = {0.0, 0.0};
    for (int j = 0; j < 4; j++) {
        v[j] = 0.0;
        for (int k = 0; k < 4; k++) v[j] += p->c[j][k] * (c[j] * c[k] + s[j] * s[k]) * pose.Jth[k][0];
    }
    for (int j = 0; j < 4; j++) {
        m0[0] += pose.Jth[j][0] * v[j];
        m0[1] += pose.Jth[j][1] * v[j];
    }
    *alpha = pose.Jth[0][1] * m0[0] - pose.Jth[0][0] * m0[1];
    return MECH_OK;
}
