/* The five-bar case study (A-C-D-E-B, end-effector D) in minimal coordinates chi = (x, y):
 * one implementation of the linkage interface (fmus/linkage/linkage.h).
 *
 * Pure functions on a parameter struct: no globals, no allocation, so any number of FMU
 * instances can share them. The equations are those of docs/case_study.md sec. 1-5:
 * inverse kinematics by two dyads, the open-chain inertia cut at B, springs on th4 (k_b)
 * and on q4 (k_t), the minimal form M_chi chi_dd + n_chi + G_chi = B_chi u, its
 * input-output linearisation and the zero dynamics alpha xdd + beta xd^2 + gamma = 0.
 *
 * Every routine exists twice, generated from mechanism_kernel.h: on double (mech_*, lk_*)
 * and on double complex (mechcs_*, lkcs_*), the latter for complex-step derivatives with
 * respect to the configuration (exact to rounding, used for Omega and the controller's
 * transverse terms). The lk_* functions are the interface; mech_* give the five-bar's own
 * pose (link angles, joints C and E, J_theta) and rates, for the tests (mechanism_probe).
 */
#ifndef MECHANISM_H
#define MECHANISM_H

#include <complex.h>

#include "../linkage/linkage.h"

/* Below this |sin q2| or |sin q4| a dyad is treated as singular: the minimal form is left. */
#define MECH_SIN_MIN 0.02
#define MECH_PI LINKAGE_PI
#define MECH_N_JOINTS 4
#define MECH_N_MARGINS 4

/* The conditions, as LinkageStatus codes of their class (linkage.h). */
typedef LinkageStatus MechStatus;
enum {
    MECH_OK = LINKAGE_OK,
    MECH_IK_DYAD1 = LINKAGE_UNREACHABLE,      /* |D - A| not reachable by links 1 and 2 */
    MECH_IK_DYAD2 = LINKAGE_UNREACHABLE + 1,  /* |B - D| not reachable by links 3 and 4 */
    MECH_SINGULAR_Q2 = LINKAGE_DEAD_POINT,    /* |sin q2| < MECH_SIN_MIN: dyad A-C-D near a dead point */
    MECH_SINGULAR_Q4 = LINKAGE_DEAD_POINT + 1, /* |sin q4| < MECH_SIN_MIN: dyad B-E-D near a dead point */
    MECH_ALPHA_ZERO = LINKAGE_ALPHA_ZERO,     /* alpha = 0, i.e. g_y = 0: the input cannot act on y */
    MECH_NO_EQUILIBRIUM = LINKAGE_NO_EQUILIBRIUM /* Newton found no x0 with gamma(x0) = 0 near the guess */
};

typedef struct LinkageParams MechParams;
struct LinkageParams {
    /* geometry and inertia (links 3 and 4 given at depth delta_ref) */
    double A[2], B[2];
    double l[4];
    double m_ref[4];
    double Jc_ref[4];
    double delta_ref;
    /* design */
    double k_b, k_t, delta_b, delta_t;
    double theta4_rest, q4_rest;
    /* derived by mech_params_update */
    double m[4], Jc[4];
    double c[4][4]; /* M_th[j][k] = c[j][k] cos(th_j - th_k) */
    double cos_theta4_rest, sin_theta4_rest, cos_q4_rest, sin_q4_rest;
    double inv_l[4]; /* 1 / l */
};

/* The defaults of docs/case_study.md sec. 1-3: Table 1 of the paper, the calibrated pivots and
 * rest angles. */
void mech_params_default(MechParams *p);
/* Recompute m, Jc and c after changing any field above. */
void mech_params_update(MechParams *p);

/* The interface (linkage.h) as the five-bar implements it:
 *   lk_margins   MECH_N_MARGINS margins: sin q2, sin q4 up to sign (negative when a dyad
 *                cannot reach: the inverse kinematics fails) and |sin q2| - MECH_SIN_MIN,
 *                |sin q4| - MECH_SIN_MIN (dead points, negative beyond reach too), in closed
 *                form from the distances |D - A| and |B - D|
 *   lk_singular_margin   min(sin q2, sin q4) (the first two margins): which = 0 dyad A-C-D,
 *                1 dyad B-E-D
 *   lk_state     mech_pose and mech_dynamics; q = (q1, q2, q3, q4)
 *   lk_zd        the zero dynamics from the first column of M_chi, n_chi at chi_d = e1, G_chi
 *                and B_chi directly (about three times cheaper than lk_state)
 *   lk_center    Newton on gamma from x_guess; with no spring (k_b = k_t = 0) every x is
 *                an equilibrium: x0 = x_guess, Omega = 0 */

typedef struct {
    double th[4], q[4];
    double cos_th[4], sin_th[4];
    double C[2], E[2];
    double Jth[4][2];   /* d th / d chi: rows 0-1 = K1^-1, rows 2-3 = K2^-1 */
    double K1inv[2][2], K2inv[2][2];
    double sin_q2, sin_q4;
} MechPose;

/* The minimal form (the interface's LinkageState: q, M_chi, n_chi, G_chi, B_chi, f, g, the
 * energies) and the five-bar's rates. */
typedef struct {
    LinkageState s;
    double thd[4];    /* absolute link rates */
    double omega_q[4];
} MechDynamics;

/* Inverse kinematics; MECH_IK_* on failure, MECH_SINGULAR_* if a dyad is near singular
 * (the pose is then still filled). */
MechStatus mech_pose(const MechParams *p, const double chi[2], MechPose *pose);
void mech_dynamics(const MechParams *p, const MechPose *pose, const double chid[2],
                   MechDynamics *dyn);
/* alpha alone (the input's authority on y, for the root function of g_y = 0). */
MechStatus mech_alpha(const MechParams *p, double x, double ry, double *alpha);

/* Complex-step versions: same equations, complex configuration and rates. */
typedef struct {
    double complex th[4], q[4];
    double complex cos_th[4], sin_th[4];
    double complex C[2], E[2];
    double complex Jth[4][2];
    double complex K1inv[2][2], K2inv[2][2];
    double complex sin_q2, sin_q4;
} MechPoseCS;

typedef struct {
    LinkageStateCS s;
    double complex thd[4], omega_q[4];
} MechDynamicsCS;

MechStatus mechcs_pose(const MechParams *p, const double complex chi[2], MechPoseCS *pose);
void mechcs_dynamics(const MechParams *p, const MechPoseCS *pose, const double complex chid[2],
                     MechDynamicsCS *dyn);
MechStatus mechcs_alpha(const MechParams *p, double complex x, double ry, double complex *alpha);

#endif
