/* Variable store, life cycle and the CVODE stepper shared by every FMU (see instance.h). */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_version.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

/* An upper bound on CVODE's internal steps per communication step: a failing design must
 * end in an error, never in a hang. */
#define MAX_INTERNAL_STEPS 200000L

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
    int inputs_dirty; /* an input changed since the outputs were computed */
    int initial_outputs_stale; /* Initialization Mode: a value was set since the initial
                                * outputs were computed (or they never were) */
    char message[512];
    /* CVODE, created once and kept across Reset */
    SUNContext ctx;
    void *cvode;
    N_Vector y;
    N_Vector atol;
    SUNMatrix jac;
    SUNLinearSolver ls;
    int cvode_ready; /* CVodeInit done (later runs use CVodeReInit) */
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

/* ---------------------------------------------------------------- CVODE plumbing */

#if SUNDIALS_VERSION_MAJOR >= 7
static void cvode_error(int line, const char *func, const char *file, const char *msg,
                        SUNErrCode code, void *user, SUNContext ctx) {
    (void)line, (void)file, (void)code, (void)ctx;
    Instance *inst = user;
    if (inst->message[0] == '\0') snprintf(inst->message, sizeof inst->message, "CVODE %s: %s", func, msg);
}
#else
static void cvode_error(int code, const char *module, const char *func, char *msg, void *user) {
    (void)code, (void)module;
    Instance *inst = user;
    if (inst->message[0] == '\0') snprintf(inst->message, sizeof inst->message, "CVODE %s: %s", func, msg);
}
#endif

static int cvode_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *user) {
    Instance *inst = user;
    double *dy = N_VGetArrayPointer(ydot);
    int rc = MODEL.rhs(inst, t, N_VGetArrayPointer(y), dy);
    if (rc != MODEL_OK) return rc;
    for (int i = 0; i < MODEL.n_states; i++) {
        if (!isfinite(dy[i])) {
            inst_fail(inst, "the derivative of state %d is not finite at t = %.9g", i, t);
            return MODEL_RECOVERABLE;
        }
    }
    return 0;
}

static int cvode_roots(sunrealtype t, N_Vector y, sunrealtype *g, void *user) {
    Instance *inst = user;
    return MODEL.roots(inst, t, N_VGetArrayPointer(y), g) == MODEL_OK ? 0 : -1;
}

static int cvode_create(Instance *inst) {
    int n = MODEL.n_states;
#if SUNDIALS_VERSION_MAJOR >= 7
    if (SUNContext_Create(SUN_COMM_NULL, &inst->ctx)) return -1;
    SUNContext_ClearErrHandlers(inst->ctx);
    SUNContext_PushErrHandler(inst->ctx, cvode_error, inst);
#else
    if (SUNContext_Create(NULL, &inst->ctx)) return -1;
#endif
    inst->y = N_VNew_Serial(n, inst->ctx);
    inst->atol = N_VNew_Serial(n, inst->ctx);
    inst->jac = SUNDenseMatrix(n, n, inst->ctx);
    if (!inst->y || !inst->atol || !inst->jac) return -1;
    inst->ls = SUNLinSol_Dense(inst->y, inst->jac, inst->ctx);
    inst->cvode = CVodeCreate(MODEL.stiff ? CV_BDF : CV_ADAMS, inst->ctx);
    if (!inst->ls || !inst->cvode) return -1;
#if SUNDIALS_VERSION_MAJOR < 7
    CVodeSetErrHandlerFn(inst->cvode, cvode_error, inst);
#endif
    return 0;
}

static void cvode_destroy(Instance *inst) {
    if (inst->cvode) CVodeFree(&inst->cvode);
    if (inst->ls) SUNLinSolFree(inst->ls);
    if (inst->jac) SUNMatDestroy(inst->jac);
    if (inst->atol) N_VDestroy(inst->atol);
    if (inst->y) N_VDestroy(inst->y);
    if (inst->ctx) SUNContext_Free(&inst->ctx);
}

/* (Re)start CVODE at t from the state in inst->y. */
static int cvode_start(Instance *inst, double t) {
    int flag;
    if (!inst->cvode_ready) {
        flag = CVodeInit(inst->cvode, cvode_rhs, t, inst->y);
        if (flag == CV_SUCCESS) flag = CVodeSetUserData(inst->cvode, inst);
        if (flag == CV_SUCCESS) flag = CVodeSetLinearSolver(inst->cvode, inst->ls, inst->jac);
        if (flag == CV_SUCCESS) flag = CVodeSetMaxNumSteps(inst->cvode, MAX_INTERNAL_STEPS);
        if (flag == CV_SUCCESS) flag = CVodeSetMaxHnilWarns(inst->cvode, -1);
        if (flag == CV_SUCCESS && MODEL.max_order > 0) flag = CVodeSetMaxOrd(inst->cvode, MODEL.max_order);
        if (flag == CV_SUCCESS && MODEL.n_roots > 0) flag = CVodeRootInit(inst->cvode, MODEL.n_roots, cvode_roots);
        if (flag != CV_SUCCESS) return flag;
        inst->cvode_ready = 1;
    } else {
        flag = CVodeReInit(inst->cvode, t, inst->y);
        if (flag != CV_SUCCESS) return flag;
    }
    double *atol = N_VGetArrayPointer(inst->atol);
    for (int i = 0; i < MODEL.n_states; i++) atol[i] = inst->tolerance * MODEL.state_scale[i];
    return CVodeSVtolerances(inst->cvode, inst->tolerance, inst->atol);
}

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
    if (MODEL.n_states > 0 && cvode_create(inst) != 0) {
        fail(inst, "could not create the CVODE solver (out of memory?)");
        inst_free(inst);
        return NULL;
    }
    load_start_values(inst);
    return inst;
}

void inst_free(Instance *inst) {
    if (!inst) return;
    if (MODEL.release && inst->data) MODEL.release(inst);
    cvode_destroy(inst);
    free(inst->data);
    free(inst->out);
    free(inst->values);
    free(inst->name);
    free(inst);
}

Status inst_reset(Instance *inst) {
    load_start_values(inst); /* the CVODE memory stays: the next run calls CVodeReInit */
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

Status inst_setup(Instance *inst, int tolerance_defined, double tolerance, double t_start) {
    if (inst->mode != MODE_INSTANTIATED) return wrong_mode(inst, "SetupExperiment");
    if (tolerance_defined) {
        if (!(tolerance >= 1e-14 && tolerance <= 1e-2))
            return fail(inst, "tolerance = %g is outside the allowed range [1e-14, 1e-2]", tolerance);
        inst->tolerance = tolerance;
        inst->tolerance_defined = 1;
    }
    if (!isfinite(t_start)) return fail(inst, "startTime = %g is not a finite number", t_start);
    inst->time = t_start;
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
    double *y0 = MODEL.n_states ? N_VGetArrayPointer(inst->y) : NULL;
    inst->message[0] = '\0';
    if (MODEL.initialize(inst, inst->time, y0) != MODEL_OK) {
        inst->mode = MODE_ERROR;
        return fail(inst, "initialization failed: %s", inst->message);
    }
    if (MODEL.n_states) {
        int flag = cvode_start(inst, inst->time);
        if (flag != CV_SUCCESS) {
            inst->mode = MODE_ERROR;
            return fail(inst, "CVODE could not start (flag %d): %s", flag, inst->message);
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
    double *y0 = MODEL.n_states ? N_VGetArrayPointer(inst->y) : NULL;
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
        Status st = commit_outputs(inst, inst->time, MODEL.n_states ? N_VGetArrayPointer(inst->y) : NULL);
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
    double *y = MODEL.n_states ? N_VGetArrayPointer(inst->y) : NULL;
    inst->message[0] = '\0';
    if (inst->needs_reinit) {
        if (MODEL.retune && MODEL.retune(inst) != MODEL_OK) {
            inst->mode = MODE_ERROR;
            return fail(inst, "new parameter values rejected: %s", inst->message);
        }
        if (MODEL.n_states && cvode_start(inst, inst->time) != CV_SUCCESS) {
            inst->mode = MODE_ERROR;
            return fail(inst, "CVODE could not restart at t = %.9g: %s", inst->time, inst->message);
        }
        inst->needs_reinit = 0;
    }
    if (MODEL.n_states && h > 0.0) {
        double t_reached = inst->time;
        CVodeSetStopTime(inst->cvode, t_end);
        int flag = CVode(inst->cvode, t_end, inst->y, &t_reached, CV_NORMAL);
        if (flag == CV_ROOT_RETURN) {
            int found[16] = {0};
            CVodeGetRootInfo(inst->cvode, found);
            inst->message[0] = '\0';
            for (int i = 0; i < MODEL.n_roots && i < 16; i++)
                if (found[i]) MODEL.root_failure(inst, t_reached, y, i);
            inst->mode = MODE_ERROR;
            inst->time = t_reached;
            return fail(inst, "stopped at t = %.9g: %s", t_reached, inst->message);
        }
        if (flag < 0) {
            inst->mode = MODE_ERROR;
            return fail(inst, "integration failed at t = %.9g (CVODE flag %d): %s", t_reached, flag,
                        inst->message[0] ? inst->message : "no further detail");
        }
    }
    inst->time = t_end;
    inst->inputs_dirty = 0;
    Status st = commit_outputs(inst, t_end, y);
    if (st != ST_OK) inst->mode = MODE_ERROR;
    return st;
}
