/* What the raw C FMI 2 drivers (fmu_loop.c, stabilizer_loop.c) share: a logger that counts
 * errors, symbol loading, and value references read from the model description. */
#ifndef FMUS_TESTS_FMI2_DRIVER_H
#define FMUS_TESTS_FMI2_DRIVER_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* env points to an int that counts the messages of status Error or worse */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)name, (void)category, (void)message;
    int *errors = env;
    if (status >= fmi2Error && errors) (*errors)++;
}

#define LOAD(sym) fmi2##sym##TYPE *sym = (fmi2##sym##TYPE *)dlsym(lib, "fmi2" #sym)

/* the value reference of a variable, from the model description; exits if there is none */
static fmi2ValueReference vref(const char *dir, const char *name) {
    char md[4096], key[256], line[4096];
    snprintf(md, sizeof md, "%s/modelDescription.xml", dir);
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    FILE *f = fopen(md, "r");
    fmi2ValueReference vr = 0;
    while (f && fgets(line, sizeof line, f)) {
        char *p = strstr(line, key);
        if (p) vr = (fmi2ValueReference)strtoul(p + strlen(key), NULL, 10);
    }
    if (f) fclose(f);
    if (!vr) {
        fprintf(stderr, "no variable %s\n", name);
        exit(1);
    }
    return vr;
}

#endif
