/* The orbital stabilizer's units (Tilli et al. Sec. 4; Shiriaev, Perram, Canudas-de-Wit 2005),
 * each written against the linkage interface (fmus/linkage/linkage.h) and integrating
 * through core's stepper (core/stepper.h):
 *   orbit.h       the zero-dynamics orbit: period, turning point, ranges, the tables of the
 *                 orbit in time and of Shiriaev's integral I in x
 *   transverse.h  the transverse linearization along the orbit: A(t), B(t), the g~ terms
 *   riccati.h     the periodic Riccati equation by backward passes; the closed-loop monodromy
 *                 matrix and its Floquet multipliers
 *   linalg3.h     3x3 helpers: the symmetric storage, eigenvalues
 *   projection.h  the phase: the orbit point nearest to a state
 *   law.h         the control law at a measured state, and its prediction a delay ahead
 * A unit reports a failure as the FMU does (inst_fail_as) and returns MODEL_ERROR; the
 * categories below are the model's own (ModelSpec.categories, in this order). */
#ifndef CONTROL_CONTROL_H
#define CONTROL_CONTROL_H

#include "../core/model.h"

enum {
    CAT_NO_ORBIT = CAT_MODEL,  /* noOrbit */
    CAT_RICCATI,               /* riccatiFailure */
    CAT_CONTROLLER_RANGE,      /* controllerRange */
    CONTROL_N_CATEGORIES = 3
};

/* Every problem (the orbit and the table of I: 2 states, a Riccati pass: 6, the monodromy
 * matrix: 9) is integrated by CVODE Adams with fixed-point iteration, with SUNDIALS' own loop
 * to each output time, as a vector of CONTROL_N_VECTOR entries: CVODE's error norm is an RMS
 * over the vector, so this keeps the step control of the controller's first implementation,
 * which shared one CVODE memory of that length between the problems, and with it its numbers
 * bit for bit (stepper.h: n_vector). Each problem at its own length n would tighten its
 * tolerance by sqrt(9 / n) and move the numbers (measured on four designs): T_q by up to
 * 4e-12, the Floquet multipliers by 2e-9, P(s) by up to 3e-7 and u by 4e-9 relative. */
#define CONTROL_N_VECTOR 9
#define CONTROL_MAX_STEPS 50000L /* internal steps per integrator call */

#endif
