/* Valgrind driver of the OrbitalStabilizer FMU: a raw C loop over its FMI 2 API (no Python).
 * N designs with Reset in between (each: the orbit, the Riccati passes, the multipliers),
 * each evaluated at 20 states with a DoStep in between; then the error paths (an output
 * before initialisation, a Riccati equation without a periodic solution, no centre, Riccati not converging, a state outside the controller's range),
 * a run with the half-step prediction, and FreeInstance.
 *   stabilizer_loop UNZIPPED_FMU_DIR N    prints "<last u> <T_q> <errors>" */
#define _POSIX_C_SOURCE 200809L
#include "fmi2_driver.h"

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: stabilizer_loop UNZIPPED_FMU_DIR N\n");
        return 2;
    }
    long n = strtol(argv[2], NULL, 10);
    DynLib lib = dyn_open_fmu(argv[1], FMI2_PLATFORM, "OrbitalStabilizer");
    if (!lib) return 1;
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Reset); LOAD(SetReal); LOAD(GetReal); LOAD(DoStep);
    if (!Instantiate || !FreeInstance || !DoStep) return 1;
    int errors = 0;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &errors};
    fmi2Component c = Instantiate("loop", fmi2CoSimulation, "{3e7a1c52-9b64-4d2f-a8e0-5c1b7f2d9e63}",
                                  "", &cb, fmi2False, fmi2False);
    if (!c) return 1;
    const char *dir = argv[1];
    const fmi2ValueReference vr_k[2] = {vref(dir, "k_b"), vref(dir, "k_t")};
    const fmi2ValueReference vr_in[4] = {vref(dir, "x"), vref(dir, "y"), vref(dir, "xdot"), vref(dir, "ydot")};
    const fmi2ValueReference vr_u = vref(dir, "u"), vr_tq = vref(dir, "T_q");
    const fmi2ValueReference vr_passes = vref(dir, "max_passes"), vr_dc = vref(dir, "delay_compensation");
    double u = 0.0, tq = 0.0;
    for (long i = 0; i < n; i++) {
        double k[2] = {0.11 + 0.04 * (double)i / (double)(n > 1 ? n - 1 : 1), 0.0};
        if (i > 0) Reset(c);
        SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        EnterInitializationMode(c);
        SetReal(c, vr_k, 2, k);
        if (ExitInitializationMode(c) != fmi2OK) return 1;
        for (int j = 0; j < 20; j++) {
            double s[4] = {-0.0215 + 0.0008 * j, 0.175 + 1e-4 * (j % 3), 0.01 * (j % 5), -0.001 * (j % 2)};
            SetReal(c, vr_in, 4, s);
            GetReal(c, &vr_u, 1, &u);
            DoStep(c, 1e-3 * j, 1e-3, fmi2True);
        }
    }
    /* error paths */
    double zero[2] = {0.0, 0.0}, one = 2.0, far[4] = {0.1, 0.175, 0.0, 0.0}, good[2] = {0.128323, 0.0};
    /* error 4: an output before initialisation; error 5: a Riccati equation without a
     * periodic solution (a heavy link 4) */
    const fmi2ValueReference vr_jc4 = vref(dir, "Jc_4_ref");
    double heavy = 100.0;
    Reset(c);
    GetReal(c, &vr_u, 1, &u);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, &vr_jc4, 1, &heavy);
    ExitInitializationMode(c);
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, vr_k, 2, zero);
    ExitInitializationMode(c); /* error 1: no centre */
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, vr_k, 2, good);
    SetReal(c, &vr_passes, 1, &one);
    ExitInitializationMode(c); /* error 2: the Riccati passes do not converge */
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    SetReal(c, vr_k, 2, good);
    ExitInitializationMode(c);
    SetReal(c, vr_in, 4, far);
    GetReal(c, &vr_u, 1, &u); /* error 3: x outside the controller's range */
    Reset(c);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    double dc = 5e-4, start[4] = {-0.0215, 0.176, 0.0, 0.0};
    SetReal(c, vr_k, 2, good);
    SetReal(c, &vr_dc, 1, &dc);
    int status = ExitInitializationMode(c);
    SetReal(c, vr_in, 4, start);
    if (GetReal(c, &vr_u, 1, &u) != fmi2OK) status = 1;
    GetReal(c, &vr_tq, 1, &tq);
    FreeInstance(c);
    dyn_close(lib);
    printf("%.17g %.17g %d\n", u, tq, errors);
    return status == fmi2OK && errors == 5 ? 0 : 1;
}
