/* The mechanism parameters every FMU shares: value references 1 .. VR_MECH_END - 1, with
 * the SPEC defaults, one entry per field of MechParams. */
#ifndef MODELS_MECHANISM_PARAMS_H
#define MODELS_MECHANISM_PARAMS_H

#include <math.h>

#include "../core/model.h"
#include "../mechanism/mechanism.h"

enum {
    VR_TIME = 0,
    VR_K_B, VR_K_T, VR_DELTA_B, VR_DELTA_T,
    VR_A_X, VR_A_Y, VR_B_X, VR_B_Y,
    VR_L1, VR_L2, VR_L3, VR_L4,
    VR_M1, VR_M2, VR_M3_REF, VR_M4_REF,
    VR_JC1, VR_JC2, VR_JC3_REF, VR_JC4_REF,
    VR_DELTA_REF, VR_THETA4_REST, VR_Q4_REST,
    VR_MECH_END
};

#define INF HUGE_VAL

/* STIFFNESS is VAR_FIXED or VAR_TUNABLE: the plant lets k_b, k_t change between steps. */
#define MECH_PARAM_VARS(STIFFNESS)                                                                        \
    {"time", CAUS_INDEPENDENT, VAR_CONTINUOUS, 0, -INF, INF, "s", "simulation time"},                     \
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

/* Fill p from the parameter values. */
void mech_params_from_values(const double *values, MechParams *p);

#endif
