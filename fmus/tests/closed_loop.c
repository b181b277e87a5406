/* The closed loop of the stabilization study as a raw C loop over the FMI 2 API of the
 * Mechanism and OrbitalStabilizer shared objects (no Python): the cost of one communication
 * step of each FMU, and the loop's results for the accuracy checks of the integrators.
 * The exchange is the pipeline's Gauss-Seidel order (pipeline/cosim/system.py, ClosedLoop):
 * each step sets the plant's u, steps the plant, reads its state, sets the controller's
 * inputs, steps the controller, reads u. Every run is Reset, initialisation, the initial
 * exchange and n_steps steps; the timings are the least over the repeats of the sums over
 * the steps of each FMU's calls.
 *   closed_loop PLANT_DIR CONTROLLER_DIR N_STEPS H DELAY REPEATS [K_B K_T DELTA_B DELTA_T
 *               [DX DY [TRAJECTORY_FILE]]]
 * DELAY: 1 sets the controller's delay_compensation to H / 2, 0 leaves it off. The start is
 * (x_start + DX, r_y + DY, 0, 0) of the controller's orbit (default DX = 0.002, DY = 0.001).
 * The environment variable PLANT_RTOL sets the plant's tolerance (default 1e-10).
 * Prints "<plant us/step> <controller us/step> <final dist> <final u> <max |u|>"; the
 * trajectory file gets "t x y xdot ydot u dist" per communication point (%.17g). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <time.h>

#include "fmi2_driver.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define CHECK(call)                                                                     \
    do {                                                                                \
        if ((call) != fmi2OK) {                                                         \
            fprintf(stderr, "%s failed at step %ld\n", #call, k);                      \
            return 1;                                                                   \
        }                                                                               \
    } while (0)

/* the FMI 2 functions of one shared object */
typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2ResetTYPE *Reset;
    fmi2SetRealTYPE *SetReal;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
} Api;

#define SYM(api, lib, sym) ((api)->sym = (fmi2##sym##TYPE *)dyn_sym(lib, "fmi2" #sym)) != NULL

static int load(Api *a, DynLib lib) {
    return SYM(a, lib, Instantiate) && SYM(a, lib, FreeInstance) && SYM(a, lib, SetupExperiment) &&
           SYM(a, lib, EnterInitializationMode) && SYM(a, lib, ExitInitializationMode) &&
           SYM(a, lib, Reset) && SYM(a, lib, SetReal) && SYM(a, lib, GetReal) && SYM(a, lib, DoStep);
}

static void line(FILE *f, double t, const double st[4], const double cu[2]) {
    if (f) fprintf(f, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t, st[0], st[1], st[2], st[3], cu[0], cu[1]);
}

int main(int argc, char **argv) {
    if (argc != 7 && argc != 11 && argc != 13 && argc != 14) {
        fprintf(stderr, "usage: closed_loop PLANT_DIR CONTROLLER_DIR N_STEPS H DELAY REPEATS "
                        "[K_B K_T DELTA_B DELTA_T [DX DY [TRAJECTORY_FILE]]]\n");
        return 2;
    }
    const char *pdir = argv[1], *cdir = argv[2];
    long n = strtol(argv[3], NULL, 10), repeats = strtol(argv[6], NULL, 10);
    double h = strtod(argv[4], NULL);
    int delay = atoi(argv[5]);
    double design[4] = {0.128323, 0.0, 0.02, 0.02}, dx = 0.002, dy = 0.001;
    if (argc >= 11)
        for (int i = 0; i < 4; i++) design[i] = strtod(argv[7 + i], NULL);
    if (argc >= 13) dx = strtod(argv[11], NULL), dy = strtod(argv[12], NULL);
    const char *traj = argc == 14 ? argv[13] : NULL;
    const char *rtol_env = getenv("PLANT_RTOL"); /* the plant's tolerance, 1e-10 by default */
    double rtol = rtol_env ? strtod(rtol_env, NULL) : 1e-10;

    char so[4096];
    Api P, C;
    snprintf(so, sizeof so, "%s/binaries/" FMI2_PLATFORM "/Mechanism" DYN_SUFFIX, pdir);
    DynLib plib = dyn_open(so);
    if (!plib) return dyn_report(so), 1;
    if (!load(&P, plib)) return fprintf(stderr, "missing FMI symbols in %s\n", so), 1;
    snprintf(so, sizeof so, "%s/binaries/" FMI2_PLATFORM "/OrbitalStabilizer" DYN_SUFFIX, cdir);
    DynLib clib = dyn_open(so);
    if (!clib) return dyn_report(so), 1;
    if (!load(&C, clib)) return fprintf(stderr, "missing FMI symbols in %s\n", so), 1;

    int errors = 0;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &errors};
    fmi2Component p = P.Instantiate("plant", fmi2CoSimulation, "{5b1f0e2a-8c1d-4f3e-9a61-7d2c0b9e4a01}",
                                    "", &cb, fmi2False, fmi2False);
    fmi2Component c = C.Instantiate("controller", fmi2CoSimulation,
                                    "{3e7a1c52-9b64-4d2f-a8e0-5c1b7f2d9e63}", "", &cb, fmi2False,
                                    fmi2False);
    if (!p || !c) return 1;
    const char *dnames[4] = {"k_b", "k_t", "delta_b", "delta_t"};
    fmi2ValueReference p_design[4], c_design[4];
    for (int i = 0; i < 4; i++) p_design[i] = vref(pdir, dnames[i]), c_design[i] = vref(cdir, dnames[i]);
    const fmi2ValueReference p_start[4] = {vref(pdir, "x_start"), vref(pdir, "y_start"),
                                           vref(pdir, "xdot_start"), vref(pdir, "ydot_start")};
    const fmi2ValueReference p_u = vref(pdir, "u");
    const fmi2ValueReference p_out[4] = {vref(pdir, "x"), vref(pdir, "y"), vref(pdir, "xdot"),
                                         vref(pdir, "ydot")};
    const fmi2ValueReference c_in[4] = {vref(cdir, "x"), vref(cdir, "y"), vref(cdir, "xdot"),
                                        vref(cdir, "ydot")};
    const fmi2ValueReference c_out[2] = {vref(cdir, "u"), vref(cdir, "dist")};
    const fmi2ValueReference c_orbit[2] = {vref(cdir, "r_y"), vref(cdir, "x_start")};
    const fmi2ValueReference c_delay = vref(cdir, "delay_compensation");
    const fmi2ValueReference p_deferred[2] = {vref(pdir, "q1"), vref(pdir, "E")};
    const fmi2ValueReference c_deferred[2] = {vref(cdir, "x_orbit"), vref(cdir, "g_e")};
    double best_p = HUGE_VAL, best_c = HUGE_VAL, dist = 0.0, u_end = 0.0, u_peak = 0.0;
    long k = -1;
    for (long r = 0; r < repeats; r++) {
        if (r > 0) P.Reset(p), C.Reset(c);
        double orbit[2], dc = delay ? h / 2 : 0.0;
        CHECK(C.SetupExperiment(c, fmi2True, 1e-10, 0.0, fmi2False, 0.0));
        CHECK(C.EnterInitializationMode(c));
        CHECK(C.SetReal(c, c_design, 4, design));
        CHECK(C.SetReal(c, &c_delay, 1, &dc));
        CHECK(C.ExitInitializationMode(c));
        CHECK(C.GetReal(c, c_orbit, 2, orbit));
        double start[4] = {orbit[1] + dx, orbit[0] + dy, 0.0, 0.0};
        CHECK(P.SetupExperiment(p, fmi2True, rtol, 0.0, fmi2False, 0.0));
        CHECK(P.EnterInitializationMode(p));
        CHECK(P.SetReal(p, p_design, 4, design));
        CHECK(P.SetReal(p, p_start, 4, start));
        CHECK(P.ExitInitializationMode(p));
        FILE *f = traj && r == 0 ? fopen(traj, "w") : NULL;
        double st[4], cu[2];
        /* the initial exchange */
        CHECK(P.GetReal(p, p_out, 4, st));
        CHECK(C.SetReal(c, c_in, 4, st));
        CHECK(C.GetReal(c, c_out, 2, cu));
        line(f, 0.0, st, cu);
        double tp = 0.0, tc = 0.0;
        u_peak = fabs(cu[0]);
        for (k = 0; k < n; k++) {
            double t = (double)k * h, a = now();
            CHECK(P.SetReal(p, &p_u, 1, cu));
            CHECK(P.DoStep(p, t, h, fmi2True));
            CHECK(P.GetReal(p, p_out, 4, st));
            double b = now();
            CHECK(C.SetReal(c, c_in, 4, st));
            CHECK(C.DoStep(c, t, h, fmi2True));
            CHECK(C.GetReal(c, c_out, 2, cu));
            double e = now();
            tp += b - a, tc += e - b;
            u_peak = fmax(u_peak, fabs(cu[0]));
            line(f, (double)(k + 1) * h, st, cu);
        }
        if (f) fclose(f);
        /* the outputs computed only when read (not timed): the plant's joint angles and
         * energy, the controller's orbit point and transverse terms */
        double deferred[4];
        CHECK(P.GetReal(p, p_deferred, 2, deferred));
        CHECK(C.GetReal(c, c_deferred, 2, deferred + 2));
        for (int i = 0; i < 4; i++)
            if (!isfinite(deferred[i])) return fprintf(stderr, "deferred output %d not finite\n", i), 1;
        best_p = fmin(best_p, tp), best_c = fmin(best_c, tc);
        dist = cu[1], u_end = cu[0];
    }
    P.FreeInstance(p);
    C.FreeInstance(c);
    dyn_close(clib);
    dyn_close(plib);
    printf("%.4f %.4f %.17g %.17g %.17g\n", 1e6 * best_p / (double)n, 1e6 * best_c / (double)n,
           dist, u_end, u_peak);
    return errors ? 1 : 0;
}
