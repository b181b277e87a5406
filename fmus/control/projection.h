/* The phase of a state: projection onto the orbit. */
#ifndef CONTROL_PROJECTION_H
#define CONTROL_PROJECTION_H

#include "orbit.h"

/* The orbit point nearest to (x, xd) in the normalized coordinates (x/Delta_1, xd/Delta_2) of
 * the paper's distance d: first the nearest of the ORBIT_N table nodes (exactly the node a
 * scan of the whole table finds; *node, if not NULL, is where the search starts, e.g. the
 * node of the last state, and returns the node found), then the minimum of the squared
 * normalized distance next to it on the cubic Hermite interpolant of the orbit: by Newton's
 * method on the interpolant's derivatives, or, built with -DPROJECTION_GOLDEN (the reference
 * path), by the golden-section search of 60 steps over the two neighbouring intervals of
 * the controller's first implementation. Returns the time s in [0, T_q) of that point;
 * *dist is d((x, xd), Gamma_x). */
double project(const Orbit *o, double x, double xd, int *node, double *dist);

#endif
