/* FMI 2.0 Co-Simulation API on top of instance.c. Only fmi2* symbols are exported. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "instance.h"

/* The logger callback of the importer, kept next to the instance it belongs to. */
typedef struct {
    Instance *inst;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} Component;

static void forward_log(void *env, const char *name, Status status, const char *category,
                 const char *message) {
    Component *c = env;
    /* the FMI 2 logger is variadic and treats the message as a format: pass it as "%s" */
    c->logger(c->env, name, (fmi2Status)status, category, "%s", message);
}

/* The instance behind c, told which FMI function runs (for its messages); NULL for a NULL
 * component, which has no logger to report to. */
static Instance *enter(fmi2Component c, const char *function) {
    if (!c) return NULL;
    Instance *inst = ((Component *)c)->inst;
    inst_call(inst, function);
    return inst;
}

#define ENTER(function)                       \
    Instance *inst = enter(c, function);      \
    if (!inst) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resource_location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging_on) {
    (void)resource_location, (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (type != fmi2CoSimulation) {
        char msg[200];
        snprintf(msg, sizeof msg, "fmi2Instantiate: fmuType = %d: %s supports Co-Simulation "
                 "(fmi2CoSimulation = 1) only", (int)type, MODEL.name);
        functions->logger(functions->componentEnvironment, name, fmi2Error, "unsupported", "%s", msg);
        return NULL;
    }
    Component *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->inst = inst_new("fmi2Instantiate", name, guid, forward_log, c, logging_on);
    if (!c->inst) {
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    inst_free(((Component *)c)->inst);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    ENTER("fmi2SetDebugLogging");
    return (fmi2Status)inst_set_logging(inst, on, n, cat);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real t_start, fmi2Boolean stop_defined, fmi2Real t_stop) {
    ENTER("fmi2SetupExperiment");
    return (fmi2Status)inst_setup(inst, tol_defined, tol, t_start, stop_defined, t_stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode");
    return (fmi2Status)inst_enter_initialization(inst);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode");
    return (fmi2Status)inst_exit_initialization(inst);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate");
    return (fmi2Status)inst_terminate(inst);
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset");
    return (fmi2Status)inst_reset(inst);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    ENTER("fmi2GetReal");
    /* FMI 2 has no values to get before the initialization mode (FMI 3 has the start values) */
    if (inst_mode(inst) == MODE_INSTANTIATED)
        return (fmi2Status)inst_error(inst, CAT_BAD_CALL_SEQUENCE, "not allowed in Instantiated "
                                      "(call fmi2EnterInitializationMode first)");
    return (fmi2Status)inst_get_real(inst, vr, n, v);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    ENTER("fmi2SetReal");
    return (fmi2Status)inst_set_real(inst, vr, n, v);
}

/* The models have Real variables only: other types exist for no value reference. */
static fmi2Status no_variables(fmi2Component c, size_t n, const char *function, const char *type) {
    ENTER(function);
    if (n == 0) return fmi2OK;
    return (fmi2Status)inst_error(inst, CAT_BAD_VALUE_REFERENCE, "%zu value reference%s given, but "
                                  "%s has no %s variables", n, n == 1 ? "" : "s", MODEL.name, type);
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *why) {
    ENTER(function);
    return (fmi2Status)inst_unsupported(inst, why);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetInteger", "Integer");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetBoolean", "Boolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetString", "String");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetInteger", "Integer");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetBoolean", "Boolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetString", "String");
}

/* canGetAndSetFMUstate, providesDirectionalDerivative and canInterpolateInputs are false. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate", "canGetAndSetFMUstate=\"false\"");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate", "canGetAndSetFMUstate=\"false\"");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate", "canGetAndSetFMUstate=\"false\"");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s, (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize", "canSerializeFMUstate=\"false\"");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)s, (void)b, (void)size;
    return unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate=\"false\"");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                   fmi2FMUstate *s) {
    (void)b, (void)size, (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate=\"false\"");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=\"false\"");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr, (void)order, (void)v;
    if (n == 0) return c ? fmi2OK : fmi2Error;
    return unsupported(c, "fmi2SetRealInputDerivatives", "inputs are held constant over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)vr, (void)order, (void)v;
    if (n == 0) return c ? fmi2OK : fmi2Error;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state) {
    (void)no_prior_state;
    ENTER("fmi2DoStep");
    return (fmi2Status)inst_do_step(inst, t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "doStep is synchronous");
}

/* Status queries belong to asynchronous stepping, which these FMUs do not do. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k, (void)v;
    return unsupported(c, "fmi2GetStatus", "doStep is synchronous");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    ENTER("fmi2GetRealStatus");
    if (k == fmi2LastSuccessfulTime) {
        if (!v) return (fmi2Status)inst_error(inst, CAT_BAD_ARGUMENT, "value is NULL");
        *v = inst_time(inst);
        return fmi2OK;
    }
    return (fmi2Status)inst_unsupported(inst, "only for fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k, (void)v;
    return unsupported(c, "fmi2GetIntegerStatus", "");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)k, (void)v;
    return unsupported(c, "fmi2GetBooleanStatus", "");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k, (void)v;
    return unsupported(c, "fmi2GetStringStatus", "");
}
