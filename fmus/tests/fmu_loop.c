/* The floor of the per-design cost: a raw C loop over the FMI 2 API of the ZeroDynamics
 * shared object (no Python). Each evaluation is Reset, SetupExperiment, Initialization with
 * new k_b, k_t, one DoStep over [0, T_r], GetReal(J1). Also the valgrind driver: it runs
 * failing designs, misuse (NULL GUID, bad arguments, tiny steps, stopTime), the Reset that
 * follows, and frees everything.
 *   fmu_loop UNZIPPED_FMU_DIR N_EVALUATIONS     prints "<seconds per evaluation> <last J1>" */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <time.h>

#include "fmi2_driver.h"

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: fmu_loop UNZIPPED_FMU_DIR N\n");
        return 2;
    }
    long n = strtol(argv[2], NULL, 10);
    DynLib lib = dyn_open_fmu(argv[1], FMI2_PLATFORM, "ZeroDynamics");
    if (!lib) return 1;
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Reset); LOAD(SetReal); LOAD(GetReal); LOAD(DoStep);
    LOAD(SetDebugLogging);
    if (!Instantiate || !FreeInstance || !DoStep) {
        fprintf(stderr, "missing FMI symbols\n");
        return 1;
    }
    int errors = 0;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &errors};
    fmi2Component c = Instantiate("loop", fmi2CoSimulation, "{9d4c7b36-2e58-4a0f-b1c3-6f8e2d5a7c02}",
                                  "", &cb, fmi2False, fmi2False);
    if (!c) return 1;
    const fmi2ValueReference vr_k[2] = {vref(argv[1], "k_b"), vref(argv[1], "k_t")};
    const fmi2ValueReference vr_db = vref(argv[1], "delta_b"), vr_j1 = vref(argv[1], "J1");
    struct timespec t0, t1;
    double j1 = 0.0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long i = 0; i < n; i++) {
        double k[2] = {0.1 + 0.5 * (double)(i % 97) / 97.0, 0.3 * (double)(i % 13) / 13.0};
        if (i > 0) Reset(c);
        SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        EnterInitializationMode(c);
        SetReal(c, vr_k, 2, k);
        ExitInitializationMode(c);
        if (DoStep(c, 0.0, 0.4579, fmi2True) == fmi2OK) GetReal(c, &vr_j1, 1, &j1);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    /* error paths, for valgrind: a rejected value, an infeasible design, then a good run */
    double bad = -1.0, light = 0.01, ok[2] = {0.1283, 0.0};
    Reset(c);
    SetReal(c, vr_k, 1, &bad);
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, &vr_db, 1, &light);
    ExitInitializationMode(c);
    DoStep(c, 0.0, 0.4579, fmi2True);
    /* misuse, for valgrind: a NULL GUID, an unknown log category, a NaN communication point,
     * NULL value references, tiny steps, a step past the stop time (5 more errors) */
    if (Instantiate("loop", fmi2CoSimulation, NULL, "", &cb, fmi2False, fmi2False)) return 1;
    fmi2String unknown[1] = {"noSuchCategory"};
    SetDebugLogging(c, fmi2True, 1, unknown);
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 0.1);
    EnterInitializationMode(c);
    ExitInitializationMode(c);
    DoStep(c, NAN, 0.01, fmi2True);
    GetReal(c, NULL, 1, &j1);
    DoStep(c, 0.0, 1e-300, fmi2True);
    DoStep(c, 1e-300, 0.05, fmi2True);
    DoStep(c, 0.05, 0.1, fmi2True);
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, vr_k, 2, ok);
    ExitInitializationMode(c);
    int status = DoStep(c, 0.0, 0.4579, fmi2True);
    GetReal(c, &vr_j1, 1, &j1);
    FreeInstance(c);
    dyn_close(lib);
    double dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("%.9g %.17g %d\n", n > 0 ? dt / (double)n : 0.0, j1, status);
    return status == fmi2OK && errors == 7 ? 0 : 1;
}
