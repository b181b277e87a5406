/* The FMI-version-neutral part of an FMU instance: the variable store, the life-cycle state
 * machine and the CVODE stepper. fmi2_glue.c and fmi3_glue.c translate to and from it. */
#ifndef CORE_INSTANCE_H
#define CORE_INSTANCE_H

#include "model.h"

typedef enum { ST_OK = 0, ST_WARNING, ST_DISCARD, ST_ERROR, ST_FATAL } Status;

typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEP,
    MODE_TERMINATED,
    MODE_ERROR
} Mode;

/* logger(env, instance_name, status, category, message) */
typedef void (*LogFn)(void *env, const char *instance_name, Status status, const char *category,
                      const char *message);

Instance *inst_new(const char *instance_name, const char *token, LogFn log, void *log_env,
                   int logging_on);
void inst_free(Instance *inst);
Status inst_reset(Instance *inst);
void inst_set_logging(Instance *inst, int on);

Status inst_setup(Instance *inst, int tolerance_defined, double tolerance, double t_start,
                  int stop_defined, double t_stop);
Status inst_enter_initialization(Instance *inst);
Status inst_exit_initialization(Instance *inst);
Status inst_terminate(Instance *inst);

Status inst_get_real(Instance *inst, const unsigned *vr, size_t n, double *value);
Status inst_set_real(Instance *inst, const unsigned *vr, size_t n, const double *value);
Status inst_do_step(Instance *inst, double t, double h);

/* A call the model does not support: logs and returns ST_ERROR. */
Status inst_unsupported(Instance *inst, const char *function);
double inst_time(const Instance *inst);
Mode inst_mode(const Instance *inst);

#endif
