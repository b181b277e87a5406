/* The mechanism on double complex, for complex-step derivatives.
 *
 * The elementary functions are taken to first order in the imaginary part, which is all a
 * complex step of 1e-30 sees; atan2 and acos have no usable complex form in C11. */
#include "mechanism.h"

#include <math.h>

static double complex cs_atan2(double complex y, double complex x) {
    double yr = creal(y), xr = creal(x);
    return atan2(yr, xr) + I * ((xr * cimag(y) - yr * cimag(x)) / (xr * xr + yr * yr));
}

static double complex cs_acos(double complex z) {
    double zr = creal(z);
    return acos(zr) - I * (cimag(z) / sqrt(1.0 - zr * zr));
}

static double complex cs_cos(double complex z) {
    return cos(creal(z)) - I * (sin(creal(z)) * cimag(z));
}

static double complex cs_sin(double complex z) {
    return sin(creal(z)) + I * (cos(creal(z)) * cimag(z));
}

static double complex cs_sqrt(double complex z) {
    double r = sqrt(creal(z));
    return r + I * (cimag(z) / (2.0 * r));
}

#define MREAL double complex
#define MPOSE MechPoseCS
#define MDYN MechDynamicsCS
#define MZD MechZDCS
#define MF(name) mechcs_##name
#define M_COS cs_cos
#define M_SIN cs_sin
#define M_SQRT cs_sqrt
#define M_ATAN2 cs_atan2
#define M_ACOS cs_acos
#define M_RE creal
#include "mechanism_kernel.h"
