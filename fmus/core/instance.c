/* Variable store, life cycle and the CVODE stepper shared by every FMU (see instance.h). */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stepper.h"

/* An upper bound on CVODE's internal steps per communication step: a failing design must
 * end in an error, never in a hang. */
#define MAX_INTERNAL_STEPS 200000L
/* ... and on its right-hand-side evaluations (about a second of work) */
#define MAX_RHS_EVALS 2000000L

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
    double stop_time; /* of the experiment; +inf if the importer did not define one */
    int free_running; /* no inputs, no tunable parameters: the integrator may step past a
                       * communication point (up to stop_time) and interpolate there */
    int needs_reinit; /* an input or tunable parameter changed since the last step */
    int inputs_dirty; /* an input changed since the outputs were computed */
    int initial_outputs_stale; /* Initialization Mode: a value was set since the initial
                                * outputs were computed (or they never were) */
    char message[512];
    Stepper *stepper; /* created once and kept across Reset */
};

/* ---------------------------------------------------------------- logging and messages */

static void logf_(Instance *inst, Status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void logf_(Instance *inst, Status status, const char *category, const char *fmt, ...) {
    /* errors are always logged; the rest only with debug logging on */
    if (!inst->log || (status < ST_ERROR && !inst->logging_on)) return;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    inst->log(inst->log_env, inst->name, status, category, buf);
}

static Status fail(Instance *inst, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static Status fail(Instance *inst, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    logf_(inst, ST_ERROR, "logStatusError", "%s", buf);
    return ST_ERROR;
}

int inst_fail(Instance *inst, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof inst->message, fmt, ap);
    va_end(ap);
    return MODEL_ERROR;
}

int inst_check(Instance *inst, int ok, const char *fmt, ...) {
    if (ok) return MODEL_OK;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->message, sizeof inst->message, fmt, ap);
    va_end(ap);
    return MODEL_ERROR;
}

const double *inst_values(const Instance *inst) { return inst->values; }
double *inst_out(Instance *inst) { return inst->out; }
void *inst_data(Instance *inst) { return inst->data; }
double inst_time(const Instance *inst) { return inst->time; }
Mode inst_mode(const Instance *inst) { return inst->mode; }
void inst_set_logging(Instance *inst, int on) { inst->logging_on = on; }

/* ---------------------------------------------------------------- the integrator */

static int step_rhs(void *user, double t, const double *y, double *ydot) {
    return MODEL.rhs(user, t, y, ydot);
}

static int step_roots(void *user, double t, const double *y, double *g) {
    return MODEL.roots(user, t, y, g);
}

static int step_done(void *user, double t_prev, double t, const double *y) {
    return MODEL.on_step(user, t_prev, t, y) == MODEL_OK ? STEPPER_CB_OK : STEPPER_CB_FAIL;
}

static int stepper_create(Instance *inst) {
    const StepperConfig config = {
        .method = MODEL.method,
        .n = MODEL.n_states,
        .n_roots = MODEL.n_roots,
        .max_order = MODEL.max_order,
        .erk_table = MODEL.erk_table,
        .max_steps = MAX_INTERNAL_STEPS,
        .max_rhs = MAX_RHS_EVALS,
    };
    const StepperCallbacks callbacks = {
        .rhs = step_rhs,
        .roots = MODEL.n_roots > 0 ? step_roots : NULL,
        .on_step = MODEL.on_step ? step_done : NULL,
    };
    inst->stepper = stepper_new(&config, &callbacks, inst);
    return inst->stepper ? 0 : -1;
}

/* (Re)start the integrator at t from the state in stepper_y. */
static int stepper_restart(Instance *inst, double t) {
    double atol[64];
    for (int i = 0; i < MODEL.n_states && i < 64; i++) atol[i] = inst->tolerance * MODEL.state_scale[i];
    return stepper_start(inst->stepper, t, inst->tolerance, atol);
}

int inst_dense(Instance *inst, double t, double *y) { return stepper_dky(inst->stepper, t, 0, y); }

/* ---------------------------------------------------------------- life cycle */

static void load_start_values(Instance *inst) {
    for (int i = 0; i < MODEL.n_vars; i++) {
        const VarInfo *v = &MODEL.vars[i];
        inst->values[i] = (v->causality == CAUS_PARAMETER || v->causality == CAUS_INPUT) ? v->start : 0.0;
    }
    memcpy(inst->out, inst->values, sizeof(double) * (size_t)MODEL.n_vars);
    inst->time = 0.0;
    inst->tolerance = MODEL.default_tolerance;
    inst->tolerance_defined = 0;
    inst->stop_time = HUGE_VAL;
    inst->needs_reinit = 1;
    inst->inputs_dirty = 0;
    inst->initial_outputs_stale = 1;
    inst->message[0] = '\0';
    inst->mode = MODE_INSTANTIATED;
}

Instance *inst_new(const char *instance_name, const char *token, LogFn log, void *log_env,
                   int logging_on) {
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->free_running = 1;
    for (int i = 0; i < MODEL.n_vars; i++) {
        const VarInfo *v = &MODEL.vars[i];
        if (v->causality == CAUS_INPUT || (v->causality == CAUS_PARAMETER && v->variability == VAR_TUNABLE))
            inst->free_running = 0;
    }
    inst->log = log;
    inst->log_env = log_env;
    inst->logging_on = logging_on;
    inst->name = malloc(strlen(instance_name ? instance_name : "") + 1);
    inst->values = calloc((size_t)MODEL.n_vars, sizeof(double));
    inst->out = calloc((size_t)MODEL.n_vars, sizeof(double));
    inst->data = MODEL.data_size ? calloc(1, MODEL.data_size) : NULL;
    if (!inst->name || !inst->values || !inst->out || (MODEL.data_size && !inst->data)) {
        inst_free(inst);
        return NULL;
    }
    strcpy(inst->name, instance_name ? instance_name : "");
    if (token && strcmp(token, MODEL.token) != 0) {
        fail(inst, "instantiation token %s does not match %s of this %s binary", token,
             MODEL.token, MODEL.name);
        inst_free(inst);
        return NULL;
    }
    if (MODEL.n_states > 0 && stepper_create(inst) != 0) {
        fail(inst, "could not create the integrator (out of memory?)");
        inst_free(inst);
        return NULL;
    }
    load_start_values(inst);
    return inst;
}

void inst_free(Instance *inst) {
    if (!inst) return;
    if (MODEL.release && inst->data) MODEL.release(inst);
    stepper_free(inst->stepper);
    free(inst->data);
    free(inst->out);
    free(inst->values);
    free(inst->name);
    free(inst);
}

Status inst_reset(Instance *inst) {
    load_start_values(inst); /* the integrator's memory stays: the next run re-initialises it */
    return ST_OK;
}

static const char *mode_name(Mode m) {
    switch (m) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INITIALIZATION: return "Initialization Mode";
    case MODE_STEP: return "Step Mode";
    case MODE_TERMINATED: return "Terminated";
    case MODE_ERROR: return "Error (call Reset)";
    }
    return "?";
}

static Status wrong_mode(Instance *inst, const char *function) {
    return fail(inst, "%s is not allowed in %s", function, mode_name(inst->mode));
}

Status inst_unsupported(Instance *inst, const char *function) {
    return fail(inst, "%s is not supported by %s", function, MODEL.name);
}

Status inst_setup(Instance *inst, int tolerance_defined, double tolerance, double t_start,
                  int stop_defined, double t_stop) {
    if (inst->mode != MODE_INSTANTIATED) return wrong_mode(inst, "SetupExperiment");
    if (tolerance_defined) {
        if (!(tolerance >= 1e-14 && tolerance <= 1e-2))
            return fail(inst, "tolerance = %g is outside the allowed range [1e-14, 1e-2]", tolerance);
        inst->tolerance = tolerance;
        inst->tolerance_defined = 1;
    }
    if (!isfinite(t_start)) return fail(inst, "startTime = %g is not a finite number", t_start);
    if (stop_defined && !isfinite(t_stop)) return fail(inst, "stopTime = %g is not a finite number", t_stop);
    inst->time = t_start;
    inst->stop_time = stop_defined ? t_stop : HUGE_VAL;
    return ST_OK;
}

Status inst_enter_initialization(Instance *inst) {
    if (inst->mode != MODE_INSTANTIATED) return wrong_mode(inst, "EnterInitializationMode");
    inst->mode = MODE_INITIALIZATION;
    return ST_OK;
}

/* Copy the staged outputs into the store if all of them are finite. */
static Status commit_outputs(Instance *inst, double t, const double *y) {
    inst->message[0] = '\0';
    if (MODEL.outputs(inst, t, y) != MODEL_OK)
        return fail(inst, "outputs at t = %.9g: %s", t, inst->message);
    for (int i = 0; i < MODEL.n_vars; i++) {
        if (MODEL.vars[i].causality == CAUS_OUTPUT && !isfinite(inst->out[i]))
            return fail(inst, "output %s is not finite at t = %.9g", MODEL.vars[i].name, t);
    }
    for (int i = 0; i < MODEL.n_vars; i++) {
        if (MODEL.vars[i].causality == CAUS_OUTPUT) inst->values[i] = inst->out[i];
    }
    return ST_OK;
}

Status inst_exit_initialization(Instance *inst) {
    if (inst->mode != MODE_INITIALIZATION) return wrong_mode(inst, "ExitInitializationMode");
    double *y0 = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    inst->message[0] = '\0';
    if (MODEL.initialize(inst, inst->time, y0) != MODEL_OK) {
        inst->mode = MODE_ERROR;
        return fail(inst, "initialization failed: %s", inst->message);
    }
    if (MODEL.n_states) {
        int flag = stepper_restart(inst, inst->time);
        if (flag != 0) {
            inst->mode = MODE_ERROR;
            return fail(inst, "the integrator could not start (flag %d): %s", flag,
                        stepper_message(inst->stepper));
        }
    }
    inst->needs_reinit = 0;
    Status st = commit_outputs(inst, inst->time, y0);
    inst->mode = (st == ST_OK) ? MODE_STEP : MODE_ERROR;
    return st;
}

Status inst_terminate(Instance *inst) {
    if (inst->mode != MODE_STEP && inst->mode != MODE_ERROR) return wrong_mode(inst, "Terminate");
    inst->mode = MODE_TERMINATED;
    return ST_OK;
}

/* ---------------------------------------------------------------- variables */

/* The outputs are initial unknowns: in Initialization Mode GetReal returns them as they
 * follow from the values set so far (importers such as Ecos exchange them before
 * ExitInitializationMode). ExitInitializationMode initialises again from scratch. */
static Status initial_outputs(Instance *inst, const unsigned *vr, size_t n) {
    int wanted = 0;
    for (size_t i = 0; i < n && !wanted; i++)
        wanted = vr[i] < (unsigned)MODEL.n_vars && MODEL.vars[vr[i]].causality == CAUS_OUTPUT;
    if (!wanted || !inst->initial_outputs_stale) return ST_OK;
    double *y0 = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    inst->message[0] = '\0';
    if (MODEL.initialize(inst, inst->time, y0) != MODEL_OK)
        return fail(inst, "initial outputs: %s", inst->message);
    Status st = commit_outputs(inst, inst->time, y0);
    if (st == ST_OK) inst->initial_outputs_stale = 0;
    return st;
}

Status inst_get_real(Instance *inst, const unsigned *vr, size_t n, double *value) {
    if (inst->mode == MODE_INITIALIZATION) {
        Status st = initial_outputs(inst, vr, n);
        if (st != ST_OK) return st;
    }
    if (MODEL.feedthrough && inst->inputs_dirty && inst->mode == MODE_STEP) {
        Status st = commit_outputs(inst, inst->time, MODEL.n_states ? stepper_y(inst->stepper) : NULL);
        if (st != ST_OK) return st;
        inst->inputs_dirty = 0;
    }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= (unsigned)MODEL.n_vars)
            return fail(inst, "GetReal: value reference %u does not exist (0..%d)", vr[i], MODEL.n_vars - 1);
        value[i] = (vr[i] == 0) ? inst->time : inst->values[vr[i]];
    }
    return ST_OK;
}

Status inst_set_real(Instance *inst, const unsigned *vr, size_t n, const double *value) {
    if (inst->mode == MODE_TERMINATED || inst->mode == MODE_ERROR) return wrong_mode(inst, "SetReal");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= (unsigned)MODEL.n_vars)
            return fail(inst, "SetReal: value reference %u does not exist (0..%d)", vr[i], MODEL.n_vars - 1);
        const VarInfo *v = &MODEL.vars[vr[i]];
        if (v->causality != CAUS_PARAMETER && v->causality != CAUS_INPUT)
            return fail(inst, "%s is %s and cannot be set", v->name,
                        v->causality == CAUS_OUTPUT ? "an output" : "the independent variable");
        if (inst->mode == MODE_STEP && v->causality == CAUS_PARAMETER && v->variability == VAR_FIXED)
            return fail(inst,
                        "%s is a fixed parameter: it can only be set before ExitInitializationMode "
                        "(call Reset to change it)", v->name);
        if (!isfinite(value[i])) return fail(inst, "%s = %g is not a finite number", v->name, value[i]);
        if (value[i] < v->min || value[i] > v->max)
            return fail(inst, "%s = %.10g is outside the allowed range [%g, %g] %s", v->name,
                        value[i], v->min, v->max, v->unit);
    }
    for (size_t i = 0; i < n; i++) {
        if (inst->mode == MODE_STEP && inst->values[vr[i]] != value[i]) {
            inst->needs_reinit = 1;
            if (MODEL.vars[vr[i]].causality == CAUS_INPUT) inst->inputs_dirty = 1;
        }
        inst->values[vr[i]] = value[i];
        inst->out[vr[i]] = value[i];
    }
    if (n > 0 && inst->mode != MODE_STEP) inst->initial_outputs_stale = 1;
    return ST_OK;
}

/* ---------------------------------------------------------------- stepping */

Status inst_do_step(Instance *inst, double t, double h) {
    if (inst->mode != MODE_STEP) return wrong_mode(inst, "DoStep");
    if (!(h >= 0.0) || !isfinite(h)) return fail(inst, "communication step size %g must be >= 0", h);
    if (fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t)))
        return fail(inst, "DoStep from t = %.12g, but the FMU is at t = %.12g", t, inst->time);
    double t_end = t + h;
    double *y = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    inst->message[0] = '\0';
    if (inst->needs_reinit) {
        if (MODEL.retune && MODEL.retune(inst) != MODEL_OK) {
            inst->mode = MODE_ERROR;
            return fail(inst, "new parameter values rejected: %s", inst->message);
        }
        if (MODEL.n_states && stepper_restart(inst, inst->time) != 0) {
            inst->mode = MODE_ERROR;
            return fail(inst, "the integrator could not restart at t = %.9g: %s", inst->time,
                        stepper_message(inst->stepper));
        }
        inst->needs_reinit = 0;
    }
    if (MODEL.n_states && h > 0.0) {
        double t_reached = inst->time;
        int which[16] = {0};
        for (;;) {
            double t_stop = (inst->free_running && isfinite(inst->stop_time) && inst->stop_time > t_end)
                                ? inst->stop_time : t_end;
            StepperResult r = stepper_advance(inst->stepper, t_end, t_stop, &t_reached, which);
            if (r == STEPPER_REACHED) break;
            inst->time = t_reached;
            if (r == STEPPER_ROOT) {
                int stop = 0;
                inst->message[0] = '\0';
                for (int i = 0; i < MODEL.n_roots && i < 16; i++)
                    if (which[i] && MODEL.on_root(inst, t_reached, y, i) != MODEL_OK) stop = 1;
                if (!stop) continue;
                inst->mode = MODE_ERROR;
                return fail(inst, "stopped at t = %.9g: %s", t_reached, inst->message);
            }
            inst->mode = MODE_ERROR;
            return fail(inst, "integration failed at t = %.9g: %s", t_reached,
                        inst->message[0] ? inst->message : stepper_message(inst->stepper));
        }
    }
    inst->time = t_end;
    inst->inputs_dirty = 0;
    Status st = commit_outputs(inst, t_end, y);
    if (st != ST_OK) inst->mode = MODE_ERROR;
    return st;
}
