/* FMI 3.0 Co-Simulation API on top of instance.c. Only fmi3* symbols are exported.
 *
 * Every function of fmi3Functions.h is defined (importers such as fmpy bind all of them);
 * the ones outside Co-Simulation with Float64 variables log "... is not supported" and
 * return fmi3Error. The declarations in fmi3Functions.h make the compiler check each
 * signature against the standard. Every message names the fmi3 function it comes from. */
#include <stdlib.h>

#include "fmi3Functions.h"
#include "instance.h"

/* The importer's logger, kept next to the instance it belongs to. */
typedef struct {
    Instance *inst;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} Component;

static void forward_log(void *env, const char *name, Status status, const char *category,
                        const char *message) {
    (void)name; /* the FMI 3 logger has no instance name: the environment identifies it */
    Component *c = env;
    c->logger(c->env, (fmi3Status)status, category, message);
}

/* The instance behind c, told which FMI function runs (for its messages); NULL for a NULL
 * instance, which has no logger to report to. */
static Instance *enter(fmi3Instance c, const char *function) {
    if (!c) return NULL;
    Instance *inst = ((Component *)c)->inst;
    inst_call(inst, function);
    return inst;
}

#define ENTER(function)                  \
    Instance *inst = enter(c, function); \
    if (!inst) return fmi3Error

/* function: the fmi3 function; why: the reason, for the message (may be "") */
static fmi3Status unsupported(fmi3Instance c, const char *function, const char *why) {
    ENTER(function);
    return (fmi3Status)inst_unsupported(inst, why);
}

/* ---------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    ENTER("fmi3SetDebugLogging");
    return (fmi3Status)inst_set_logging(inst, on, n, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging_on,
                                         fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediate_update) {
    (void)resources, (void)visible, (void)early_return_allowed, (void)required,
        (void)intermediate_update;
    if (!logger) return NULL;
    if (event_mode_used) {
        logger(env, fmi3Error, "unsupported",
               "fmi3InstantiateCoSimulation: eventModeUsed = true, but event mode is not "
               "supported (hasEventMode=\"false\"): instantiate with eventModeUsed = false");
        return NULL;
    }
    if (n_required > 0) {
        logger(env, fmi3Error, "unsupported",
               "fmi3InstantiateCoSimulation: nRequiredIntermediateVariables > 0, but no variable "
               "has intermediateUpdate=\"true\"");
        return NULL;
    }
    Component *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = logger;
    c->env = env;
    c->inst = inst_new("fmi3InstantiateCoSimulation", name, token, forward_log, c, logging_on);
    if (!c->inst) {
        free(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logger) {
    (void)name, (void)token, (void)resources, (void)visible, (void)logging_on;
    if (logger) logger(env, fmi3Error, "unsupported", "fmi3InstantiateModelExchange: Model "
                       "Exchange is not supported: this FMU is Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token,
                                               fmi3String resources, fmi3Boolean visible,
                                               fmi3Boolean logging_on, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock) {
    (void)name, (void)token, (void)resources, (void)visible, (void)logging_on,
        (void)clock_update, (void)lock, (void)unlock;
    if (logger) logger(env, fmi3Error, "unsupported", "fmi3InstantiateScheduledExecution: "
                       "Scheduled Execution is not supported: this FMU is Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) {
    if (!c) return;
    inst_free(((Component *)c)->inst);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                       fmi3Float64 t_start, fmi3Boolean stop_defined,
                                       fmi3Float64 t_stop) {
    ENTER("fmi3EnterInitializationMode");
    Status st = inst_setup(inst, tol_defined, tol, t_start, stop_defined, t_stop);
    if (st != ST_OK) return (fmi3Status)st;
    return (fmi3Status)inst_enter_initialization(inst);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    ENTER("fmi3ExitInitializationMode");
    return (fmi3Status)inst_exit_initialization(inst);
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterEventMode", "hasEventMode=\"false\"");
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    ENTER("fmi3Terminate");
    return (fmi3Status)inst_terminate(inst);
}

fmi3Status fmi3Reset(fmi3Instance c) {
    ENTER("fmi3Reset");
    return (fmi3Status)inst_reset(inst);
}

/* ---------------------------------------------------------------- variables */

/* Scalar variables only: one value per value reference. */
static fmi3Status scalars_only(Instance *inst, size_t n, size_t n_values) {
    return (fmi3Status)inst_error(inst, CAT_BAD_ARGUMENT, "nValues = %zu differs from "
                                  "nValueReferences = %zu (every variable is a scalar)", n_values, n);
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t n_values) {
    ENTER("fmi3GetFloat64");
    if (n_values != n) return scalars_only(inst, n, n_values);
    return (fmi3Status)inst_get_real(inst, vr, n, v);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t n_values) {
    ENTER("fmi3SetFloat64");
    if (n_values != n) return scalars_only(inst, n, n_values);
    return (fmi3Status)inst_set_real(inst, vr, n, v);
}

/* The models have Float64 variables only: other types exist for no value reference, so a
 * call with references is an error and one without is a no-op. */
static fmi3Status no_variables(fmi3Instance c, size_t n, const char *function, const char *type) {
    ENTER(function);
    if (n == 0) return fmi3OK;
    return (fmi3Status)inst_error(inst, CAT_BAD_VALUE_REFERENCE, "%zu value reference%s given, but "
                                  "%s has no %s variables", n, n == 1 ? "" : "s", MODEL.name, type);
}

#define NO_GETTER(TYPE)                                                               \
    fmi3Status fmi3Get##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t n, \
                             fmi3##TYPE v[], size_t n_values) {                       \
        (void)vr, (void)v, (void)n_values;                                            \
        return no_variables(c, n, "fmi3Get" #TYPE, #TYPE);                            \
    }
#define NO_SETTER(TYPE)                                                               \
    fmi3Status fmi3Set##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t n, \
                             const fmi3##TYPE v[], size_t n_values) {                 \
        (void)vr, (void)v, (void)n_values;                                            \
        return no_variables(c, n, "fmi3Set" #TYPE, #TYPE);                            \
    }
#define NO_VARIABLES(TYPE) NO_GETTER(TYPE) NO_SETTER(TYPE)

NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(Int32)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)
NO_VARIABLES(Boolean)
NO_VARIABLES(String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary v[], size_t n_values) {
    (void)vr, (void)sizes, (void)v, (void)n_values;
    return no_variables(c, n, "fmi3GetBinary", "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary v[], size_t n_values) {
    (void)vr, (void)sizes, (void)v, (void)n_values;
    return no_variables(c, n, "fmi3SetBinary", "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi3GetClock", "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi3SetClock", "Clock");
}

/* ---------------------------------------------------------------- not supported */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr, (void)n;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies", "");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t element_dependent[], fmi3ValueReference independents[],
                                       size_t element_independents[], fmi3DependencyKind kinds[],
                                       size_t n) {
    (void)dependent, (void)element_dependent, (void)independents, (void)element_independents,
        (void)kinds, (void)n;
    return unsupported(c, "fmi3GetVariableDependencies", "");
}

/* canGetAndSetFMUState, canSerializeFMUState and the derivatives are false */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    (void)s;
    return unsupported(c, "fmi3GetFMUState", "canGetAndSetFMUState=\"false\"");
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {
    (void)s;
    return unsupported(c, "fmi3SetFMUState", "canGetAndSetFMUState=\"false\"");
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {
    (void)s;
    return unsupported(c, "fmi3FreeFMUState", "canGetAndSetFMUState=\"false\"");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size) {
    (void)s, (void)size;
    return unsupported(c, "fmi3SerializedFMUStateSize", "canSerializeFMUState=\"false\"");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t size) {
    (void)s, (void)b, (void)size;
    return unsupported(c, "fmi3SerializeFMUState", "canSerializeFMUState=\"false\"");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t size,
                                   fmi3FMUState *s) {
    (void)b, (void)size, (void)s;
    return unsupported(c, "fmi3DeserializeFMUState", "canSerializeFMUState=\"false\"");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t n_unknowns, const fmi3ValueReference knowns[],
                                        size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                        fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed,
        (void)sensitivity, (void)n_sensitivity;
    return unsupported(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                    size_t n_unknowns, const fmi3ValueReference knowns[],
                                    size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                    fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed,
        (void)sensitivity, (void)n_sensitivity;
    return unsupported(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=\"false\"");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3ExitConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)n, (void)intervals, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)n, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 shifts[]) {
    (void)vr, (void)n, (void)shifts;
    return unsupported(c, "fmi3GetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3GetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[]) {
    (void)vr, (void)n, (void)intervals;
    return unsupported(c, "fmi3SetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr, (void)n, (void)shifts;
    return unsupported(c, "fmi3SetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return unsupported(c, "fmi3EvaluateDiscreteStates", "the model has no discrete states");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need_update,
                                    fmi3Boolean *terminate, fmi3Boolean *nominals_changed,
                                    fmi3Boolean *values_changed, fmi3Boolean *next_defined,
                                    fmi3Float64 *next_time) {
    (void)need_update, (void)terminate, (void)nominals_changed, (void)values_changed,
        (void)next_defined, (void)next_time;
    return unsupported(c, "fmi3UpdateDiscreteStates", "hasEventMode=\"false\"");
}

/* Model Exchange */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterContinuousTimeMode", "Model Exchange");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set_state,
                                       fmi3Boolean *enter_event_mode, fmi3Boolean *terminate) {
    (void)no_set_state, (void)enter_event_mode, (void)terminate;
    return unsupported(c, "fmi3CompletedIntegratorStep", "Model Exchange");
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    (void)t;
    return unsupported(c, "fmi3SetTime", "Model Exchange");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    (void)x, (void)n;
    return unsupported(c, "fmi3SetContinuousStates", "Model Exchange");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    (void)dx, (void)n;
    return unsupported(c, "fmi3GetContinuousStateDerivatives", "Model Exchange");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    (void)z, (void)n;
    return unsupported(c, "fmi3GetEventIndicators", "Model Exchange");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x, (void)n;
    return unsupported(c, "fmi3GetContinuousStates", "Model Exchange");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t n) {
    (void)nominals, (void)n;
    return unsupported(c, "fmi3GetNominalsOfContinuousStates", "Model Exchange");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)n;
    return unsupported(c, "fmi3GetNumberOfEventIndicators", "Model Exchange");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)n;
    return unsupported(c, "fmi3GetNumberOfContinuousStates", "Model Exchange");
}

/* ---------------------------------------------------------------- Co-Simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterStepMode", "hasEventMode=\"false\": the FMU enters Step Mode "
                                               "at fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 v[], size_t n_values) {
    (void)vr, (void)n, (void)orders, (void)v, (void)n_values;
    return unsupported(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_state,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate,
                      fmi3Boolean *early_return, fmi3Float64 *last_successful_time) {
    (void)no_set_state;
    ENTER("fmi3DoStep");
    Status st = inst_do_step(inst, t, h);
    /* no events and no early return; on an error the FMU stays at the time it reached */
    if (event_handling_needed) *event_handling_needed = fmi3False;
    if (terminate) *terminate = st >= ST_ERROR ? fmi3True : fmi3False;
    if (early_return) *early_return = fmi3False;
    if (last_successful_time) *last_successful_time = inst_time(inst);
    return (fmi3Status)st;
}

/* Scheduled Execution */
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock, (void)t;
    return unsupported(c, "fmi3ActivateModelPartition", "Scheduled Execution");
}
