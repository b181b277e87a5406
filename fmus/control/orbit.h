/* The target orbit: the zero-dynamics orbit alpha xdd + beta xd^2 + gamma = 0 of the linkage
 * on y = r_y through (x_start, 0), built once at initialisation:
 *  1. its period T_q by root finding (xd = 0 at the turning point, then the return to
 *     x_start), the turning point and the normalizing ranges Delta_1, Delta_2 (roots of xdd
 *     give the velocity extremes), with root functions on alpha and the domain margins;
 *  2. the orbit tabulated at ORBIT_N + 1 equally spaced times (cubic Hermite in between);
 *  3. Shiriaev's integral I(x, xd) tabulated in x (two quadratures integrated over x),
 *     as far as the domain N allows.
 * Each stage has its work limit in right-hand-side evaluations (ORBIT_RHS, INTEGRAL_RHS) and
 * fails with a message that names the stage and the likely cause. */
#ifndef CONTROL_ORBIT_H
#define CONTROL_ORBIT_H

#include "../core/model.h"
#include "../core/stepper.h"
#include "../linkage/linkage.h"

#define ORBIT_N 2048       /* intervals of the orbit table over one period */
#define ORBIT_BLOCK 16     /* table nodes per bounding box of the projection's search */
#define ORBIT_NB (ORBIT_N / ORBIT_BLOCK)
#define ORBIT_GROUP 8      /* blocks per bounding box of the level above */
#define ORBIT_NG (ORBIT_NB / ORBIT_GROUP)
_Static_assert(ORBIT_N % (ORBIT_BLOCK * ORBIT_GROUP) == 0, "the blocks and groups tile the table");
#define ORBIT_NX 1024      /* intervals of the table of I in x: [x_start - Delta_1/2, x_turn + Delta_1/2] */
#define ORBIT_RHS 100000L  /* each of the two orbit integrations */
#define INTEGRAL_RHS 100000L /* each side of the table of I */
#define ORBIT_ALPHA_MARGIN 1e-3 /* |alpha| / |alpha(x_start)| below this leaves the orbit's domain */

typedef struct {
    const LinkageParams *p;
    double ry, xs;
    double alpha_sign, alpha_start, x0, Omega;
    /* the orbit */
    double T, h, t_turn, x_turn, Delta1, Delta2;
    double ox[ORBIT_N + 1], ov[ORBIT_N + 1], oa[ORBIT_N + 1];
    /* the bounding box of the nodes j ORBIT_BLOCK .. (j + 1) ORBIT_BLOCK - 1 in (x, xd), and
     * of the blocks g ORBIT_GROUP .. (g + 1) ORBIT_GROUP - 1 */
    double bx_lo[ORBIT_NB], bx_hi[ORBIT_NB], bv_lo[ORBIT_NB], bv_hi[ORBIT_NB];
    double gx_lo[ORBIT_NG], gx_hi[ORBIT_NG], gv_lo[ORBIT_NG], gv_hi[ORBIT_NG];
    /* I(x, xd) = xd^2 - exp(-2 L(x)) (xd_s^2 - 2 In(x)), L' = beta/alpha, In' = exp(2L) gamma/alpha */
    double xg0, hx;
    int k_lo, k_hi;
    double L[ORBIT_NX + 1], dL[ORBIT_NX + 1], In[ORBIT_NX + 1], dIn[ORBIT_NX + 1];
    /* the integrators: created once (orbit_create), kept across Reset (orbit_free) */
    Stepper *period, *table, *integral;
} Orbit;

/* The integrators; nonzero if out of memory. Idempotent. */
int orbit_create(Orbit *o);
void orbit_free(Orbit *o);

/* The orbit of p on y = ry through (xs, 0): its centre and the checks that there is an
 * orbit (noOrbit), then stages 1 and 2. springs names the spring parameters and their values
 * for the messages ("k_b = 0.1, k_t = 0"). MODEL_OK or MODEL_ERROR (inst_fail_as). */
int orbit_build(Instance *inst, Orbit *o, const LinkageParams *p, double ry, double xs,
                const char *springs);
/* Stage 3: the table of I. */
int orbit_build_integral(Instance *inst, Orbit *o);

/* t into [0, T_q): the table interval k and the local coordinate s in [0, 1). */
void orbit_locate(const Orbit *o, double t, int *k, double *s);
/* The orbit point (x, xd) at time t (periodic). */
void orbit_at(const Orbit *o, double t, double *x, double *v);
/* Shiriaev's integral at (x, xd); nonzero if x is outside the table. */
int orbit_integral(const Orbit *o, double x, double xd, double *Iv);
/* The x range of the table of I (the controller's range). */
void orbit_range(const Orbit *o, double *lo, double *hi);

/* Cubic Hermite interpolation on [0, h] at s h from values y and slopes m at both ends. */
static inline double orbit_hermite(double s, double h, double y0, double m0, double y1, double m1) {
    double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * y1 +
           (s3 - s2) * h * m1;
}

#endif
