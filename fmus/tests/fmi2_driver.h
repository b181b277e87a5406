/* What the raw C FMI 2 drivers (fmu_loop.c, stabilizer_loop.c, zd_designs.c) share: a logger
 * that counts errors and symbol loading; value references and the loader: driver_common.h. */
#ifndef FMUS_TESTS_FMI2_DRIVER_H
#define FMUS_TESTS_FMI2_DRIVER_H

#include "driver_common.h"
#include "fmi2Functions.h"

/* env points to an int that counts the messages of status Error or worse */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)name, (void)category, (void)message;
    int *errors = env;
    if (status >= fmi2Error && errors) (*errors)++;
}

#define LOAD(sym) fmi2##sym##TYPE *sym = (fmi2##sym##TYPE *)dyn_sym(lib, "fmi2" #sym)

#endif
