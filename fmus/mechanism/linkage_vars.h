/* What the FMUs' variable tables take from the five-bar kernel (fmus/linkage/linkage.h says
 * what every kernel's linkage_vars.h defines): the mechanism parameters (value references
 * VR_FIRST .. VR_LINKAGE_END - 1, with the defaults of docs/case_study.md sec. 1-3, one entry
 * per field of MechParams), the joint angles, the structure cost of J2 and its mass outputs,
 * the default task (a working design: the reference stroke of the paper) and the texts of the
 * descriptions.
 * Included by a model's model.c, which finds it on its include path (LINKAGE := mechanism in
 * models/<Name>/sources.mk). */
#ifndef MECHANISM_LINKAGE_VARS_H
#define MECHANISM_LINKAGE_VARS_H

#include <math.h>

#include "../core/model.h"
#include "mechanism.h"

enum {
    VR_K_B = VR_FIRST, VR_K_T, VR_DELTA_B, VR_DELTA_T,
    VR_A_X, VR_A_Y, VR_B_X, VR_B_Y,
    VR_L1, VR_L2, VR_L3, VR_L4,
    VR_M1, VR_M2, VR_M3_REF, VR_M4_REF,
    VR_JC1, VR_JC2, VR_JC3_REF, VR_JC4_REF,
    VR_DELTA_REF, VR_THETA4_REST, VR_Q4_REST,
    VR_LINKAGE_END
};

#define INF HUGE_VAL

/* STIFFNESS is VAR_FIXED or VAR_TUNABLE: the plant lets k_b, k_t change between steps. */
#define LINKAGE_PARAM_VARS(STIFFNESS)                                                                     \
    {"k_b", CAUS_PARAMETER, STIFFNESS, 0.1283, 0, 1e3, "N.m/rad",                                          \
     "bottom spring: torsional stiffness between link 4 and the frame, on the absolute angle th4 at B"},   \
    {"k_t", CAUS_PARAMETER, STIFFNESS, 0, 0, 1e3, "N.m/rad",                                               \
     "top spring: torsional stiffness between links 3 and 4, on the joint angle q4 at E"},                \
    {"delta_b", CAUS_PARAMETER, VAR_FIXED, 0.02, 1e-4, 1, "m",                                           \
     "depth of link 4 (bottom); its mass and inertia scale with delta_b / delta_ref"},                    \
    {"delta_t", CAUS_PARAMETER, VAR_FIXED, 0.02, 1e-4, 1, "m",                                           \
     "depth of link 3 (top); its mass and inertia scale with delta_t / delta_ref"},                       \
    {"A_x", CAUS_PARAMETER, VAR_FIXED, -0.19, -10, 10, "m", "ground pivot A of the actuated link 1, x"},\
    {"A_y", CAUS_PARAMETER, VAR_FIXED, 0.15, -10, 10, "m", "ground pivot A of the actuated link 1, y"}, \
    {"B_x", CAUS_PARAMETER, VAR_FIXED, 0, -10, 10, "m", "ground pivot B of link 4, x"},                 \
    {"B_y", CAUS_PARAMETER, VAR_FIXED, 0, -10, 10, "m", "ground pivot B of link 4, y"},                 \
    {"l_1", CAUS_PARAMETER, VAR_FIXED, 0.080, 1e-4, 10, "m", "length of link 1 (crank, A-C)"},           \
    {"l_2", CAUS_PARAMETER, VAR_FIXED, 0.235, 1e-4, 10, "m", "length of link 2 (coupler, C-D)"},         \
    {"l_3", CAUS_PARAMETER, VAR_FIXED, 0.052, 1e-4, 10, "m", "length of link 3 (top, D-E)"},             \
    {"l_4", CAUS_PARAMETER, VAR_FIXED, 0.135, 1e-4, 10, "m", "length of link 4 (bottom, E-B)"},          \
    {"m_1", CAUS_PARAMETER, VAR_FIXED, 0.071, 0, 1e3, "kg", "mass of link 1"},                            \
    {"m_2", CAUS_PARAMETER, VAR_FIXED, 0.195, 0, 1e3, "kg", "mass of link 2"},                            \
    {"m_3_ref", CAUS_PARAMETER, VAR_FIXED, 0.049, 0, 1e3, "kg", "mass of link 3 at depth delta_ref"},     \
    {"m_4_ref", CAUS_PARAMETER, VAR_FIXED, 0.115, 0, 1e3, "kg", "mass of link 4 at depth delta_ref"},     \
    {"Jc_1", CAUS_PARAMETER, VAR_FIXED, 0.188e-3, 0, 1e2, "kg.m2", "inertia of link 1 about its centre of mass (the midpoint)"}, \
    {"Jc_2", CAUS_PARAMETER, VAR_FIXED, 1.041e-3, 0, 1e2, "kg.m2", "inertia of link 2 about its centre of mass"},              \
    {"Jc_3_ref", CAUS_PARAMETER, VAR_FIXED, 0.035e-3, 0, 1e2, "kg.m2", "inertia of link 3 about its centre of mass at depth delta_ref"}, \
    {"Jc_4_ref", CAUS_PARAMETER, VAR_FIXED, 0.767e-3, 0, 1e2, "kg.m2", "inertia of link 4 about its centre of mass at depth delta_ref"}, \
    {"delta_ref", CAUS_PARAMETER, VAR_FIXED, 0.02, 1e-4, 1, "m", "depth at which m_3_ref, m_4_ref, Jc_3_ref, Jc_4_ref hold"},          \
    {"theta4_rest", CAUS_PARAMETER, VAR_FIXED, -1.7122506063179996, -6.283185307179586, 6.283185307179586, "rad",                      \
     "rest angle of the bottom spring (absolute angle th4 of link 4; unloaded at the stroke centre)"},     \
    {"q4_rest", CAUS_PARAMETER, VAR_FIXED, -0.7929773792348672, -6.283185307179586, 6.283185307179586, "rad",                          \
     "rest angle of the top spring (joint angle q4 at E; unloaded at the stroke centre)"}

/* The joint angles of LinkageState.q, as outputs (LINKAGE_N_JOINTS of them). */
#define LINKAGE_N_JOINTS MECH_N_JOINTS
#define LINKAGE_JOINT_VARS                                                                              \
    {"q1", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "absolute angle of link 1 (actuated)"},    \
    {"q2", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 2 relative to link 1"},     \
    {"q3", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 3 relative to link 2"},     \
    {"q4", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "rad", "angle of link 4 relative to link 3"}

/* The domain margins (lk_margins): the root functions of a model that integrates chi. */
#define LINKAGE_N_MARGINS MECH_N_MARGINS
/* The smallest allowed lk_singular_margin (LINKAGE.singular_min, as a constant). */
#define LINKAGE_SINGULAR_MIN MECH_SIN_MIN

/* J2's structure cost (lk_structure_cost) takes these parameters, in this order. */
#define LINKAGE_N_STRUCTURE_COST 3
#define LINKAGE_STRUCTURE_COST_VARS                                                                     \
    {"L_b", CAUS_PARAMETER, VAR_FIXED, 200, 0, 1e12, "1/m2", "mass penalty weight on (delta_b - delta_min)^2 in J2"}, \
    {"L_t", CAUS_PARAMETER, VAR_FIXED, 200, 0, 1e12, "1/m2", "mass penalty weight on (delta_t - delta_min)^2 in J2"}, \
    {"delta_min", CAUS_PARAMETER, VAR_FIXED, 0.01, 0, 1, "m", "depth at which the mass penalty of J2 vanishes"}
/* ... and lk_structure_outputs fills these, in this order. */
#define LINKAGE_N_STRUCTURE_OUTPUTS 2
#define LINKAGE_STRUCTURE_OUTPUT_VARS                                                                   \
    {"m3", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "mass of link 3 at depth delta_t"},         \
    {"m4", CAUS_OUTPUT, VAR_CONTINUOUS, 0, -INF, INF, "kg", "mass of link 4 at depth delta_b"}

/* The default task, a working design in this linkage's workspace: the reference stroke
 * r_x = x_c + A cos(2 pi t / T_r) on y = r_y (the paper's), which starts at x_c + A. */
#define LINKAGE_TASK_X_C (-0.0125)
#define LINKAGE_TASK_AMPLITUDE (-0.011)
#define LINKAGE_TASK_T_R 0.4579
#define LINKAGE_TASK_R_Y 0.175
#define LINKAGE_TASK_X_START (-0.0235)

/* Texts of the model and variable descriptions. */
#define LINKAGE_NAME "five-bar mechanism"
#define LINKAGE_DESCRIPTION                                                                             \
    "Five-bar linkage A-C-D-E-B with torsional springs (k_b on link 4 at B, k_t at joint E), "         \
    "end-effector D, torque u on joint 1; minimal coordinates (x, y) of D, no gravity, no damping."
#define LINKAGE_EFFECTOR "joint D"         /* the point chi = (x, y) */
#define LINKAGE_ACTUATED_JOINT "joint 1"   /* the one input's joint */
#define LINKAGE_ACTUATOR LINKAGE_ACTUATED_JOINT " at A"
#define LINKAGE_MASS_TEXT "m1 + m2 + m3 + m4"
#define LINKAGE_STRUCTURE_COST_TEXT "delta' L delta, delta = (delta_b, delta_t) - delta_min"
#define LINKAGE_SINGULAR_TEXT "min(|sin q2|, |sin q4|)"
#define LINKAGE_SINGULAR_MIN_TEXT "|sin q2| or |sin q4|"
#define LINKAGE_SINGULAR_CAUSE "a dyad near its dead point"
#define LINKAGE_SINGULAR_ZERO "a dyad at its dead point"

#endif
