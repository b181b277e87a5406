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

static Instance *I_(fmi2Component c) { return ((Component *)c)->inst; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resource_location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging_on) {
    (void)resource_location, (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (type != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "%s supports Co-Simulation only", MODEL.name);
        return NULL;
    }
    Component *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->inst = inst_new(name, guid, forward_log, c, logging_on);
    if (!c->inst) {
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    inst_free(I_(c));
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)n, (void)cat;
    inst_set_logging(I_(c), on);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real t_start, fmi2Boolean stop_defined, fmi2Real t_stop) {
    return (fmi2Status)inst_setup(I_(c), tol_defined, tol, t_start, stop_defined, t_stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)inst_enter_initialization(I_(c));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)inst_exit_initialization(I_(c));
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)inst_terminate(I_(c)); }
fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)inst_reset(I_(c)); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    return (fmi2Status)inst_get_real(I_(c), vr, n, v);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    return (fmi2Status)inst_set_real(I_(c), vr, n, v);
}

/* The models have Real variables only: other types exist for no value reference. */
static fmi2Status no_variables(fmi2Component c, size_t n, const char *function) {
    return n == 0 ? fmi2OK : (fmi2Status)inst_unsupported(I_(c), function);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetInteger (the model has no Integer variables)");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetBoolean (the model has no Boolean variables)");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2GetString (the model has no String variables)");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetInteger (the model has no Integer variables)");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetBoolean (the model has no Boolean variables)");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)vr, (void)v;
    return no_variables(c, n, "fmi2SetString (the model has no String variables)");
}

/* canGetAndSetFMUstate, providesDirectionalDerivative and canInterpolateInputs are false. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s, (void)size;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)s, (void)b, (void)size;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                   fmi2FMUstate *s) {
    (void)b, (void)size, (void)s;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr, (void)order, (void)v;
    return no_variables(c, n, "fmi2SetRealInputDerivatives (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)vr, (void)order, (void)v;
    return no_variables(c, n, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state) {
    (void)no_prior_state;
    return (fmi2Status)inst_do_step(I_(c), t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return (fmi2Status)inst_unsupported(I_(c), "fmi2CancelStep (doStep is synchronous)");
}

/* Status queries belong to asynchronous stepping, which these FMUs do not do. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k, (void)v;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k == fmi2LastSuccessfulTime) {
        *v = inst_time(I_(c));
        return fmi2OK;
    }
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetRealStatus (only fmi2LastSuccessfulTime)");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k, (void)v;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)k, (void)v;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k, (void)v;
    return (fmi2Status)inst_unsupported(I_(c), "fmi2GetStringStatus");
}
