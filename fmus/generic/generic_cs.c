/* The generic kernel on double complex, for complex-step derivatives.
 *
 * The elementary functions are taken to first order in the imaginary part, which is all a
 * complex step of 1e-30 sees; atan2 has no complex form in C11. */
#include "generic.h"

#include <math.h>

static double complex cs_atan2(double complex y, double complex x) {
    double yr = creal(y), xr = creal(x);
    return atan2(yr, xr) + I * ((xr * cimag(y) - yr * cimag(x)) / (xr * xr + yr * yr));
}

static double complex cs_sqrt(double complex z) {
    double r = sqrt(creal(z));
    return r + I * (cimag(z) / (2.0 * r));
}

#define MREAL double complex
#define MPOSE GenPoseCS
#define MSTATE LinkageStateCS
#define MZD LinkageZDCS
#define GF(name) gencs_##name
#define LF(name) lkcs_##name
#define M_SQRT cs_sqrt
#define M_ATAN2 cs_atan2
#define M_RE creal
#include "generic_kernel.h"
