/* A second kernel for the tests (tests/fmus/test_linkage.py): a point mass m at chi = (x, y) on two
 * springs k_x, k_y (rest at (x_r, y_r)), pushed by the input along B_chi = (b, 1), in a disc
 * of radius R. Its zero dynamics on y = r_y is a harmonic oscillator in x, Omega = k_x / m,
 * period 2 pi sqrt(m / k_x), centre x0 = x_r + b k_y (r_y - y_r) / k_x: the FMUs built on it
 * can be checked in closed form. Not a mechanism of the study; it shows what a kernel is. */
#ifndef TOY_LINKAGE_VARS_H
#define TOY_LINKAGE_VARS_H

#include <math.h>

#include "../../core/model.h"
#include "../../linkage/linkage.h"

struct LinkageParams {
    double m, kx, ky, xr, yr, b, R;
};

enum {
    VR_TOY_M = VR_FIRST, VR_TOY_KX, VR_TOY_KY, VR_TOY_XR, VR_TOY_YR, VR_TOY_B, VR_TOY_R,
    VR_LINKAGE_END
};

#define INF HUGE_VAL
#define TOY_SIN_MIN 0.02

#define LINKAGE_PARAM_VARS(STIFFNESS)                                                              \
    {"m", CAUS_PARAMETER, VAR_FIXED, 1, 0, 1e3, "kg", "mass of the point"},                        \
    {"k_x", CAUS_PARAMETER, STIFFNESS, 39.47841760435743, 0, 1e4, "N.m/rad", "spring along x"},   \
    {"k_y", CAUS_PARAMETER, STIFFNESS, 10, 0, 1e4, "N.m/rad", "spring along y"},                  \
    {"x_r", CAUS_PARAMETER, VAR_FIXED, 0, -10, 10, "m", "rest point of the springs, x"},          \
    {"y_r", CAUS_PARAMETER, VAR_FIXED, 0, -10, 10, "m", "rest point of the springs, y"},          \
    {"b", CAUS_PARAMETER, VAR_FIXED, 0.1, -10, 10, "", "x component of B_chi = (b, 1)"},           \
    {"R_disc", CAUS_PARAMETER, VAR_FIXED, 1, 1e-3, 10, "m", "radius of the workspace disc"}

#define LINKAGE_N_JOINTS 1
#define LINKAGE_JOINT_VARS                                                                         \
    {"phi", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "polar angle of the point"}

#define LINKAGE_N_MARGINS 1
#define LINKAGE_SINGULAR_MIN TOY_SIN_MIN

#define LINKAGE_N_STRUCTURE_COST 1
#define LINKAGE_STRUCTURE_COST_VARS                                                                \
    {"L_m", CAUS_PARAMETER, VAR_FIXED, 1, 0, 1e12, "", "weight on (m - 1)^2 in J2"}
#define LINKAGE_N_STRUCTURE_OUTPUTS 1
#define LINKAGE_STRUCTURE_OUTPUT_VARS                                                              \
    {"stiffness_ratio", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "", "k_y / k_x"}

#define LINKAGE_TASK_X_C 0.0
#define LINKAGE_TASK_AMPLITUDE (-0.2)
#define LINKAGE_TASK_T_R 1.0
#define LINKAGE_TASK_R_Y 0.1
#define LINKAGE_TASK_X_START (-0.2)

#define LINKAGE_NAME "toy point mass"
#define LINKAGE_DESCRIPTION "A point mass on two springs, pushed along (b, 1)."
#define LINKAGE_EFFECTOR "the point"
#define LINKAGE_ACTUATED_JOINT "the pusher"
#define LINKAGE_ACTUATOR LINKAGE_ACTUATED_JOINT " along (b, 1)"
#define LINKAGE_MASS_TEXT "m"
#define LINKAGE_STRUCTURE_COST_TEXT "L_m (m - 1)^2"
#define LINKAGE_SINGULAR_TEXT "1 - |chi|^2 / R^2"
#define LINKAGE_SINGULAR_MIN_TEXT "1 - |chi|^2 / R^2"
#define LINKAGE_SINGULAR_CAUSE "the point near the rim"
#define LINKAGE_SINGULAR_ZERO "the point on the rim"

#endif
