/* The fields of an instance (the type model.h declares opaque). Only the core's own files
 * include this: instance.c (the store, the life cycle, the integration) and log.c (the
 * messages, which read the instance's name, logger, current function and values); models
 * and the FMI glue reach an instance through model.h's and instance.h's functions. */
#ifndef CORE_INSTANCE_FIELDS_H
#define CORE_INSTANCE_FIELDS_H

#include "instance.h"
#include "stepper.h"

struct Instance {
    char *name;
    LogFn log;
    void *log_env;
    int logging_on;
    Mode mode;
    double *values; /* by value reference */
    double *out;    /* outputs are written here first and copied only if all are finite */
    void *data;     /* model-private */
    double time;
    double tolerance;
    int tolerance_defined;
    int needs_reinit; /* an input or tunable parameter changed since the last step */
    int params_dirty; /* a tunable parameter changed since the last step (retune) */
    int inputs_dirty; /* an input changed since the outputs were computed */
    int deferred_valid; /* the deferred outputs (ModelSpec.deferred_*) are up to date */
    int *out_vrs;     /* the value references of the outputs, n_out of them */
    int n_out;
    int initial_outputs_stale; /* Initialization Mode: a value was set since the initial
                                * outputs were computed (or they never were) */
    char message[512];
    int category;      /* category of the model's message (CAT_*), or -1: the context's */
    const char *function; /* the FMI function being executed (set by the glue) */
    int stop_defined;  /* stepping past stop_time is an error */
    double stop_time;
    int outputs_valid; /* the outputs were computed in this run */
    int free_running; /* no inputs, no tunable parameters: the integrator may step past a
                       * communication point (up to a defined stop time) and compute the state
                       * there separately, so the steps do not depend on the communication grid */
    Stepper *stepper; /* created once and kept across Reset */
};

#endif
