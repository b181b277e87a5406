/* The cross-platform check of the FMU binaries: runs an unzipped FMU's default experiment
 * through its FMI 2 or FMI 3 Co-Simulation API from C, with the call sequence and the
 * communication points of fmpy's simulate_fmu (tolerance and stop time set, no start values,
 * DoStep from t_k to start + (k+1) step, Terminate), then sets one bad parameter value in
 * Initialization Mode, then runs the default experiment again after Reset.
 * The same source is compiled for Linux (it loads binaries/linux64 or x86_64-linux) and, with
 * mingw-w64, for Windows (binaries/win64 or x86_64-windows), so that tests/fmus/test_platforms.py
 * can run the Windows binary of an archive under Wine and compare it with the Linux one.
 *   fmi_run UNZIPPED_FMU_DIR [NAME=VALUE]
 * prints one JSON object:
 *   fmi, model, binary      FMI version (2 or 3), model identifier, the binary it loaded
 *   names, rows, status     "time" and the outputs (model description order), one row per
 *                           communication point (%.17g: the doubles exactly), worst status
 *   bad                     NAME, VALUE, the status of setting it and the messages logged
 *   rerun_status, rerun_identical   the run after Reset, and whether its rows equal the first
 * Exit status 0 when both runs of the default experiment end with OK. */
#include <math.h>
#include <stdarg.h>

#include "driver_common.h"
#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAX_MESSAGES 8

/* ---------------------------------------------------------------- model description */

typedef struct {
    int version;
    char identifier[256], token[256];
    double start, stop, step, tolerance;
    int n_out;
    char (*names)[128];
    unsigned *vr;
} Description;

/* the value of attribute `name` in line (the first occurrence preceded by a space) */
static int attr(const char *line, const char *name, char *buf, size_t size) {
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = strstr(line, key);
    if (!p) return 0;
    p += strlen(key);
    const char *q = strchr(p, '"');
    if (!q || (size_t)(q - p) >= size) return 0;
    memcpy(buf, p, (size_t)(q - p));
    buf[q - p] = '\0';
    return 1;
}

static double attr_number(const char *line, const char *name, double fallback) {
    char buf[64];
    return attr(line, name, buf, sizeof buf) ? strtod(buf, NULL) : fallback;
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 1 << 16, len = 0;
    char *text = malloc(cap);
    size_t got;
    while (text && (got = fread(text + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (cap - len < 2) {
            char *bigger = realloc(text, cap *= 2);
            if (!bigger) free(text);
            text = bigger;
        }
    }
    fclose(f);
    if (text) text[len] = '\0';
    return text;
}

/* One element per line, as fmus/core/describe.c writes it. */
static int read_description(const char *dir, Description *d) {
    char path[4096], buf[256];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *text = read_file(path);
    if (!text) {
        fprintf(stderr, "cannot read %s\n", path);
        return -1;
    }
    memset(d, 0, sizeof *d);
    d->tolerance = 1e-10;
    int n_lines = 1;
    for (const char *p = text; *p; p++) n_lines += *p == '\n';
    d->names = calloc((size_t)n_lines, sizeof *d->names);
    d->vr = calloc((size_t)n_lines, sizeof *d->vr);
    for (char *line = text, *end; line && d->names && d->vr; line = end ? end + 1 : NULL) {
        end = strchr(line, '\n');
        if (end) *end = '\0';
        if (attr(line, "fmiVersion", buf, sizeof buf)) d->version = buf[0] - '0';
        if (!d->token[0]) attr(line, d->version == 3 ? "instantiationToken" : "guid", d->token, sizeof d->token);
        if (strstr(line, "<CoSimulation ")) attr(line, "modelIdentifier", d->identifier, sizeof d->identifier);
        if (strstr(line, "<DefaultExperiment ")) {
            d->start = attr_number(line, "startTime", 0.0);
            d->stop = attr_number(line, "stopTime", 1.0);
            d->step = attr_number(line, "stepSize", 1e-3);
            d->tolerance = attr_number(line, "tolerance", 1e-10);
        }
        if (strstr(line, " causality=\"output\"") && attr(line, "name", d->names[d->n_out], sizeof d->names[0])
            && attr(line, "valueReference", buf, sizeof buf))
            d->vr[d->n_out++] = (unsigned)strtoul(buf, NULL, 10);
    }
    free(text);
    if (!d->names || !d->vr || (d->version != 2 && d->version != 3) || !d->identifier[0] || !d->n_out) {
        fprintf(stderr, "%s: not an FMI 2/3 Co-Simulation description with outputs\n", path);
        return -1;
    }
    return 0;
}

/* ---------------------------------------------------------------- the FMU, FMI 2 or 3 */

typedef struct {
    int n, worst;
    char text[MAX_MESSAGES][1024];
} Log;

static void log_text(Log *log, int status, const char *text) {
    if (status > log->worst) log->worst = status;
    if (log->n < MAX_MESSAGES) snprintf(log->text[log->n++], sizeof log->text[0], "%s", text);
}

/* the FMI 2 logger is variadic: the message is a format */
static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    (void)name, (void)category;
    char text[1024];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    log_text(env, (int)status, text);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    (void)category;
    log_text(env, (int)status, message);
}

typedef struct {
    int version;
    DynLib lib;
    void *c;
    Log log;
    fmi2CallbackFunctions cb;
    fmi2InstantiateTYPE *instantiate2;
    fmi2FreeInstanceTYPE *free2;
    fmi2SetupExperimentTYPE *setup2;
    fmi2EnterInitializationModeTYPE *enter2;
    fmi2ExitInitializationModeTYPE *exit2;
    fmi2TerminateTYPE *terminate2;
    fmi2ResetTYPE *reset2;
    fmi2SetRealTYPE *set2;
    fmi2GetRealTYPE *get2;
    fmi2DoStepTYPE *step2;
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free3;
    fmi3EnterInitializationModeTYPE *enter3;
    fmi3ExitInitializationModeTYPE *exit3;
    fmi3TerminateTYPE *terminate3;
    fmi3ResetTYPE *reset3;
    fmi3SetFloat64TYPE *set3;
    fmi3GetFloat64TYPE *get3;
    fmi3DoStepTYPE *step3;
} Fmu;

#define SYM(f, field, name) (((f)->field = (void *)dyn_sym((f)->lib, name)) != NULL)

static int fmu_load(Fmu *f, const char *dir, const Description *d, char *binary, size_t size) {
    snprintf(binary, size, "binaries/%s/%s%s", d->version == 2 ? FMI2_PLATFORM : FMI3_PLATFORM,
             d->identifier, DYN_SUFFIX);
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, binary);
    memset(f, 0, sizeof *f);
    f->version = d->version;
    if (!(f->lib = dyn_open(path))) {
        dyn_report(path);
        return -1;
    }
    int ok;
    if (d->version == 2) {
        ok = SYM(f, instantiate2, "fmi2Instantiate") && SYM(f, free2, "fmi2FreeInstance")
             && SYM(f, setup2, "fmi2SetupExperiment") && SYM(f, enter2, "fmi2EnterInitializationMode")
             && SYM(f, exit2, "fmi2ExitInitializationMode") && SYM(f, terminate2, "fmi2Terminate")
             && SYM(f, reset2, "fmi2Reset") && SYM(f, set2, "fmi2SetReal") && SYM(f, get2, "fmi2GetReal")
             && SYM(f, step2, "fmi2DoStep");
        fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, &f->log};
        f->cb = cb;
        if (ok) f->c = f->instantiate2("fmi_run", fmi2CoSimulation, d->token, "", &f->cb, fmi2False, fmi2False);
    } else {
        ok = SYM(f, instantiate3, "fmi3InstantiateCoSimulation") && SYM(f, free3, "fmi3FreeInstance")
             && SYM(f, enter3, "fmi3EnterInitializationMode") && SYM(f, exit3, "fmi3ExitInitializationMode")
             && SYM(f, terminate3, "fmi3Terminate") && SYM(f, reset3, "fmi3Reset")
             && SYM(f, set3, "fmi3SetFloat64") && SYM(f, get3, "fmi3GetFloat64") && SYM(f, step3, "fmi3DoStep");
        if (ok) f->c = f->instantiate3("fmi_run", d->token, NULL, fmi3False, fmi3False, fmi3False, fmi3False,
                                       NULL, 0, &f->log, logger3, NULL);
    }
    if (!ok || !f->c) {
        fprintf(stderr, "%s: %s\n", path, ok ? "instantiation failed" : "an FMI function is missing");
        dyn_close(f->lib);
        return -1;
    }
    return 0;
}

static void fmu_free(Fmu *f) {
    if (f->version == 2) f->free2(f->c);
    else f->free3(f->c);
    dyn_close(f->lib);
}

/* setup and Initialization Mode, with the default experiment's tolerance and stop time */
static int fmu_enter(Fmu *f, const Description *d) {
    if (f->version == 3) return (int)f->enter3(f->c, fmi3True, d->tolerance, d->start, fmi3True, d->stop);
    int st = (int)f->setup2(f->c, fmi2True, d->tolerance, d->start, fmi2True, d->stop);
    return st >= fmi2Error ? st : (int)f->enter2(f->c);
}

static int fmu_exit(Fmu *f) { return f->version == 2 ? (int)f->exit2(f->c) : (int)f->exit3(f->c); }
static int fmu_terminate(Fmu *f) { return f->version == 2 ? (int)f->terminate2(f->c) : (int)f->terminate3(f->c); }
static int fmu_reset(Fmu *f) { return f->version == 2 ? (int)f->reset2(f->c) : (int)f->reset3(f->c); }

static int fmu_set(Fmu *f, unsigned vr, double value) {
    return f->version == 2 ? (int)f->set2(f->c, &vr, 1, &value) : (int)f->set3(f->c, &vr, 1, &value, 1);
}

static int fmu_get(Fmu *f, const unsigned *vr, size_t n, double *values) {
    return f->version == 2 ? (int)f->get2(f->c, vr, n, values) : (int)f->get3(f->c, vr, n, values, n);
}

static int fmu_step(Fmu *f, double t, double h) {
    if (f->version == 2) return (int)f->step2(f->c, t, h, fmi2True);
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = t;
    return (int)f->step3(f->c, t, h, fmi3True, &event, &terminate, &early, &last);
}

/* ---------------------------------------------------------------- the runs */

static int close_to(double a, double b) { return fabs(a - b) <= 1e-9 * fmax(fabs(a), fabs(b)); } /* math.isclose */

static size_t max_rows(const Description *d) { return (size_t)ceil((d->stop - d->start) / d->step) + 2; }

/* The default experiment as fmpy's simulate_fmu runs it: rows of (time, outputs). */
static int run(Fmu *f, const Description *d, double *rows, size_t *n_rows) {
    size_t width = 1 + (size_t)d->n_out, cap = max_rows(d);
    int worst = fmu_enter(f, d);
    if (worst < fmi2Error) {
        int st = fmu_exit(f);
        if (st > worst) worst = st;
    }
    double t = d->start;
    *n_rows = 0;
    for (size_t k = 0; worst < fmi2Error && *n_rows < cap; k++) {
        double *row = rows + width * (*n_rows)++;
        row[0] = t;
        int st = fmu_get(f, d->vr, (size_t)d->n_out, row + 1);
        if (st > worst) worst = st;
        if (t > d->stop || close_to(t, d->stop) || worst >= fmi2Error) break;
        double next = d->start + (double)(k + 1) * d->step;
        if (next > d->stop && !close_to(next, d->stop)) next = d->stop;
        st = fmu_step(f, t, next - t);
        if (st > worst) worst = st;
        t = next;
    }
    if (worst < fmi2Error) {
        int st = fmu_terminate(f);
        if (st > worst) worst = st;
    }
    return worst;
}

/* ---------------------------------------------------------------- JSON */

static void json_string(const char *s) {
    putchar('"');
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') printf("\\%c", ch);
        else if (ch < 0x20) printf("\\u%04x", ch);
        else putchar(ch);
    }
    putchar('"');
}

static void json_number(double v) {
    if (isfinite(v)) printf("%.17g", v);
    else printf("null");
}

int main(int argc, char **argv) {
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: fmi_run UNZIPPED_FMU_DIR [NAME=VALUE]\n");
        return 2;
    }
    const char *dir = argv[1];
    Description d;
    Fmu f;
    char binary[512];
    if (read_description(dir, &d) != 0 || fmu_load(&f, dir, &d, binary, sizeof binary) != 0) return 1;
    size_t width = 1 + (size_t)d.n_out, n1 = 0, n2 = 0;
    double *rows = calloc(max_rows(&d) * width, sizeof(double));
    double *again = calloc(max_rows(&d) * width, sizeof(double));
    if (!rows || !again) return 1;

    int status = run(&f, &d, rows, &n1);

    /* a bad parameter value, set in Initialization Mode; then Reset */
    char bad_name[128] = "";
    double bad_value = 0.0;
    int bad_status = 0;
    Log bad_log = {0, 0, {{0}}};
    if (argc == 3) {
        const char *eq = strchr(argv[2], '=');
        if (!eq || (size_t)(eq - argv[2]) >= sizeof bad_name) {
            fprintf(stderr, "expected NAME=VALUE, got %s\n", argv[2]);
            return 2;
        }
        memcpy(bad_name, argv[2], (size_t)(eq - argv[2]));
        bad_value = strtod(eq + 1, NULL);
        fmu_reset(&f);
        fmu_enter(&f, &d);
        f.log.n = 0;
        bad_status = fmu_set(&f, vref(dir, bad_name), bad_value);
        bad_log = f.log;
    }
    fmu_reset(&f);
    int rerun_status = run(&f, &d, again, &n2);
    int identical = n1 == n2 && memcmp(rows, again, n1 * width * sizeof(double)) == 0;
    fmu_free(&f);

    printf("{\"fmi\": %d, \"model\": ", d.version);
    json_string(d.identifier);
    printf(", \"binary\": ");
    json_string(binary);
    printf(",\n \"names\": [\"time\"");
    for (int i = 0; i < d.n_out; i++) {
        printf(", ");
        json_string(d.names[i]);
    }
    printf("],\n \"rows\": [");
    for (size_t r = 0; r < n1; r++) {
        printf(r ? ",\n  [" : "\n  [");
        for (size_t i = 0; i < width; i++) {
            if (i) printf(", ");
            json_number(rows[r * width + i]);
        }
        printf("]");
    }
    printf("],\n \"status\": %d,\n \"bad\": {\"name\": ", status);
    json_string(bad_name);
    printf(", \"value\": ");
    json_number(bad_value);
    printf(", \"status\": %d, \"messages\": [", bad_status);
    for (int i = 0; i < bad_log.n; i++) {
        if (i) printf(", ");
        json_string(bad_log.text[i]);
    }
    printf("]},\n \"rerun_status\": %d, \"rerun_identical\": %s}\n", rerun_status, identical ? "true" : "false");
    free(rows);
    free(again);
    free(d.names);
    free(d.vr);
    return status == 0 && rerun_status == 0 ? 0 : 1;
}
