/* The step loop of pipeline.cosim.system.Master in C (pipeline/cosim/fast_loop.py drives it).
 *
 * The caller (Python, through ctypes) has instantiated, initialised and done the initial
 * exchange of every component with fmpy; this loop only makes the per-step FMI calls, through
 * the function pointers fmpy loaded from each FMU's shared library, so any FMI 2 or FMI 3
 * Co-Simulation FMU can be a component. Per step k = 1..n, from t = (k - 1) h:
 *
 *   gauss-seidel  for each component in order: set its inputs from the bus, doStep(t_c, h),
 *                 read its outputs into the bus;
 *   jacobi        every component steps, then every component's outputs are read, then every
 *                 component's inputs are set;
 *
 * then row k = (k h, bus[columns[0]], bus[columns[1]], ...). t_c is the component's own time
 * (it advances by h after each successful step; a component kept from an earlier run starts
 * elsewhere than 0). The arithmetic is the Python master's, operation for operation (k h,
 * (k - 1) h + h, t_c += h), so the rows are bitwise the same.
 *
 * A status above Warning (what fmpy raises on) stops the loop: the failure says which step,
 * component and call, the status, the time the Python master reports, the component's time
 * and how many lines the FMU had logged before the call (the Python logger keeps that count,
 * so the caller can quote exactly what the failing call logged). No global state, no
 * allocation: every buffer is the caller's.
 *
 * Given a `seconds` array, the loop also adds up the wall time of each component's set, doStep
 * and get calls (CLOCK_MONOTONIC around each): what the FMUs themselves cost, against which
 * the loop's own cost is measured. Without it, no clock is read.
 */

#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c11 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

/* The FMI signatures (fmi2Functions.h, fmi3Functions.h): statuses are C enums (int),
 * fmi2Boolean is int, fmi3Boolean is bool, value references are unsigned int. */
typedef int (*fmi2_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*fmi2_get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*fmi2_do_step)(void *, double, double, int);
typedef int (*fmi3_set_float64)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*fmi3_get_float64)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*fmi3_do_step)(void *, double, double, bool, bool *, bool *, bool *, double *);

enum { FL_GAUSS_SEIDEL = 0, FL_JACOBI = 1 };
enum { FL_SET = 0, FL_STEP = 1, FL_GET = 2 };
enum { FL_WARNING = 1 }; /* fmi2Warning == fmi3Warning */

/* One component (mirrored by fast_loop.py's _Component). */
typedef struct {
    int64_t fmi_version;         /* 2 or 3 */
    void *set;                   /* fmi2SetReal or fmi3SetFloat64 */
    void *get;                   /* fmi2GetReal or fmi3GetFloat64 */
    void *do_step;               /* fmi2DoStep or fmi3DoStep */
    void *instance;              /* the fmi2Component / fmi3Instance */
    const int64_t *log_count;    /* lines the FMU has logged so far */
    double time;                 /* in: the component's time; out: after its last step */
    int64_t n_inputs;            /* connected inputs, */
    const unsigned int *input_vrs; /* their value references, */
    const int64_t *input_slots;  /* the bus slots they are set from, */
    double *input_values;        /* and room for n_inputs values */
    int64_t n_reads;             /* outputs read after each step, */
    const unsigned int *read_vrs; /* their value references; read into */
    int64_t read_offset;         /* bus[read_offset .. read_offset + n_reads) */
} fl_component;

/* Where the loop stopped (mirrored by fast_loop.py's _Failure). */
typedef struct {
    int64_t step;            /* k of the failing step, 1..n */
    int64_t component;       /* its index */
    int64_t call;            /* FL_SET, FL_STEP or FL_GET */
    int64_t status;          /* the FMI status the call returned */
    double time;             /* the master's time of the call */
    double component_time;   /* the component's time before the call */
    int64_t log_mark;        /* lines its FMU had logged before the call */
} fl_failure;

static int set_inputs(fl_component *c, const double *bus) {
    if (c->n_inputs == 0) return 0;
    for (int64_t i = 0; i < c->n_inputs; i++) c->input_values[i] = bus[c->input_slots[i]];
    size_t n = (size_t)c->n_inputs;
    if (c->fmi_version == 3)
        return ((fmi3_set_float64)c->set)(c->instance, c->input_vrs, n, c->input_values, n);
    return ((fmi2_set_real)c->set)(c->instance, c->input_vrs, n, c->input_values);
}

static int do_step(fl_component *c, double h) {
    if (c->fmi_version == 3) {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        /* noSetFMUStatePriorToCurrentPoint = true, as fmpy's FMU3Slave.doStep passes */
        return ((fmi3_do_step)c->do_step)(c->instance, c->time, h, true, &event, &terminate,
                                          &early, &last);
    }
    return ((fmi2_do_step)c->do_step)(c->instance, c->time, h, 1); /* fmi2True, as fmpy */
}

static int read_outputs(fl_component *c, double *bus) {
    if (c->n_reads == 0) return 0;
    size_t n = (size_t)c->n_reads;
    double *into = bus + c->read_offset;
    if (c->fmi_version == 3)
        return ((fmi3_get_float64)c->get)(c->instance, c->read_vrs, n, into, n);
    return ((fmi2_get_real)c->get)(c->instance, c->read_vrs, n, into);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One call of component i; false (and `failure` filled in) when it failed. */
static bool call(fl_component *comps, int64_t i, int64_t what, int64_t k, double t, double h,
                 double *bus, fl_failure *failure, double *seconds) {
    fl_component *c = &comps[i];
    int64_t mark = *c->log_count;
    double before = c->time;
    double start = seconds ? now() : 0.0;
    int status = what == FL_SET ? set_inputs(c, bus)
                 : what == FL_STEP ? do_step(c, h)
                                   : read_outputs(c, bus);
    if (seconds) seconds[3 * i + what] += now() - start;
    if (status > FL_WARNING) {
        failure->step = k;
        failure->component = i;
        failure->call = what;
        failure->status = status;
        failure->time = t;
        failure->component_time = before;
        failure->log_mark = mark;
        return false;
    }
    if (what == FL_STEP) c->time += h;
    return true;
}

/* Steps 1..n into rows[1..n] (rows[0], the bus and every component's time are the caller's,
 * after its initial exchange). Returns the number of steps completed: n, or k - 1 when step k
 * failed (then `failure` says where). A negative value is a bad argument. `seconds`, if not
 * NULL, has 3 n_comps doubles: the time of component i's set, doStep and get calls is added
 * to seconds[3 i], seconds[3 i + 1] and seconds[3 i + 2]. */
__attribute__((visibility("default"))) int64_t fl_run(fl_component *comps, int64_t n_comps,
                                                      int64_t order, int64_t n, double h,
                                                      double *bus, const int64_t *columns,
                                                      int64_t n_columns, double *rows,
                                                      fl_failure *failure, double *seconds) {
    if (!comps || n_comps < 0 || n < 0 || !bus || !rows || !failure || (n_columns && !columns))
        return -1;
    if (order != FL_GAUSS_SEIDEL && order != FL_JACOBI) return -2;
    int64_t width = 1 + n_columns;
    for (int64_t k = 1; k <= n; k++) {
        double t = (double)(k - 1) * h;
        if (order == FL_GAUSS_SEIDEL) {
            for (int64_t i = 0; i < n_comps; i++) {
                if (!call(comps, i, FL_SET, k, t, h, bus, failure, seconds) ||
                    !call(comps, i, FL_STEP, k, t, h, bus, failure, seconds) ||
                    !call(comps, i, FL_GET, k, t, h, bus, failure, seconds))
                    return k - 1;
            }
        } else {
            double next = t + h; /* the Python master's t + h, not k h */
            for (int64_t i = 0; i < n_comps; i++)
                if (!call(comps, i, FL_STEP, k, t, h, bus, failure, seconds)) return k - 1;
            for (int64_t i = 0; i < n_comps; i++)
                if (!call(comps, i, FL_GET, k, next, h, bus, failure, seconds)) return k - 1;
            for (int64_t i = 0; i < n_comps; i++)
                if (!call(comps, i, FL_SET, k, next, h, bus, failure, seconds)) return k - 1;
        }
        double *row = rows + k * width;
        row[0] = (double)k * h;
        for (int64_t j = 0; j < n_columns; j++) row[1 + j] = bus[columns[j]];
    }
    return n;
}
