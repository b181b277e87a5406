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

/* function: the FMI function that instantiates ("fmi2Instantiate", ...), for its messages.
 * A NULL or blank instance name or a NULL or wrong token is refused (logged, NULL). */
Instance *inst_new(const char *function, const char *instance_name, const char *token, LogFn log,
                   void *log_env, int logging_on);
void inst_free(Instance *inst);
Status inst_reset(Instance *inst);
/* Debug logging on or off, for all categories (n = 0) or the n named ones, each of which
 * must be one of the model description's <LogCategories>. */
Status inst_set_logging(Instance *inst, int on, size_t n, const char *const categories[]);

/* The glue names the FMI function it is executing before calling into the instance: every
 * message of the call starts with it ("fmi3DoStep: ..."), and the advice in messages uses
 * the same FMI version's names. */
void inst_call(Instance *inst, const char *function);
/* An error found by the glue itself (printf format), logged under `category` (CAT_*). */
Status inst_error(Instance *inst, int category, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The log categories, core and model, by id: name and description (NULL past the end). */
const CategoryInfo *inst_category(int id);

/* stop_defined: stepping past t_stop is then an error (FMI 2 and FMI 3 require it). */
Status inst_setup(Instance *inst, int tolerance_defined, double tolerance, double t_start,
                  int stop_defined, double t_stop);
Status inst_enter_initialization(Instance *inst);
Status inst_exit_initialization(Instance *inst);
Status inst_terminate(Instance *inst);

Status inst_get_real(Instance *inst, const unsigned *vr, size_t n, double *value);
Status inst_set_real(Instance *inst, const unsigned *vr, size_t n, const double *value);
Status inst_do_step(Instance *inst, double t, double h);

/* The function being executed (inst_call) is not supported: logs "<function> is not
 * supported by <model> (<why>)" and returns ST_ERROR; why may be "". */
Status inst_unsupported(Instance *inst, const char *why);
double inst_time(const Instance *inst);
Mode inst_mode(const Instance *inst);

#endif
