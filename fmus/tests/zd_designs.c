/* The raw C loop over the FMI 2 API of the ZeroDynamics shared object, one design at a time:
 * the benchmark floor per design, and an evaluation path with no Python in it.
 *   zd_designs UNZIPPED_FMU_DIR REPEATS [TOLERANCE] < designs
 * Each input line holds k_b k_t delta_b delta_t. For each design: Reset, SetupExperiment,
 * Initialization with the design, one DoStep over [0, T_r], GetReal of the costs; repeated
 * REPEATS times, the median wall time is printed with the outputs:
 *   <seconds> <status 0 ok | 1 rejected> accuracy energy J1 tau_peak alpha_margin dyad_margin
 * (nan for an output an older build of the FMU does not have: the benchmark runs both). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <time.h>

#include "fmi2_driver.h"

/* the value reference of an output, or -1 if this FMU has none of that name (an older build) */
static long vref_or_none(const char *dir, const char *name) {
    char md[4096], key[256], line[4096];
    snprintf(md, sizeof md, "%s/modelDescription.xml", dir);
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    FILE *f = fopen(md, "r");
    long vr = -1;
    while (f && fgets(line, sizeof line, f)) {
        char *p = strstr(line, key);
        if (p) vr = strtol(p + strlen(key), NULL, 10);
    }
    if (f) fclose(f);
    return vr;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: zd_designs UNZIPPED_FMU_DIR REPEATS [TOLERANCE] < designs\n");
        return 2;
    }
    int repeats = atoi(argv[2]);
    if (repeats < 1 || repeats > 1000) repeats = 1;
    double tol = argc > 3 ? strtod(argv[3], NULL) : 0.0;
    DynLib lib = dyn_open_fmu(argv[1], FMI2_PLATFORM, "ZeroDynamics");
    if (!lib) return 1;
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Reset); LOAD(SetReal); LOAD(GetReal); LOAD(DoStep);
    if (!Instantiate || !FreeInstance || !DoStep) {
        fprintf(stderr, "missing FMI symbols\n");
        return 1;
    }
    int errors = 0;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &errors};
    fmi2Component c = Instantiate("designs", fmi2CoSimulation,
                                  "{9d4c7b36-2e58-4a0f-b1c3-6f8e2d5a7c02}", "", &cb, fmi2False,
                                  fmi2False);
    if (!c) return 1;
    const char *in_names[4] = {"k_b", "k_t", "delta_b", "delta_t"};
    const char *out_names[6] = {"accuracy", "energy", "J1", "tau_peak", "alpha_margin", "dyad_margin"};
    fmi2ValueReference vr_in[4], vr_out[6];
    long found[6];
    size_t n_out = 0;
    for (int i = 0; i < 4; i++) vr_in[i] = vref(argv[1], in_names[i]);
    for (int i = 0; i < 6; i++) {
        found[i] = vref_or_none(argv[1], out_names[i]);
        if (found[i] >= 0) vr_out[n_out++] = (fmi2ValueReference)found[i];
    }
    double p[4], times[1000];
    while (scanf("%lf %lf %lf %lf", &p[0], &p[1], &p[2], &p[3]) == 4) {
        double got[6] = {0}, out[6];
        int status = 0;
        for (int r = 0; r < repeats; r++) {
            struct timespec t0, t1;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            Reset(c);
            SetupExperiment(c, tol > 0.0, tol, 0.0, fmi2False, 0.0);
            EnterInitializationMode(c);
            SetReal(c, vr_in, 4, p);
            status = ExitInitializationMode(c) != fmi2OK || DoStep(c, 0.0, 0.4579, fmi2True) != fmi2OK;
            if (!status) GetReal(c, vr_out, n_out, got);
            clock_gettime(CLOCK_MONOTONIC, &t1);
            times[r] = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        }
        qsort(times, (size_t)repeats, sizeof times[0], cmp);
        for (int i = 0, k = 0; i < 6; i++) out[i] = found[i] >= 0 ? got[k++] : NAN;
        printf("%.6e %d %.17g %.17g %.17g %.17g %.17g %.17g\n", times[repeats / 2], status, out[0],
               out[1], out[2], out[3], out[4], out[5]);
    }
    FreeInstance(c);
    dyn_close(lib);
    return 0;
}
