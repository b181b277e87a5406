/* The core's messages, shared by instance.c and log.c: every error of an FMI call is logged
 * as "<function>: <message>" under the log category of its cause class, with the values that
 * could have caused it (suspects). The public part (inst_error, inst_call, inst_category,
 * inst_set_logging, inst_unsupported; inst_fail, inst_fail_as, inst_check for the models) is
 * declared in instance.h and model.h; these are the core's own. */
#ifndef CORE_LOG_H
#define CORE_LOG_H

#include <stddef.h>

#include "instance.h"

/* the model gave no category with its message: the call's context decides */
#define CAT_UNSET (-1)

/* The category's FMI name (logStatusError for an unknown id). */
const char *category_name(int id);
/* "fmi2" or "fmi3" from the function being executed, for advice such as "call fmi3Reset" */
const char *fmi_prefix(const Instance *inst);
/* Log a message (errors always; the rest only with debug logging on). */
void logf_(Instance *inst, Status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* An error of the current call, logged as "<function>: <message>" under `category`. */
Status fail(Instance *inst, int category, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* The category of the model's last message, or `context` if it gave none. */
int model_category(const Instance *inst, int context);
void clear_message(Instance *inst);
/* " (non-default values: k_b = 1000, u = 2)": the parameters and inputs that could have
 * caused a model failure, in buf (empty when there are none). */
const char *suspects(const Instance *inst, char *buf, size_t size);
/* The function being executed is not allowed in the instance's mode: logs what may come
 * next, in the caller's FMI version, and returns ST_ERROR. */
Status wrong_mode(Instance *inst);

#endif
