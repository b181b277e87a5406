/* The phase of a state (projection.h). */
#include "projection.h"

#include <math.h>

/* the squared normalized distance of (x, xd) to table node k */
static inline double node_d2(const Orbit *o, int k, double x, double xd, double w1, double w2) {
    double a = x - o->ox[k], b = xd - o->ov[k];
    return a * a * w1 + b * b * w2;
}

/* the nearest node of block j to (x, xd) if nearer than *dbest (the first such node on a
 * tie, as a scan of the whole table in order would find) */
static void scan_block(const Orbit *o, int j, double x, double xd, double w1, double w2, int *best,
                       double *dbest) {
    for (int k = j * ORBIT_BLOCK; k < (j + 1) * ORBIT_BLOCK; k++) {
        double dk = node_d2(o, k, x, xd, w1, w2);
        if (dk < *dbest || (dk == *dbest && k < *best)) *dbest = dk, *best = k;
    }
}

/* A lower bound of the squared normalized distance of (x, xd) to the points of a box: the
 * distance to the box in x and in xd (no libm fmax: it is not inlined). */
static inline double box_d2(double x, double xd, double x_lo, double x_hi, double v_lo, double v_hi,
                            double w1, double w2) {
    double a = x < x_lo ? x_lo - x : x > x_hi ? x - x_hi : 0.0;
    double b = xd < v_lo ? v_lo - xd : xd > v_hi ? xd - v_hi : 0.0;
    return a * a * w1 + b * b * w2;
}

/* The nearest of the ORBIT_N table nodes, exactly as the scan of every node in order finds
 * it, but looking only into the blocks whose bounding box comes near enough: first the
 * block of hint (the node of the last state), then, group by group (the boxes of ORBIT_GROUP
 * blocks), every block whose box is not farther than the nearest node so far. A box's
 * distance is a lower bound of its points' (rounding is monotonic; the margin covers a
 * compiler's fused multiply-adds), so a block or group it skips holds no node as near as
 * the one found. */
static int nearest_node(const Orbit *o, double x, double xd, double w1, double w2, int hint,
                        double *d2) {
    int best = ORBIT_N, j0 = hint >= 0 && hint < ORBIT_N ? hint / ORBIT_BLOCK : 0;
    double dbest = HUGE_VAL;
    scan_block(o, j0, x, xd, w1, w2, &best, &dbest);
    for (int g = 0; g < ORBIT_NG; g++) {
        if (box_d2(x, xd, o->gx_lo[g], o->gx_hi[g], o->gv_lo[g], o->gv_hi[g], w1, w2) >
            dbest * (1.0 + 1e-9))
            continue;
        for (int j = g * ORBIT_GROUP; j < (g + 1) * ORBIT_GROUP; j++) {
            if (j == j0 || box_d2(x, xd, o->bx_lo[j], o->bx_hi[j], o->bv_lo[j], o->bv_hi[j], w1, w2) >
                               dbest * (1.0 + 1e-9))
                continue;
            scan_block(o, j, x, xd, w1, w2, &best, &dbest);
        }
    }
    *d2 = dbest;
    return best;
}

/* The orbit point at t in [-h, T + h] (the two intervals next to a node), as orbit_at
 * evaluates it, without its fmod: for such t, fmod(t, T) is t, or t - T exactly (Sterbenz),
 * and a negative remainder gets T added, as here. */
static void orbit_near(const Orbit *o, double t, double *x, double *v) {
    double tw = t < 0.0 ? t + o->T : (t >= o->T ? t - o->T : t);
    double r = tw / o->h;
    int i = (int)floor(r);
    if (i >= ORBIT_N) i = ORBIT_N - 1;
    if (i < 0) i = 0;
    double s = r - i;
    *x = orbit_hermite(s, o->h, o->ox[i], o->ov[i], o->ox[i + 1], o->ov[i + 1]);
    *v = orbit_hermite(s, o->h, o->ov[i], o->oa[i], o->ov[i + 1], o->oa[i + 1]);
}

#ifdef PROJECTION_GOLDEN
/* The reference path: a golden-section search of 60 steps over [lo, hi] (its resolution is
 * that of the function's values: ~1e-10 s of the phase off the orbit, where the minimum is
 * flat to rounding). */
static double refine(const Orbit *o, double x, double xd, double w1, double w2, int best) {
    double lo = (best - 1) * o->h, hi = (best + 1) * o->h;
    const double gr = 0.5 * (sqrt(5.0) - 1.0);
    double c = hi - gr * (hi - lo), e = lo + gr * (hi - lo), xo, vo;
    orbit_near(o, c, &xo, &vo);
    double fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    orbit_near(o, e, &xo, &vo);
    double fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    for (int it = 0; it < 60; it++) {
        if (fc < fe) {
            hi = e, e = c, fe = fc;
            c = hi - gr * (hi - lo);
            orbit_near(o, c, &xo, &vo);
            fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        } else {
            lo = c, c = e, fc = fe;
            e = lo + gr * (hi - lo);
            orbit_near(o, e, &xo, &vo);
            fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        }
    }
    return 0.5 * (lo + hi);
}
#else
/* The fast path: the minimum of the squared distance on the cubic Hermite segment next to
 * the nearest node on the side where it falls, by Newton's method on its derivative (the
 * interpolant's own derivatives), kept inside a bracket of a sign change by bisection. The
 * minimum to the rounding of the phase, not only of the distance's values. */
static double refine(const Orbit *o, double x, double xd, double w1, double w2, int best) {
    const double h = o->h;
    /* the slope of the distance at the node: x' = xd, xd' = xdd there */
    double fp = -(x - o->ox[best]) * o->ov[best] * w1 - (xd - o->ov[best]) * o->oa[best] * w2;
    int k = fp < 0.0 ? best : best - 1; /* the segment [k h, (k + 1) h] */
    int i = (k + ORBIT_N) % ORBIT_N;
    const double x0 = o->ox[i], x1 = o->ox[i + 1], v0 = o->ov[i], v1 = o->ov[i + 1];
    const double a0 = o->oa[i], a1 = o->oa[i + 1];
    /* sigma in [0, 1]: f'(sigma) changes sign between the bracket ends */
    double lo = 0.0, hi = 1.0, sg = fp < 0.0 ? 0.0 : 1.0;
    for (int it = 0; it < 40; it++) {
        double s2 = sg * sg, s3 = s2 * sg;
        /* Hermite basis, its first and second derivatives in sigma */
        double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + sg, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
        double d00 = 6 * s2 - 6 * sg, d10 = 3 * s2 - 4 * sg + 1, d01 = -6 * s2 + 6 * sg, d11 = 3 * s2 - 2 * sg;
        double e00 = 12 * sg - 6, e10 = 6 * sg - 4, e01 = -12 * sg + 6, e11 = 6 * sg - 2;
        double X = h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1;
        double Xs = d00 * x0 + d10 * h * v0 + d01 * x1 + d11 * h * v1;
        double Xss = e00 * x0 + e10 * h * v0 + e01 * x1 + e11 * h * v1;
        double V = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1;
        double Vs = d00 * v0 + d10 * h * a0 + d01 * v1 + d11 * h * a1;
        double Vss = e00 * v0 + e10 * h * a0 + e01 * v1 + e11 * h * a1;
        double ex = x - X, ev = xd - V;
        double g = -(ex * Xs * w1 + ev * Vs * w2);                                 /* f' / 2 */
        if (g == 0.0) break;
        double gs = (Xs * Xs - ex * Xss) * w1 + (Vs * Vs - ev * Vss) * w2;         /* f'' / 2 */
        if (g < 0.0) lo = sg;
        else hi = sg;
        double next = gs > 0.0 ? sg - g / gs : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (fabs(next - sg) <= 1e-15 || hi - lo <= 1e-15) {
            sg = next;
            break;
        }
        sg = next;
    }
    return (k + sg) * h;
}
#endif

double project(const Orbit *o, double x, double xd, int *node, double *dist) {
    const double w1 = 1.0 / (o->Delta1 * o->Delta1), w2 = 1.0 / (o->Delta2 * o->Delta2);
    double dbest;
    int best = nearest_node(o, x, xd, w1, w2, node ? *node : 0, &dbest);
    if (node) *node = best;
    double s = refine(o, x, xd, w1, w2, best), xo, vo;
    orbit_near(o, s, &xo, &vo);
    double fs = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    if (dbest < fs) s = best * o->h, fs = dbest; /* never worse than the node */
    *dist = sqrt(fs);
    s = fmod(s, o->T);
    if (s < 0) s += o->T;
    return s;
}
