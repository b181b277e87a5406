/* The phase of a state: projection onto the orbit. */
#ifndef CONTROL_PROJECTION_H
#define CONTROL_PROJECTION_H

#include "orbit.h"

/* The orbit point nearest to (x, xd) in the normalized coordinates (x/Delta_1, xd/Delta_2) of
 * the paper's distance d: first the nearest of the ORBIT_N table nodes, then a golden-section
 * search of the squared normalized distance over the two neighbouring intervals on the cubic
 * Hermite interpolant of the orbit. Returns the time s in [0, T_q) of that point; *dist is
 * d((x, xd), Gamma_x). */
double project(const Orbit *o, double x, double xd, double *dist);

#endif
