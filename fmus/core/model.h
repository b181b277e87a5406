/* What one FMU model provides to the shared core: its variable table and three callbacks.
 *
 * The core owns the independent variable `time`: value reference VR_TIME = 0, declared and
 * answered by the core (its value is the instance's time; it cannot be set). The model's own
 * variables follow it: ModelSpec.vars[i] has value reference VR_FIRST + i. The model
 * description (FMI 2 and FMI 3) is generated from the same table by describe.c, so the C
 * code and the XML cannot disagree. Every model file defines exactly one
 * `const ModelSpec MODEL`.
 */
#ifndef CORE_MODEL_H
#define CORE_MODEL_H

#include <stddef.h>

#include "stepper.h"

typedef enum { CAUS_INDEPENDENT, CAUS_PARAMETER, CAUS_INPUT, CAUS_OUTPUT } Causality;
typedef enum { VAR_FIXED, VAR_TUNABLE, VAR_CONTINUOUS } Variability;

/* value references: the core's time, then the model's variables (ModelSpec.vars) */
enum { VR_TIME = 0, VR_FIRST = 1 };

typedef struct {
    const char *name;
    Causality causality;
    Variability variability;
    double start;        /* parameters and inputs; ignored for outputs */
    double min, max;     /* allowed range, checked on every set; +-HUGE_VAL for none */
    const char *unit;    /* one of the units in describe.c, or "" */
    const char *description;
} VarInfo;

typedef struct Instance Instance;

/* Return codes of the model callbacks. */
enum { MODEL_OK = 0, MODEL_RECOVERABLE = 1, MODEL_ERROR = -1 };

/* Why a call failed: every error is logged with the FMI log category of its cause class,
 * declared in the model description's <LogCategories>, so that an importer can tell the
 * classes apart without reading the message. The core's classes come first; a model
 * declares its own in ModelSpec.categories, numbered from CAT_MODEL. */
enum {
    CAT_ERROR = 0,         /* logStatusError: an error of no more specific class */
    CAT_BAD_ARGUMENT,      /* badArgument */
    CAT_BAD_CALL_SEQUENCE, /* badCallSequence */
    CAT_BAD_VALUE_REFERENCE, /* badValueReference */
    CAT_BAD_PARAMETER,     /* badParameter */
    CAT_BAD_INPUT,         /* badInput */
    CAT_DOMAIN_LEFT,       /* domainLeft */
    CAT_NON_FINITE,        /* nonFinite */
    CAT_SOLVER_FAILURE,    /* solverFailure */
    CAT_WORK_LIMIT,        /* workLimit */
    CAT_UNSUPPORTED,       /* unsupported */
    CAT_OUT_OF_MEMORY,     /* outOfMemory */
    CAT_MODEL              /* the first of ModelSpec.categories */
};

typedef struct {
    const char *name;        /* the FMI log category, e.g. "riccatiFailure" */
    const char *description; /* what the class of failure means, for <LogCategories> */
} CategoryInfo;

typedef struct {
    const char *name;         /* model identifier: the shared object's name */
    const char *token;        /* FMI 2 guid / FMI 3 instantiationToken */
    const char *description;
    const VarInfo *vars;      /* the model's variables, value references VR_FIRST .. */
    int n_vars;               /* entries of vars (time not counted) */
    int n_states;             /* CVODE states; 0 for an algebraic model */
    const double *state_scale; /* typical magnitude of each state: atol_i = rtol * scale_i */
    StepMethod method;        /* the integrator (core/stepper.h) */
    int max_order;            /* CVODE's maximum order; 0 for its default (12 Adams, 5 BDF) */
    int erk_table;            /* STEP_ERK: the ARKODE Butcher table (an ARKODE_ERKTableID) */
    double erk_safety;        /* STEP_ERK: 0 for ARKODE's step control, else the safety factor
                               * of an I controller (StepperConfig.erk_safety) */
    int comm_first_step;      /* STEP_ERK: a restart between communication steps (an input or a
                               * tunable parameter changed) tries the whole next communication
                               * step as its first internal step (at most first_step, if given):
                               * a one-step method under a held input that changes every step
                               * then takes one internal step per communication step where the
                               * tolerance allows, instead of growing from an estimate */
    size_t data_size;         /* bytes of model-private data per instance: zeroed once at
                               * instantiation, kept across Reset (initialize must set it up) */
    int feedthrough;          /* 1: outputs depend on the inputs directly, so GetReal after
                               * SetReal of an input recomputes them (an algebraic controller) */
    double default_stop, default_step, default_tolerance;

    /* At the end of initialisation: check the parameters (fail with a message naming the
     * offending variable and the allowed range), fill the model data and the initial
     * state y0. */
    int (*initialize)(Instance *inst, double t0, double *y0);
    /* STEP_ERK: the first internal step after initialize, from the model's own time scale
     * (SUNDIALS' estimate is a first-order one). May be NULL: the integrator's estimate. */
    double (*first_step)(Instance *inst);
    /* A tunable parameter or input changed between steps: refresh derived data.
     * May be NULL when nothing derived depends on them. */
    int (*retune)(Instance *inst);
    /* CVODE right-hand side. MODEL_RECOVERABLE makes CVODE retry a smaller step; the last
     * message set with inst_fail is reported if the step fails for good. */
    int (*rhs)(Instance *inst, double t, const double *y, double *ydot);
    /* Fill the output variables at time t from the state y (into inst_out(inst)). */
    int (*outputs)(Instance *inst, double t, const double *y);
    /* 1: the outputs depend on the parameters and inputs only, not on the time (a model
     * without states): a step after which they would be computed again from the same values
     * keeps them. */
    int timeless_outputs;
    /* Outputs computed only when read (diagnostics that cost more than the rest): value
     * references deferred_first .. deferred_end - 1, filled (into inst_out) by
     * deferred_outputs for the outputs of the last successful `outputs` call, at the first
     * GetReal that asks for one of them after it. NULL with an empty range for none. */
    int deferred_first, deferred_end;
    int (*deferred_outputs)(Instance *inst);
    /* Root functions that end the run when they cross zero (leaving the model's domain),
     * evaluated by CVODE between steps. n_roots may be 0. */
    int n_roots;
    int (*roots)(Instance *inst, double t, const double *y, double *g);
    /* Root i crossed zero at t: say why it ends the run (inst_fail, MODEL_ERROR), or return
     * MODEL_OK to go on (a root that only marks an event, e.g. a turning point). */
    int (*on_root)(Instance *inst, double t, const double *y, int i);
    /* Over each piece [t_prev, t] of the trajectory, in order, y the state at t: an accepted
     * internal step, or the part of one up to a communication point and later the rest of it
     * (the pieces never reach past the communication point the FMU is stepping to, so what
     * the model sums over them describes [start, t] only; inst_step gives the internal step
     * the piece lies in, inst_dense the dense output over it). MODEL_ERROR (with inst_fail)
     * ends the run. May be NULL. */
    int (*on_step)(Instance *inst, double t_prev, double t, const double *y);
    /* A communication step from t to t_end has been integrated (the inputs as held over it
     * are the current values), before the outputs at t_end: update what the model sums over
     * the communication steps (e.g. the integral of a held input). May be NULL. */
    int (*on_comm_step)(Instance *inst, double t, double t_end);
    /* Free what the model allocated in its data (at FreeInstance). May be NULL. */
    void (*release)(Instance *inst);
    /* The model's own failure categories (inst_fail_as(inst, CAT_MODEL + i, ...)); may be
     * NULL with n_categories = 0. */
    const CategoryInfo *categories;
    int n_categories;
} ModelSpec;

extern const ModelSpec MODEL;

/* Every variable by value reference, 0 .. model_n_refs() - 1: the core's `time`
 * (VR_TIME), then the model's table. */
int model_n_refs(void);
const VarInfo *model_var(int vr);

/* Access for model code. */
const double *inst_values(const Instance *inst); /* every variable, indexed by value reference */
double *inst_out(Instance *inst);                /* the staging copy outputs are written to */
void *inst_data(Instance *inst);                 /* model-private data */
double inst_tolerance(const Instance *inst);     /* the relative tolerance of the integration */
/* How far the integration may step past the communication point it is stepping to: the
 * defined stop time for a model without inputs (what the core's own stepper does), else
 * -HUGE_VAL (not past it). A second integration in the model that does the same gets internal
 * steps that do not depend on where the communication points fall. */
double inst_step_limit(const Instance *inst);
/* Record why the model failed (printf format); returns MODEL_ERROR for convenience. Where
 * one parameter or input is the cause, name it and its value. The core logs the message with
 * the category of the context (badParameter in initialize and retune, domainLeft in
 * on_root and outputs, solverFailure in rhs); inst_fail_as gives it explicitly. */
int inst_fail(Instance *inst, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int inst_fail_as(Instance *inst, int category, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Check a parameter against a bound the variable table cannot state (e.g. a relation). */
int inst_check(Instance *inst, int ok, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* The last internal step [*t_begin, *t_end] (in on_step: the one its piece lies in). */
void inst_step(Instance *inst, double *t_begin, double *t_end);
/* The solution at t within the last internal step (from on_step); 0 on success. */
int inst_dense(Instance *inst, double t, double *y);
/* The state at t within that step as accurate as the steps (one more step of the method). */
int inst_state_at(Instance *inst, double t, double *y);

#endif
