/* Brent's method for the minimum of a smooth function of one variable on [a, b]
 * (golden section with parabolic steps; R. P. Brent, Algorithms for Minimization without
 * Derivatives, 1973, ch. 5). No allocation, no state: safe in many instances at once. */
#ifndef CORE_MINIMIZE1D_H
#define CORE_MINIMIZE1D_H

typedef double (*ScalarFn)(void *ctx, double x);

/* The x in [a, b] where f is smallest, to within tol (absolute) in x; *fmin = f(x). At most
 * max_evals evaluations of f. For a function falling towards an end of [a, b] the result
 * comes within tol of that end: callers that need the end values exactly compare them. */
double minimize1d(ScalarFn f, void *ctx, double a, double b, double tol, int max_evals,
                  double *fmin);

#endif
