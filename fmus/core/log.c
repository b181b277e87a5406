/* The core's log categories and messages (see log.h): which call, which cause class, which
 * values could have caused it; the models' messages (inst_fail, inst_fail_as, inst_check),
 * debug logging on and off, and the advice when a call comes in the wrong mode. */
#include "log.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "instance_fields.h"

/* ---------------------------------------------------------------- logging and messages */

static const CategoryInfo CORE_CATEGORIES[CAT_MODEL] = {
    {"logStatusError", "an error of no more specific class"},
    {"badArgument", "an argument of an FMI function is invalid: a NULL pointer, a non-finite or "
                    "out-of-range time, step size or tolerance, a wrong instantiation token"},
    {"badCallSequence", "the function, or setting this variable, is not allowed in the FMU's "
                        "current state"},
    {"badValueReference", "a value reference that does not exist, or that cannot be set (an "
                          "output, the independent variable)"},
    {"badParameter", "a parameter value is refused: not finite, outside its declared range, "
                     "or it makes the model undefined (the message names it)"},
    {"badInput", "an input value is refused: not finite or outside its declared range"},
    {"domainLeft", "the trajectory leaves the domain in which the model is defined"},
    {"nonFinite", "a computed value (a derivative, an output) is not finite"},
    {"solverFailure", "the integrator failed (repeated convergence or error-test failures)"},
    {"workLimit", "a bound on the integrator's work was reached before the requested time"},
    {"unsupported", "a function or feature this FMU does not support"},
    {"outOfMemory", "memory could not be allocated"},
};

const CategoryInfo *inst_category(int id) {
    if (id >= 0 && id < CAT_MODEL) return &CORE_CATEGORIES[id];
    if (id >= CAT_MODEL && id < CAT_MODEL + MODEL.n_categories) return &MODEL.categories[id - CAT_MODEL];
    return NULL;
}

const char *category_name(int id) {
    const CategoryInfo *c = inst_category(id);
    return c ? c->name : CORE_CATEGORIES[CAT_ERROR].name;
}

/* "fmi2" or "fmi3" from the function being executed, for advice such as "call fmi3Reset" */
const char *fmi_prefix(const Instance *inst) {
    return inst->function && strncmp(inst->function, "fmi3", 4) == 0 ? "fmi3" : "fmi2";
}

void logf_(Instance *inst, Status status, const char *category, const char *fmt, ...) {
    /* errors are always logged; the rest only with debug logging on */
    if (!inst->log || (status < ST_ERROR && !inst->logging_on)) return;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    inst->log(inst->log_env, inst->name, status, category, buf);
}

/* An error of the current call, logged as "<function>: <message>" under `category`. */
static Status vfail(Instance *inst, int category, const char *fmt, va_list ap) {
    char buf[1024];
    vsnprintf(buf, sizeof buf, fmt, ap);
    logf_(inst, ST_ERROR, category_name(category), "%s: %s",
          inst->function ? inst->function : MODEL.name, buf);
    return ST_ERROR;
}

Status fail(Instance *inst, int category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vfail(inst, category, fmt, ap);
    va_end(ap);
    return ST_ERROR;
}

Status inst_error(Instance *inst, int category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vfail(inst, category, fmt, ap);
    va_end(ap);
    return ST_ERROR;
}

void inst_call(Instance *inst, const char *function) { inst->function = function; }

int inst_fail(Instance *inst, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof inst->message, fmt, ap);
    va_end(ap);
    inst->category = CAT_UNSET;
    return MODEL_ERROR;
}

int inst_fail_as(Instance *inst, int category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof inst->message, fmt, ap);
    va_end(ap);
    inst->category = inst_category(category) ? category : CAT_ERROR;
    return MODEL_ERROR;
}

int inst_check(Instance *inst, int ok, const char *fmt, ...) {
    if (ok) return MODEL_OK;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof inst->message, fmt, ap);
    va_end(ap);
    inst->category = CAT_BAD_PARAMETER;
    return MODEL_ERROR;
}

/* The category of the model's last message, or `context` if it gave none. */
int model_category(const Instance *inst, int context) {
    return inst->category == CAT_UNSET ? context : inst->category;
}

void clear_message(Instance *inst) {
    inst->message[0] = '\0';
    inst->category = CAT_UNSET;
}

/* Is `name` a whole word of `text`? */
static int names(const char *text, const char *name) {
    size_t n = strlen(name);
    for (const char *p = strstr(text, name); p; p = strstr(p + 1, name)) {
        int before = p > text && (isalnum((unsigned char)p[-1]) || p[-1] == '_');
        int after = isalnum((unsigned char)p[n]) || p[n] == '_';
        if (!before && !after) return 1;
    }
    return 0;
}

/* Which values could have caused a model failure: " (non-default values: k_b = 1000, u = 2)"
 * lists the parameters and inputs that differ from their start values and that the model's
 * message does not already name (the start values are a working design, so when one value
 * differs it is the cause). Empty when there are none. */
const char *suspects(const Instance *inst, char *buf, size_t size) {
    size_t len = 0;
    int listed = 0, more = 0;
    buf[0] = '\0';
    for (int i = 0; i < model_n_refs(); i++) {
        const VarInfo *v = model_var(i);
        if (v->causality != CAUS_PARAMETER && v->causality != CAUS_INPUT) continue;
        if (inst->values[i] == v->start || names(inst->message, v->name)) continue;
        if (listed == 6) {
            more++;
            continue;
        }
        int w = snprintf(buf + len, size - len, "%s%s = %.10g", listed ? ", " : " (non-default values: ",
                         v->name, inst->values[i]);
        if (w < 0 || (size_t)w >= size - len - 24) break;
        len += (size_t)w;
        listed++;
    }
    if (listed) snprintf(buf + len, size - len, more ? " and %d more)" : ")", more);
    return buf;
}

Status inst_set_logging(Instance *inst, int on, size_t n, const char *const categories[]) {
    if (n > 0 && !categories)
        return fail(inst, CAT_BAD_ARGUMENT, "categories is NULL with nCategories = %lu",
                    (unsigned long)n);
    for (size_t k = 0; k < n; k++) {
        int known = categories[k] && strcmp(categories[k], "logAll") == 0;
        for (int id = 0; categories[k] && !known && inst_category(id); id++)
            known = strcmp(categories[k], inst_category(id)->name) == 0;
        if (!known)
            return fail(inst, CAT_BAD_ARGUMENT, "categories[%lu] = %s%s%s is not one of the "
                        "model description's <LogCategories>", (unsigned long)k, categories[k] ? "\"" : "",
                        categories[k] ? categories[k] : "NULL", categories[k] ? "\"" : "");
    }
    inst->logging_on = on;
    return ST_OK;
}

static const char *mode_name(Mode m) {
    switch (m) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INITIALIZATION: return "Initialization Mode";
    case MODE_STEP: return "Step Mode";
    case MODE_TERMINATED: return "Terminated";
    case MODE_ERROR: return "Error";
    }
    return "?";
}

/* what may come next in each mode, in the caller's FMI version */
Status wrong_mode(Instance *inst) {
    const char *v = fmi_prefix(inst);
    char next[160];
    switch (inst->mode) {
    case MODE_INSTANTIATED:
        snprintf(next, sizeof next, "%s", strcmp(v, "fmi3") == 0
                 ? "fmi3EnterInitializationMode first"
                 : "fmi2SetupExperiment and fmi2EnterInitializationMode first");
        break;
    case MODE_INITIALIZATION: snprintf(next, sizeof next, "%sExitInitializationMode first", v); break;
    case MODE_STEP: snprintf(next, sizeof next, "%sTerminate or %sReset first", v, v); break;
    case MODE_TERMINATED:
    case MODE_ERROR: snprintf(next, sizeof next, "%sReset first", v); break;
    }
    logf_(inst, ST_ERROR, category_name(CAT_BAD_CALL_SEQUENCE), "%s is not allowed in %s (call %s)",
          inst->function ? inst->function : "this function", mode_name(inst->mode), next);
    return ST_ERROR;
}

Status inst_unsupported(Instance *inst, const char *why) {
    logf_(inst, ST_ERROR, category_name(CAT_UNSUPPORTED), "%s is not supported by %s%s%s%s",
          inst->function ? inst->function : "this function", MODEL.name, why[0] ? " (" : "", why,
          why[0] ? ")" : "");
    return ST_ERROR;
}
