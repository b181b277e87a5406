/* Variable store, life cycle and the integration shared by every FMU (see instance.h); the
 * integrators themselves are behind core/stepper.h. */
#include "instance.h"

#include <ctype.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "instance_fields.h"
#include "log.h"
#include "stepper.h"

/* Upper bounds on the integrator's work per communication step: a failing design must end
 * in an error, never in a hang. 200 000 steps, or 500 000 right-hand-side evaluations (Newton
 * iterations and Jacobians included), take about 0.6 s on the reference machine. */
#define MAX_INTERNAL_STEPS 200000L
#define MAX_RHS_EVALS 500000L
/* A communication step this much shorter than 1 s (or than the time itself) is below what
 * the integrators resolve: the core takes it as one explicit Euler step (error O(h^2), far
 * below the tolerance) instead. */
#define TINY_STEP 1e-12

/* ---------------------------------------------------------------- variables and accessors */

/* The core's own variable: the independent variable, value reference VR_TIME. Its value is
 * the instance's time (inst_get_real), it cannot be set. */
static const VarInfo TIME_VAR = {"time", CAUS_INDEPENDENT, VAR_CONTINUOUS, 0, -HUGE_VAL, HUGE_VAL,
                                 "s", "simulation time"};

int model_n_refs(void) { return VR_FIRST + MODEL.n_vars; }
const VarInfo *model_var(int vr) { return vr == VR_TIME ? &TIME_VAR : &MODEL.vars[vr - VR_FIRST]; }

const double *inst_values(const Instance *inst) { return inst->values; }
double *inst_out(Instance *inst) { return inst->out; }
void *inst_data(Instance *inst) { return inst->data; }
double inst_tolerance(const Instance *inst) { return inst->tolerance; }
double inst_step_limit(const Instance *inst) {
    return inst->free_running && inst->stop_defined ? inst->stop_time : -HUGE_VAL;
}
double inst_time(const Instance *inst) { return inst->time; }
Mode inst_mode(const Instance *inst) { return inst->mode; }

/* ---------------------------------------------------------------- the integrator */

static int step_rhs(void *user, double t, const double *y, double *ydot) {
    Instance *inst = user;
    int rc = MODEL.rhs(inst, t, y, ydot);
    if (rc != MODEL_OK) return rc;
    for (int i = 0; i < MODEL.n_states; i++) {
        if (!isfinite(ydot[i])) {
            inst_fail_as(inst, CAT_NON_FINITE, "the derivative of state %d is not finite at t = %.9g",
                         i, t);
            return MODEL_RECOVERABLE;
        }
    }
    return 0;
}

static int step_roots(void *user, double t, const double *y, double *g) {
    Instance *inst = user;
    if (MODEL.roots(inst, t, y, g) != MODEL_OK) return -1;
    for (int i = 0; i < MODEL.n_roots; i++) {
        if (!isfinite(g[i])) { /* a root search cannot end on a NaN */
            inst_fail_as(inst, CAT_NON_FINITE, "domain margin %d is not finite at t = %.9g", i, t);
            return -1;
        }
    }
    return 0;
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
        .erk_safety = MODEL.erk_safety,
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

/* (Re)start the integrator at t from the state in stepper_y; h_comm > 0: at a communication
 * point, before a step of that length (ModelSpec.comm_first_step). */
static int stepper_restart(Instance *inst, double t, double h_comm) {
    double atol[64];
    for (int i = 0; i < MODEL.n_states && i < 64; i++) atol[i] = inst->tolerance * MODEL.state_scale[i];
    double h0 = MODEL.first_step ? MODEL.first_step(inst) : 0.0;
    if (MODEL.comm_first_step && h_comm > 0.0) h0 = h0 > 0.0 ? fmin(h0, h_comm) : h_comm;
    stepper_first_step(inst->stepper, h0);
    return stepper_start(inst->stepper, t, inst->tolerance, atol);
}

int inst_dense(Instance *inst, double t, double *y) { return stepper_dky(inst->stepper, t, 0, y); }
int inst_state_at(Instance *inst, double t, double *y) { return stepper_state_at(inst->stepper, t, y); }
void inst_step(Instance *inst, double *t_begin, double *t_end) { stepper_step(inst->stepper, t_begin, t_end); }

/* ---------------------------------------------------------------- life cycle */

static void load_start_values(Instance *inst) {
    for (int i = 0; i < model_n_refs(); i++) {
        const VarInfo *v = model_var(i);
        inst->values[i] = (v->causality == CAUS_PARAMETER || v->causality == CAUS_INPUT) ? v->start : 0.0;
    }
    memcpy(inst->out, inst->values, sizeof(double) * (size_t)model_n_refs());
    inst->time = 0.0;
    inst->tolerance = MODEL.default_tolerance;
    inst->tolerance_defined = 0;
    inst->stop_defined = 0;
    inst->stop_time = 0.0;
    inst->needs_reinit = 1;
    inst->params_dirty = 0;
    inst->inputs_dirty = 0;
    inst->deferred_valid = 0;
    inst->initial_outputs_stale = 1;
    inst->outputs_valid = 0;
    clear_message(inst);
    inst->mode = MODE_INSTANTIATED;
}

static int blank(const char *s) {
    for (; s && *s; s++)
        if (!isspace((unsigned char)*s)) return 0;
    return 1;
}

Instance *inst_new(const char *function, const char *instance_name, const char *token, LogFn log,
                   void *log_env, int logging_on) {
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->log = log;
    inst->log_env = log_env;
    inst->logging_on = logging_on;
    inst->function = function;
    inst->name = malloc(strlen(instance_name ? instance_name : "") + 1);
    inst->values = calloc((size_t)model_n_refs(), sizeof(double));
    inst->out = calloc((size_t)model_n_refs(), sizeof(double));
    inst->data = MODEL.data_size ? calloc(1, MODEL.data_size) : NULL;
    inst->out_vrs = calloc((size_t)model_n_refs(), sizeof(int));
    if (!inst->name || !inst->values || !inst->out || (MODEL.data_size && !inst->data) || !inst->out_vrs) {
        if (inst->name) strcpy(inst->name, instance_name ? instance_name : "");
        fail(inst, CAT_OUT_OF_MEMORY, "out of memory for the %s instance", MODEL.name);
        inst_free(inst);
        return NULL;
    }
    strcpy(inst->name, instance_name ? instance_name : "");
    const int v3 = function && strncmp(function, "fmi3", 4) == 0;
    const char *token_arg = v3 ? "instantiationToken" : "fmuGUID";
    Status refused = ST_OK;
    if (!instance_name || blank(instance_name))
        refused = fail(inst, CAT_BAD_ARGUMENT, "instanceName is %s: it must have a character that "
                       "is not a white space", instance_name ? "blank" : "NULL");
    else if (!token)
        refused = fail(inst, CAT_BAD_ARGUMENT, "%s is NULL: pass the model description's %s, %s",
                       token_arg, v3 ? "instantiationToken" : "guid", MODEL.token);
    else if (strcmp(token, MODEL.token) != 0)
        refused = fail(inst, CAT_BAD_ARGUMENT, "%s \"%.80s\" does not match %s of this %s binary "
                       "(the model description's %s)", token_arg, token, MODEL.token, MODEL.name,
                       v3 ? "instantiationToken" : "guid");
    if (refused != ST_OK) {
        inst_free(inst);
        return NULL;
    }
    for (int i = 0; i < model_n_refs(); i++)
        if (model_var(i)->causality == CAUS_OUTPUT) inst->out_vrs[inst->n_out++] = i;
    inst->free_running = 1;
    for (int i = 0; i < model_n_refs(); i++) {
        const VarInfo *v = model_var(i);
        if (v->causality == CAUS_INPUT || (v->causality == CAUS_PARAMETER && v->variability == VAR_TUNABLE))
            inst->free_running = 0;
    }
    if (MODEL.n_states > 0 && stepper_create(inst) != 0) {
        fail(inst, CAT_OUT_OF_MEMORY, "could not create the integrator (out of memory?)");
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
    free(inst->out_vrs);
    free(inst->out);
    free(inst->values);
    free(inst->name);
    free(inst);
}

Status inst_reset(Instance *inst) {
    load_start_values(inst); /* the integrator's memory stays: the next run re-initialises it */
    return ST_OK;
}

Status inst_setup(Instance *inst, int tolerance_defined, double tolerance, double t_start,
                  int stop_defined, double t_stop) {
    if (inst->mode != MODE_INSTANTIATED) return wrong_mode(inst);
    if (tolerance_defined && !isfinite(tolerance))
        return fail(inst, CAT_BAD_ARGUMENT, "tolerance = %g is not a finite number", tolerance);
    if (tolerance_defined && !(tolerance >= 1e-14 && tolerance <= 1e-2))
        return fail(inst, CAT_BAD_ARGUMENT, "tolerance = %g is outside the allowed range "
                    "[1e-14, 1e-2]", tolerance);
    if (!isfinite(t_start))
        return fail(inst, CAT_BAD_ARGUMENT, "startTime = %g is not a finite number", t_start);
    if (stop_defined && !isfinite(t_stop))
        return fail(inst, CAT_BAD_ARGUMENT, "stopTime = %g is not a finite number (stopTimeDefined "
                    "is true)", t_stop);
    if (stop_defined && t_stop < t_start)
        return fail(inst, CAT_BAD_ARGUMENT, "stopTime = %.17g is before startTime = %.17g", t_stop,
                    t_start);
    if (tolerance_defined) {
        inst->tolerance = tolerance;
        inst->tolerance_defined = 1;
    }
    inst->time = t_start;
    inst->stop_defined = stop_defined != 0;
    inst->stop_time = t_stop;
    return ST_OK;
}

Status inst_enter_initialization(Instance *inst) {
    if (inst->mode != MODE_INSTANTIATED) return wrong_mode(inst);
    inst->mode = MODE_INITIALIZATION;
    return ST_OK;
}

/* Copy the staged outputs into the store if all of them are finite. */
static Status commit_outputs(Instance *inst, double t, const double *y) {
    char why[400];
    clear_message(inst);
    if (MODEL.outputs(inst, t, y) != MODEL_OK)
        return fail(inst, model_category(inst, CAT_DOMAIN_LEFT), "outputs at t = %.9g%s: %s", t,
                    suspects(inst, why, sizeof why), inst->message);
    for (int j = 0; j < inst->n_out; j++) {
        int i = inst->out_vrs[j];
        if (i >= MODEL.deferred_first && i < MODEL.deferred_end) continue;
        if (!isfinite(inst->out[i]))
            return fail(inst, CAT_NON_FINITE, "output %s is not finite at t = %.9g%s", model_var(i)->name,
                        t, suspects(inst, why, sizeof why));
    }
    for (int j = 0; j < inst->n_out; j++) {
        int i = inst->out_vrs[j];
        if (i < MODEL.deferred_first || i >= MODEL.deferred_end) inst->values[i] = inst->out[i];
    }
    inst->outputs_valid = 1;
    inst->deferred_valid = 0;
    return ST_OK;
}

/* The deferred outputs of the last committed ones, if one of vr[0..n) is among them. */
static Status deferred_outputs(Instance *inst, const unsigned *vr, size_t n) {
    if (inst->deferred_valid || !inst->outputs_valid || !MODEL.deferred_outputs) return ST_OK;
    int wanted = 0;
    for (size_t i = 0; i < n && !wanted; i++)
        wanted = (int)vr[i] >= MODEL.deferred_first && (int)vr[i] < MODEL.deferred_end;
    if (!wanted) return ST_OK;
    char why[400];
    clear_message(inst);
    if (MODEL.deferred_outputs(inst) != MODEL_OK)
        return fail(inst, model_category(inst, CAT_DOMAIN_LEFT), "outputs at t = %.9g%s: %s",
                    inst->time, suspects(inst, why, sizeof why), inst->message);
    for (int i = MODEL.deferred_first; i < MODEL.deferred_end; i++)
        if (!isfinite(inst->out[i]))
            return fail(inst, CAT_NON_FINITE, "output %s is not finite at t = %.9g%s", model_var(i)->name,
                        inst->time, suspects(inst, why, sizeof why));
    for (int i = MODEL.deferred_first; i < MODEL.deferred_end; i++) inst->values[i] = inst->out[i];
    inst->deferred_valid = 1;
    return ST_OK;
}

Status inst_exit_initialization(Instance *inst) {
    if (inst->mode != MODE_INITIALIZATION) return wrong_mode(inst);
    double *y0 = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    char why[400];
    clear_message(inst);
    inst->outputs_valid = 0;
    if (MODEL.initialize(inst, inst->time, y0) != MODEL_OK) {
        inst->mode = MODE_ERROR;
        return fail(inst, model_category(inst, CAT_BAD_PARAMETER), "initialization failed%s: %s",
                    suspects(inst, why, sizeof why), inst->message);
    }
    if (MODEL.n_states) {
        int flag = stepper_restart(inst, inst->time, 0.0);
        if (flag != 0) {
            inst->mode = MODE_ERROR;
            return fail(inst, CAT_SOLVER_FAILURE, "the integrator could not start (flag %d): %s",
                        flag, stepper_message(inst->stepper));
        }
    }
    inst->needs_reinit = 0;
    inst->params_dirty = 0;
    Status st = commit_outputs(inst, inst->time, y0);
    inst->mode = (st == ST_OK) ? MODE_STEP : MODE_ERROR;
    return st;
}

Status inst_terminate(Instance *inst) {
    if (inst->mode != MODE_STEP && inst->mode != MODE_ERROR) return wrong_mode(inst);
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
        wanted = vr[i] < (unsigned)model_n_refs() && model_var(vr[i])->causality == CAUS_OUTPUT;
    if (!wanted || !inst->initial_outputs_stale) return ST_OK;
    double *y0 = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    char why[400];
    clear_message(inst);
    inst->outputs_valid = 0;
    if (MODEL.initialize(inst, inst->time, y0) != MODEL_OK)
        return fail(inst, model_category(inst, CAT_BAD_PARAMETER), "initial outputs%s: %s",
                    suspects(inst, why, sizeof why), inst->message);
    Status st = commit_outputs(inst, inst->time, y0);
    if (st == ST_OK) inst->initial_outputs_stale = 0;
    return st;
}

static Status check_arrays(Instance *inst, const void *vr, size_t n, const void *value) {
    if (n > 0 && !vr)
        return fail(inst, CAT_BAD_ARGUMENT, "valueReferences is NULL with nValueReferences = %lu",
                    (unsigned long)n);
    if (n > 0 && !value)
        return fail(inst, CAT_BAD_ARGUMENT, "values is NULL with nValueReferences = %lu",
                    (unsigned long)n);
    return ST_OK;
}

static Status no_such_reference(Instance *inst, size_t i, unsigned vr) {
    return fail(inst, CAT_BAD_VALUE_REFERENCE, "valueReferences[%lu] = %u does not exist in %s "
                "(0 .. %d)", (unsigned long)i, vr, MODEL.name, model_n_refs() - 1);
}

Status inst_get_real(Instance *inst, const unsigned *vr, size_t n, double *value) {
    if (check_arrays(inst, vr, n, value) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= (unsigned)model_n_refs()) return no_such_reference(inst, i, vr[i]);
    if (inst->mode == MODE_INITIALIZATION) {
        Status st = initial_outputs(inst, vr, n);
        if (st != ST_OK) return st;
    }
    if (MODEL.feedthrough && inst->inputs_dirty && inst->mode == MODE_STEP) {
        Status st = commit_outputs(inst, inst->time, MODEL.n_states ? stepper_y(inst->stepper) : NULL);
        if (st != ST_OK) return st;
        inst->inputs_dirty = 0;
    }
    if (deferred_outputs(inst, vr, n) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < n; i++) {
        if (model_var(vr[i])->causality == CAUS_OUTPUT && !inst->outputs_valid)
            return fail(inst, CAT_BAD_CALL_SEQUENCE, "output %s has no value %s%s", model_var(vr[i])->name,
                        inst->mode == MODE_INSTANTIATED ? "before the initialization mode"
                        : "(the initialization failed: see the error before; call ",
                        inst->mode == MODE_INSTANTIATED ? "" : strcmp(fmi_prefix(inst), "fmi3") == 0
                        ? "fmi3Reset)" : "fmi2Reset)");
        value[i] = (vr[i] == VR_TIME) ? inst->time : inst->values[vr[i]];
    }
    return ST_OK;
}

Status inst_set_real(Instance *inst, const unsigned *vr, size_t n, const double *value) {
    if (inst->mode == MODE_TERMINATED || inst->mode == MODE_ERROR) return wrong_mode(inst);
    if (check_arrays(inst, vr, n, value) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= (unsigned)model_n_refs()) return no_such_reference(inst, i, vr[i]);
        const VarInfo *v = model_var(vr[i]);
        int category = v->causality == CAUS_INPUT ? CAT_BAD_INPUT : CAT_BAD_PARAMETER;
        if (v->causality != CAUS_PARAMETER && v->causality != CAUS_INPUT)
            return fail(inst, CAT_BAD_VALUE_REFERENCE, "%s is %s and cannot be set", v->name,
                        v->causality == CAUS_OUTPUT ? "an output" : "the independent variable");
        if (inst->mode == MODE_STEP && v->causality == CAUS_PARAMETER && v->variability == VAR_FIXED)
            return fail(inst, CAT_BAD_CALL_SEQUENCE,
                        "%s is a fixed parameter: it can only be set before %sExitInitializationMode "
                        "(call %sReset to change it)", v->name, fmi_prefix(inst), fmi_prefix(inst));
        if (!isfinite(value[i]))
            return fail(inst, category, "%s = %g is not a finite number", v->name, value[i]);
        if (value[i] < v->min || value[i] > v->max)
            return fail(inst, category, "%s = %.10g is outside the allowed range [%g, %g] %s", v->name,
                        value[i], v->min, v->max, v->unit);
    }
    for (size_t i = 0; i < n; i++) {
        if (inst->mode == MODE_STEP && inst->values[vr[i]] != value[i]) {
            inst->needs_reinit = 1;
            if (model_var(vr[i])->causality == CAUS_INPUT) inst->inputs_dirty = 1;
            else inst->params_dirty = 1;
        }
        inst->values[vr[i]] = value[i];
        inst->out[vr[i]] = value[i];
    }
    if (n > 0 && inst->mode != MODE_STEP) inst->initial_outputs_stale = 1;
    return ST_OK;
}

/* ---------------------------------------------------------------- stepping */

/* A step too short for CVODE (TINY_STEP): one explicit Euler step of length dt. */
static int euler_step(Instance *inst, double t, double dt) {
    double *y = stepper_y(inst->stepper), dy[64];
    if (MODEL.n_states > 64) return inst_fail_as(inst, CAT_ERROR, "too many states for a tiny step");
    if (MODEL.rhs(inst, t, y, dy) != MODEL_OK) return MODEL_ERROR;
    for (int i = 0; i < MODEL.n_states; i++) {
        if (!isfinite(dy[i]))
            return inst_fail_as(inst, CAT_NON_FINITE, "the derivative of state %d is not finite at "
                                "t = %.9g", i, t);
    }
    for (int i = 0; i < MODEL.n_states; i++) y[i] += dt * dy[i];
    inst->needs_reinit = 1; /* the integrator restarts from the new state at the next step */
    return MODEL_OK;
}

Status inst_do_step(Instance *inst, double t, double h) {
    if (inst->mode != MODE_STEP) return wrong_mode(inst);
    /* the arguments first: a refused step leaves the FMU as it was */
    if (!isfinite(t))
        return fail(inst, CAT_BAD_ARGUMENT, "currentCommunicationPoint = %g is not a finite number", t);
    if (!isfinite(h))
        return fail(inst, CAT_BAD_ARGUMENT, "communicationStepSize = %g is not a finite number", h);
    if (!(h > 0.0))
        return fail(inst, CAT_BAD_ARGUMENT, "communicationStepSize = %g must be > 0", h);
    if (fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t)))
        return fail(inst, CAT_BAD_ARGUMENT, "currentCommunicationPoint = %.17g is not the FMU's time "
                    "%.17g (where the last step ended)", t, inst->time);
    double t_end = t + h;
    if (!isfinite(t_end))
        return fail(inst, CAT_BAD_ARGUMENT, "currentCommunicationPoint + communicationStepSize = "
                    "%g + %g is not a finite number", t, h);
    if (inst->stop_defined && t_end > inst->stop_time + 1e-9 * fmax(1.0, fabs(inst->stop_time)))
        return fail(inst, CAT_BAD_ARGUMENT, "currentCommunicationPoint + communicationStepSize = "
                    "%.17g is past stopTime = %.17g (communicationStepSize = %g)", t_end,
                    inst->stop_time, h);
    if (inst->stop_defined && t_end > inst->stop_time) t_end = inst->stop_time; /* rounding */
    if (t_end < inst->time) t_end = inst->time;
    double *y = MODEL.n_states ? stepper_y(inst->stepper) : NULL;
    char why[400];
    clear_message(inst);
    /* the outputs of a model without states and time are those of the values at the step's
     * start: where nothing was set since they were computed, they stay */
    const int outputs_current = MODEL.n_states == 0 && MODEL.timeless_outputs &&
                                inst->outputs_valid && !inst->inputs_dirty && !inst->params_dirty;
    if (inst->needs_reinit) {
        /* derived data follow the parameters; a changed input only restarts the integrator */
        if (inst->params_dirty && MODEL.retune && MODEL.retune(inst) != MODEL_OK) {
            inst->mode = MODE_ERROR;
            return fail(inst, model_category(inst, CAT_BAD_PARAMETER), "new parameter values "
                        "rejected%s: %s", suspects(inst, why, sizeof why), inst->message);
        }
        if (MODEL.n_states && stepper_restart(inst, inst->time, t_end - inst->time) != 0) {
            inst->mode = MODE_ERROR;
            return fail(inst, CAT_SOLVER_FAILURE, "the integrator could not restart at t = %.9g: %s",
                        inst->time, stepper_message(inst->stepper));
        }
        inst->needs_reinit = 0;
        inst->params_dirty = 0;
    }
    double dt = t_end - inst->time; /* the step as it can be represented */
    if (MODEL.n_states && dt > 0.0 && dt < TINY_STEP * fmax(1.0, fabs(inst->time))) {
        if (euler_step(inst, inst->time, dt) != MODEL_OK) {
            inst->mode = MODE_ERROR;
            return fail(inst, model_category(inst, CAT_SOLVER_FAILURE), "step of %g s from t = %.9g%s: %s",
                        dt, inst->time, suspects(inst, why, sizeof why), inst->message);
        }
    } else if (MODEL.n_states && dt > 0.0) {
        double t_reached = inst->time;
        /* a model without inputs may step on to a defined stop time (stepper.h) */
        double t_stop = (inst->free_running && inst->stop_defined && inst->stop_time > t_end)
                            ? inst->stop_time
                            : t_end;
        int which[16] = {0};
        for (;;) {
            StepperResult r = stepper_advance(inst->stepper, t_end, t_stop, &t_reached, which);
            if (r == STEPPER_REACHED) break;
            if (r == STEPPER_ROOT) {
                int stop = 0;
                clear_message(inst);
                for (int i = 0; i < MODEL.n_roots && i < 16; i++)
                    if (which[i] && MODEL.on_root(inst, t_reached, y, i) != MODEL_OK) stop = 1;
                if (!stop) continue;
                inst->mode = MODE_ERROR;
                inst->time = t_reached;
                return fail(inst, model_category(inst, CAT_DOMAIN_LEFT), "stopped at t = %.9g%s: %s",
                            t_reached, suspects(inst, why, sizeof why), inst->message);
            }
            inst->mode = MODE_ERROR;
            if (stepper_work_limit(inst->stepper))
                return fail(inst, CAT_WORK_LIMIT, "integration failed at t = %.9g%s: %s", t_reached,
                            suspects(inst, why, sizeof why), stepper_message(inst->stepper));
            return fail(inst, model_category(inst, CAT_SOLVER_FAILURE), "integration failed at t = "
                        "%.9g%s: %s", t_reached, suspects(inst, why, sizeof why),
                        inst->message[0] ? inst->message : stepper_message(inst->stepper));
        }
    }
    if (MODEL.on_comm_step && t_end > inst->time) {
        clear_message(inst);
        if (MODEL.on_comm_step(inst, inst->time, t_end) != MODEL_OK) {
            inst->mode = MODE_ERROR;
            return fail(inst, model_category(inst, CAT_ERROR), "step from t = %.9g%s: %s", inst->time,
                        suspects(inst, why, sizeof why), inst->message);
        }
    }
    inst->time = t_end;
    inst->inputs_dirty = 0;
    if (outputs_current) return ST_OK;
    Status st = commit_outputs(inst, t_end, y);
    if (st != ST_OK) inst->mode = MODE_ERROR;
    return st;
}
