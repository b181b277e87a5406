/* The interface a mechanism kernel implements, and what the FMUs (Mechanism, ZeroDynamics,
 * OrbitalStabilizer) and the controller's units (fmus/control) are written against.
 *
 * A linkage here is a planar mechanism with two degrees of freedom in minimal coordinates
 * chi = (x, y) (the position of an end-effector), one actuated joint and springs: its
 * minimal form
 *     M_chi(chi) chi_dd + n_chi(chi, chi_d) + G_chi(chi) = B_chi(chi) u,
 * i.e. chi_dd = f + g u, holds on a domain N of chi (every dyad within reach and away from
 * its dead points), and the virtual constraint y = r_y gives the zero dynamics
 *     alpha(x) xdd + beta(x) xd^2 + gamma(x) = 0,   tau_0 = (tau_a(x) xd^2 + tau_b(x)) / alpha(x).
 *
 * One kernel is linked into an FMU, chosen in its models/<Name>/sources.mk: the kernel's
 * sources implement the functions below under these fixed names (and LINKAGE, its counts
 * and names), and its folder holds linkage_vars.h, which the model finds on its include
 * path (LINKAGE := <folder> in sources.mk). linkage_vars.h completes struct LinkageParams
 * and gives what the FMUs' variable tables take from the kernel, as compile-time constants:
 *   VR_LINKAGE_END, LINKAGE_PARAM_VARS(STIFFNESS)   its parameters (value references
 *       VR_FIRST .. VR_LINKAGE_END - 1, STIFFNESS: VAR_FIXED or VAR_TUNABLE for the springs)
 *   LINKAGE_N_JOINTS, LINKAGE_JOINT_VARS            the joint angles (outputs)
 *   LINKAGE_N_MARGINS, LINKAGE_SINGULAR_MIN         = LINKAGE.n_margins, .singular_min
 *   LINKAGE_N_STRUCTURE_COST, LINKAGE_STRUCTURE_COST_VARS, LINKAGE_N_STRUCTURE_OUTPUTS,
 *   LINKAGE_STRUCTURE_OUTPUT_VARS                   J2's structure cost and its outputs
 *   LINKAGE_TASK_X_C, _AMPLITUDE, _T_R, _R_Y, _X_START   the default task (a working design)
 *   LINKAGE_NAME, LINKAGE_DESCRIPTION, LINKAGE_EFFECTOR, LINKAGE_ACTUATED_JOINT,
 *   LINKAGE_ACTUATOR, LINKAGE_MASS_TEXT, LINKAGE_STRUCTURE_COST_TEXT, LINKAGE_SINGULAR_TEXT,
 *   LINKAGE_SINGULAR_MIN_TEXT, LINKAGE_SINGULAR_CAUSE, LINKAGE_SINGULAR_ZERO   description texts
 * Fixed names chosen at link time rather than a struct of function pointers: an FMU's
 * variable table is a static array whose value references must be known at compile time,
 * so the kernel is a build-time choice anyway; a function the kernel lacks is then a link
 * error instead of a NULL at run time, and the calls stay direct.
 *
 * Everything is pure: functions of a parameter struct (LinkageParams, completed by the
 * kernel's own header; code written against this interface holds it by pointer, or embeds
 * it where linkage_vars.h is included), no global state, no allocation. Every evaluation
 * exists on double and on double complex (lkcs_*): the complex ones take complex
 * coordinates, for complex-step derivatives f'(x) = Im f(x + i h) / h, h = LINKAGE_CS_STEP
 * (exact to rounding); branch decisions look at real parts only.
 */
#ifndef LINKAGE_LINKAGE_H
#define LINKAGE_LINKAGE_H

#include <complex.h>

#define LINKAGE_PI 3.14159265358979323846
/* Step of the complex-step derivatives. */
#define LINKAGE_CS_STEP 1e-30
/* Bounds on the kernel's counts (LinkageInfo), for arrays in code written against it. */
#define LINKAGE_MAX_JOINTS 8
#define LINKAGE_MAX_MARGINS 8

typedef struct LinkageParams LinkageParams; /* completed by the kernel */

/* Why an evaluation failed: 0, or a kernel's code in one of these classes (LINKAGE_CLASS),
 * which lk_status_text turns into words that name the condition. */
typedef int LinkageStatus;
enum {
    LINKAGE_OK = 0,
    LINKAGE_UNREACHABLE = 0x100,    /* no pose: chi is out of reach of a dyad (+ the kernel's index) */
    LINKAGE_DEAD_POINT = 0x200,     /* a pose, but a dyad near its dead point: outside N */
    LINKAGE_ALPHA_ZERO = 0x300,     /* alpha = 0 (g_y = 0): the input cannot act on y */
    LINKAGE_NO_EQUILIBRIUM = 0x400  /* no x0 with gamma(x0) = 0 near the guess */
};
#define LINKAGE_CLASS(status) ((status) & ~0xff)
/* The kinematics fail: the evaluation filled nothing. Other failures still fill it. */
#define LINKAGE_NO_POSE(status) (LINKAGE_CLASS(status) == LINKAGE_UNREACHABLE)

/* One condition of the domain N, for messages: "dyad A-C-D" and "|sin q2|". */
typedef struct {
    const char *part;    /* the part of the linkage it concerns */
    const char *measure; /* what its margin measures */
} LinkageCondition;

/* What the kernel is: its counts and the names of its conditions. */
typedef struct {
    const char *name;          /* "five-bar linkage A-C-D-E-B" */
    int n_joints;              /* joint angles in LinkageState.q (<= LINKAGE_MAX_JOINTS) */
    int n_margins;             /* domain margins of lk_margins (<= LINKAGE_MAX_MARGINS) */
    int n_singular;            /* conditions of lk_singular_margin */
    const LinkageCondition *singular; /* [n_singular] */
    double singular_min;       /* below this lk_singular_margin the minimal form is left */
} LinkageInfo;

extern const LinkageInfo LINKAGE;

/* The pose and the minimal form at (chi, chi_d). */
typedef struct {
    double q[LINKAGE_MAX_JOINTS]; /* joint angles of the pose (LINKAGE.n_joints) */
    double M[2][2];  /* M_chi */
    double n[2];     /* n_chi = C_chi chi_d */
    double G[2];     /* G_chi */
    double B[2];     /* B_chi */
    double f[2], g[2]; /* chi_dd = f + g u */
    double kinetic, potential;
} LinkageState;

typedef struct {
    double complex q[LINKAGE_MAX_JOINTS];
    double complex M[2][2], n[2], G[2], B[2], f[2], g[2];
    double complex kinetic, potential;
} LinkageStateCS;

/* The zero dynamics of y = r_y at x. */
typedef struct {
    double alpha, beta, gamma;
    double tau_a, tau_b; /* tau_0 = (tau_a xd^2 + tau_b) / alpha */
} LinkageZD;

typedef struct {
    double complex alpha, beta, gamma, tau_a, tau_b;
} LinkageZDCS;

/* ------------------------------------------------------------------ parameters */

/* Fill p from an FMU's values (indexed by value reference: the kernel's parameters are at
 * the value references of its linkage_vars.h, from VR_FIRST). */
void lk_params_from_values(const double *values, LinkageParams *p);
/* Total moving mass. */
double lk_mass(const LinkageParams *p);
/* The structure cost of ZeroDynamics' J2: j1 plus the penalty on the structure parameters
 * in values, with cost = the values of LINKAGE_STRUCTURE_COST_VARS (in their order). */
double lk_structure_cost(double j1, const double *values, const double *cost);
/* The values of LINKAGE_STRUCTURE_OUTPUT_VARS (in their order), e.g. link masses. */
void lk_structure_outputs(const LinkageParams *p, double *out);

/* ------------------------------------------------------------------ kinematics, dynamics */

/* Inverse kinematics of chi and the minimal form at chi_d. LINKAGE_NO_POSE: s is not
 * filled; LINKAGE_DEAD_POINT: it is (the minimal form is still defined, ill-conditioned). */
LinkageStatus lk_state(const LinkageParams *p, const double chi[2], const double chid[2],
                       LinkageState *s);
LinkageStatus lkcs_state(const LinkageParams *p, const double complex chi[2],
                         const double complex chid[2], LinkageStateCS *s);

/* ------------------------------------------------------------------ zero dynamics */

/* alpha, beta, gamma, tau_a, tau_b at x on y = ry. LINKAGE_NO_POSE: zd is not filled. */
LinkageStatus lk_zd(const LinkageParams *p, double x, double ry, LinkageZD *zd);
LinkageStatus lkcs_zd(const LinkageParams *p, double complex x, double ry, LinkageZDCS *zd);
/* The centre: x0 with gamma(x0) = 0 (Newton from x_guess, slopes by complex step) and
 * Omega = d/dx (gamma/alpha) there; without springs every x is one (x0 = x_guess, Omega = 0). */
LinkageStatus lk_center(const LinkageParams *p, double x_guess, double ry, double *x0,
                        double *Omega);

/* ------------------------------------------------------------------ the domain N */

/* LINKAGE.n_margins distances to the border of N at chi, positive inside and continuous
 * across the border (root functions), e.g. one per dyad out of reach and one per dead point. */
void lk_margins(const LinkageParams *p, const double chi[2], double *g);
/* The condition margin i stands for (a LinkageStatus). */
LinkageStatus lk_margin_status(int i);
/* How far the pose at chi is from the nearest dead point, on the scale of
 * LINKAGE.singular_min (negative out of reach); *which (may be NULL) is the condition, an
 * index into LINKAGE.singular. */
double lk_singular_margin(const LinkageParams *p, const double chi[2], int *which);
/* What a status means, in words that name the condition. */
const char *lk_status_text(LinkageStatus status);

#endif
