/* The generic kernel's equations, written once over a scalar type MREAL (as
 * fmus/mechanism/mechanism_kernel.h is for the five-bar).
 *
 * Included by generic.c (MREAL = double) and generic_cs.c (MREAL = double complex, for
 * complex-step derivatives). The includer defines:
 *   MREAL, MPOSE, MSTATE, MZD   scalar and struct types
 *   GF(name), LF(name)          the kernel's own and the interface's function names
 *   M_SQRT M_ATAN2 M_RE         the elementary functions it needs, and the real part
 * Branch decisions look at real parts only, so both instantiations take the same branch.
 */

static MREAL GF(wrap)(MREAL a) {
    /* to (-pi, pi] by whole turns; the shift is a constant, so derivatives pass through */
    double k = floor((LINKAGE_PI - M_RE(a)) / (2.0 * LINKAGE_PI));
    return a + 2.0 * LINKAGE_PI * k;
}

/* One dyad from S to T: the direction (c, s) of its first link (length la, at S) that
 * reaches T through the second (length lb), turned from T - S by +-acos(cos b) (branch);
 * 0 if T is out of reach. */
static int GF(dyad_direction)(const MREAL S[2], const MREAL T[2], double la, double lb,
                              double branch, MREAL *c, MREAL *s) {
    MREAL dx = T[0] - S[0], dy = T[1] - S[1];
    MREAL rho = M_SQRT(dx * dx + dy * dy);
    if (M_RE(rho) <= 0.0) return 0;
    MREAL ir = 1.0 / rho;
    MREAL cb = (la * la + rho * rho - lb * lb) * (0.5 / la) * ir;
    if (!(fabs(M_RE(cb)) < 1.0)) return 0;
    MREAL sb = branch * M_SQRT(1.0 - cb * cb);
    *c = (dx * cb - dy * sb) * ir;
    *s = (dy * cb + dx * sb) * ir;
    return 1;
}

/* The dyads at chi: link directions, chain start points, sin of each dyad's joint angle and
 * J_th = d th / d chi (= +-K^-1, K = [la perp(e_a), lb perp(e_b)]). */
LinkageStatus GF(pose)(const LinkageParams *p, const MREAL chi[2], MPOSE *pose) {
    MREAL *c = pose->c, *s = pose->s;
    for (int d = 0; d < p->n_dyads; d++) {
        const int a = 2 * d, b = a + 1;
        const MREAL P[2] = {p->pivot[d][0], p->pivot[d][1]};
        /* dyad 1 runs from its pivot to chi, dyad 2 from chi to its pivot */
        const MREAL *S = d == 0 ? P : chi, *T = d == 0 ? chi : P;
        if (!GF(dyad_direction)(S, T, p->l[a], p->l[b], p->branch[d], &c[a], &s[a]))
            return LINKAGE_UNREACHABLE + d;
        pose->start[a][0] = S[0];
        pose->start[a][1] = S[1];
        pose->start[b][0] = S[0] + p->l[a] * c[a];
        pose->start[b][1] = S[1] + p->l[a] * s[a];
        c[b] = (T[0] - pose->start[b][0]) * p->inv_l[b];
        s[b] = (T[1] - pose->start[b][1]) * p->inv_l[b];
        MREAL sq = s[b] * c[a] - c[b] * s[a]; /* det K = la lb sin q */
        MREAL r = (d == 0 ? 1.0 : -1.0) / sq;
        pose->sin_q[d] = sq;
        pose->Jth[a][0] = c[b] * r * p->inv_l[a], pose->Jth[a][1] = s[b] * r * p->inv_l[a];
        pose->Jth[b][0] = -c[a] * r * p->inv_l[b], pose->Jth[b][1] = -s[a] * r * p->inv_l[b];
    }
    for (int d = 0; d < p->n_dyads; d++)
        if (fabs(M_RE(pose->sin_q[d])) < p->singular_min) return LINKAGE_DEAD_POINT + d;
    return LINKAGE_OK;
}

/* cos and sin of an angle (absolute or joint) and its gradient in chi */
static void GF(angle)(const MPOSE *pose, GenAngle an, MREAL *ca, MREAL *sa, MREAL grad[2]) {
    const int i = an.link;
    if (an.kind == GEN_ANGLE_ABSOLUTE || i == 0) {
        *ca = pose->c[i], *sa = pose->s[i];
        grad[0] = pose->Jth[i][0], grad[1] = pose->Jth[i][1];
        return;
    }
    const int h = i - 1;
    *ca = pose->c[i] * pose->c[h] + pose->s[i] * pose->s[h];
    *sa = pose->s[i] * pose->c[h] - pose->c[i] * pose->s[h];
    grad[0] = pose->Jth[i][0] - pose->Jth[h][0];
    grad[1] = pose->Jth[i][1] - pose->Jth[h][1];
}

/* M_chi, n_chi (at chid), G_chi, B_chi and the potential energy, by Kane's equations on
 * every link: its centre's velocity J_c chi_d and velocity-product acceleration a_c, its
 * rate J_th chi_d and velocity-product angular acceleration omega. Not full: M_chi's first
 * column only (M[1][1] and the potential are left 0), all the zero dynamics needs. */
static void GF(minimal_form)(const LinkageParams *p, const MPOSE *pose, const MREAL chid[2],
                             int full, MREAL M[2][2], MREAL n[2], MREAL G[2], MREAL B[2],
                             MREAL *potential) {
    const MREAL *c = pose->c, *s = pose->s;
    const int nl = 2 * p->n_dyads;
    MREAL thd[GEN_MAX_LINKS], om[GEN_MAX_LINKS];
    for (int i = 0; i < nl; i++) thd[i] = pose->Jth[i][0] * chid[0] + pose->Jth[i][1] * chid[1];
    for (int d = 0; d < p->n_dyads; d++) {
        const int a = 2 * d, b = a + 1;
        /* th_dd = J_th chi_dd + omega, omega = K^-1 (la e_a th_d_a^2 + lb e_b th_d_b^2) */
        MREAL wa = p->l[a] * thd[a] * thd[a], wb = p->l[b] * thd[b] * thd[b];
        MREAL wx = wa * c[a] + wb * c[b], wy = wa * s[a] + wb * s[b];
        double sg = d == 0 ? 1.0 : -1.0;
        om[a] = sg * (pose->Jth[a][0] * wx + pose->Jth[a][1] * wy);
        om[b] = sg * (pose->Jth[b][0] * wx + pose->Jth[b][1] * wy);
    }
    MREAL m00 = 0.0, m01 = 0.0, m11 = 0.0, n0 = 0.0, n1 = 0.0, g0 = 0.0, g1 = 0.0, V = 0.0;
    for (int d = 0; d < p->n_dyads; d++) {
        /* the chain start of the dyad's first link: the ground (dyad 1) or chi (dyad 2) */
        MREAL Jf[2][2] = {{d == 0 ? 0.0 : 1.0, 0.0}, {0.0, d == 0 ? 0.0 : 1.0}};
        MREAL af[2] = {0.0, 0.0};
        for (int i = 2 * d; i < 2 * d + 2; i++) {
            /* centre r_c = start + u, u = along e + across perp(e); its velocity is
             * v_start + perp(u) th_d, its velocity-product acceleration
             * a_start + perp(u) omega - u th_d^2 */
            MREAL ux = p->along[i] * c[i] - p->across[i] * s[i];
            MREAL uy = p->along[i] * s[i] + p->across[i] * c[i];
            MREAL Jc[2][2], ac[2];
            for (int k = 0; k < 2; k++) {
                Jc[0][k] = Jf[0][k] - uy * pose->Jth[i][k];
                Jc[1][k] = Jf[1][k] + ux * pose->Jth[i][k];
            }
            MREAL t2 = thd[i] * thd[i];
            ac[0] = af[0] - uy * om[i] - ux * t2;
            ac[1] = af[1] + ux * om[i] - uy * t2;
            const double m = p->m[i], J = p->J[i];
            const MREAL j0 = pose->Jth[i][0], j1 = pose->Jth[i][1];
            m00 += m * (Jc[0][0] * Jc[0][0] + Jc[1][0] * Jc[1][0]) + J * j0 * j0;
            m01 += m * (Jc[0][0] * Jc[0][1] + Jc[1][0] * Jc[1][1]) + J * j0 * j1;
            if (full) m11 += m * (Jc[0][1] * Jc[0][1] + Jc[1][1] * Jc[1][1]) + J * j1 * j1;
            n0 += m * (Jc[0][0] * ac[0] + Jc[1][0] * ac[1]) + J * j0 * om[i];
            n1 += m * (Jc[0][1] * ac[0] + Jc[1][1] * ac[1]) + J * j1 * om[i];
            if (p->gravity[0] != 0.0 || p->gravity[1] != 0.0) {
                const double *gv = p->gravity;
                g0 -= m * (Jc[0][0] * gv[0] + Jc[1][0] * gv[1]);
                g1 -= m * (Jc[0][1] * gv[0] + Jc[1][1] * gv[1]);
                if (full) V -= m * ((pose->start[i][0] + ux) * gv[0] + (pose->start[i][1] + uy) * gv[1]);
            }
            /* the next link starts at this one's end: v += l perp(e) th_d,
             * a += l (perp(e) omega - e th_d^2) */
            const double l = p->l[i];
            for (int k = 0; k < 2; k++) {
                Jf[0][k] -= l * s[i] * pose->Jth[i][k];
                Jf[1][k] += l * c[i] * pose->Jth[i][k];
            }
            af[0] += l * (-s[i] * om[i] - c[i] * t2);
            af[1] += l * (c[i] * om[i] - s[i] * t2);
        }
    }
    for (int j = 0; j < p->n_springs; j++) {
        MREAL ca, sa, grad[2];
        GF(angle)(pose, p->spring_angle[j], &ca, &sa, grad);
        /* the angle minus its rest, wrapped to (-pi, pi] */
        MREAL w = M_ATAN2(sa * p->cos_rest[j] - ca * p->sin_rest[j], ca * p->cos_rest[j] + sa * p->sin_rest[j]);
        g0 += p->k[j] * w * grad[0];
        g1 += p->k[j] * w * grad[1];
        if (full) V += 0.5 * p->k[j] * w * w;
    }
    MREAL ca, sa;
    GF(angle)(pose, p->actuated, &ca, &sa, B);
    M[0][0] = m00, M[0][1] = m01, M[1][0] = m01, M[1][1] = m11;
    n[0] = n0, n[1] = n1;
    G[0] = g0, G[1] = g1;
    *potential = V;
}

LinkageStatus LF(state)(const LinkageParams *p, const MREAL chi[2], const MREAL chid[2], MSTATE *s) {
    MPOSE pose;
    LinkageStatus st = GF(pose)(p, chi, &pose);
    if (LINKAGE_NO_POSE(st)) return st;
    GF(minimal_form)(p, &pose, chid, 1, s->M, s->n, s->G, s->B, &s->potential);
    MREAL det = s->M[0][0] * s->M[1][1] - s->M[0][1] * s->M[1][0];
    MREAL Minv[2][2] = {{s->M[1][1] / det, -s->M[0][1] / det}, {-s->M[1][0] / det, s->M[0][0] / det}};
    for (int a = 0; a < 2; a++) {
        s->f[a] = -(Minv[a][0] * (s->n[0] + s->G[0]) + Minv[a][1] * (s->n[1] + s->G[1]));
        s->g[a] = Minv[a][0] * s->B[0] + Minv[a][1] * s->B[1];
    }
    s->kinetic = 0.5 * (chid[0] * (s->M[0][0] * chid[0] + s->M[0][1] * chid[1]) +
                        chid[1] * (s->M[1][0] * chid[0] + s->M[1][1] * chid[1]));
    const int nl = 2 * p->n_dyads;
    MREAL th[GEN_MAX_LINKS] = {0};
    for (int i = 0; i < nl; i++) th[i] = M_ATAN2(pose.s[i], pose.c[i]);
    s->q[0] = th[0];
    for (int i = 1; i < nl; i++) s->q[i] = GF(wrap)(th[i] - th[i - 1]);
    for (int i = nl; i < LINKAGE_MAX_JOINTS; i++) s->q[i] = 0.0;
    return st;
}

/* The zero dynamics of y = ry at x: M_chi's first column, n_chi at chi_d = e1, G_chi and
 * B_chi, projected with B_perp = (B2, -B1) (the five-bar's scale of alpha, beta, gamma). */
LinkageStatus LF(zd)(const LinkageParams *p, MREAL x, double ry, MZD *zd) {
    MPOSE pose;
    const MREAL chi[2] = {x, ry}, e1[2] = {1.0, 0.0};
    LinkageStatus st = GF(pose)(p, chi, &pose);
    if (LINKAGE_NO_POSE(st)) return st;
    MREAL M[2][2], n[2], G[2], B[2], V;
    GF(minimal_form)(p, &pose, e1, 0, M, n, G, B, &V); /* M11 and V unused */
    zd->alpha = B[1] * M[0][0] - B[0] * M[1][0];
    zd->beta = B[1] * n[0] - B[0] * n[1];
    zd->gamma = B[1] * G[0] - B[0] * G[1];
    zd->tau_a = M[0][0] * n[1] - M[1][0] * n[0];
    zd->tau_b = M[0][0] * G[1] - M[1][0] * G[0];
    if (st != LINKAGE_OK) return st;
    if (M_RE(zd->alpha) == 0.0) return LINKAGE_ALPHA_ZERO;
    return LINKAGE_OK;
}
