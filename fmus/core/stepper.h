/* One interface to the SUNDIALS integrators an FMU uses: CVODE (Adams or BDF, dense Newton)
 * and ARKODE ERKStep (explicit Runge-Kutta with an embedded error estimate).
 *
 * A stepper owns its SUNDIALS memory (created once, re-initialised by stepper_start, so an
 * FMU keeps it across Reset) and integrates y' = f(t, y) from stepper_start to each
 * stepper_advance target. It never steps past the advance's stop time; below it, it may
 * step past the target and compute the state there separately (one step of the same method
 * from the last step's start), so that where the communication points fall does not change
 * the internal steps (and hence the result at the stop time).
 * Every advance is bounded: at most max_steps internal steps and max_rhs right-hand-side
 * evaluations, so a failing problem ends in an error, never in a hang (stepper_limit instead
 * bounds all the advances of a stage together). An optional on_step callback sees the
 * trajectory in consecutive pieces [t_prev, t], never past the target of the advance: each
 * accepted internal step, split where a target falls inside it (the part up to the target
 * when the advance returns there, the rest before the next internal step); y is the state at
 * t (at a target, as accurate as the steps). It may read the dense output over the internal
 * step containing the piece (stepper_dky, stepper_step), and can end the advance with an
 * error. A root function crossing past the target is returned by the advance whose target
 * reaches it: what an advance reports never lies beyond its target.
 * With native_loop, an advance is the integrator's own call to t_end (CVODE's CV_NORMAL),
 * never stepping past t_stop, which may lie beyond t_end: the state at t_end is then its
 * interpolation, and the first step is sized for the first target, as in SUNDIALS. Such a
 * stepper may also integrate backward (t_end, t_stop < t).
 */
#ifndef CORE_STEPPER_H
#define CORE_STEPPER_H

#include <stddef.h>

typedef enum {
    STEP_CVODE_ADAMS, /* variable order Adams-Moulton, Newton with a dense linear solve */
    STEP_CVODE_BDF,   /* BDF for stiff problems, same linear algebra */
    STEP_CVODE_ADAMS_FP, /* Adams-Moulton with fixed-point iteration: no Jacobian, no solve */
    STEP_ERK          /* ARKODE ERKStep, explicit embedded Runge-Kutta pair (erk_table) */
} StepMethod;

/* Pairs ARKODE 6 does not ship (core/erk_tables.h): Prince-Dormand RK8(7)13M and DOP853
 * with its 5th-order embedding. */
#define STEPPER_ERK_PD87 (-2)
#define STEPPER_ERK_DOP853 (-3)
/* ARKODE's Dormand-Prince 5(4) (ARKODE_DORMAND_PRINCE_7_4_5), for a model that names no
 * SUNDIALS header */
#define STEPPER_ERK_DP54 (-4)

/* Return codes of the callbacks (as SUNDIALS: > 0 asks for a smaller step). */
enum { STEPPER_CB_OK = 0, STEPPER_CB_RECOVERABLE = 1, STEPPER_CB_FAIL = -1 };

typedef struct {
    int (*rhs)(void *user, double t, const double *y, double *ydot);
    /* n_roots root functions: an advance returns at each zero crossing; may be NULL */
    int (*roots)(void *user, double t, const double *y, double *g);
    /* over each piece [t_prev, t] of the trajectory (see above), y the state at t; may be NULL */
    int (*on_step)(void *user, double t_prev, double t, const double *y);
} StepperCallbacks;

typedef struct {
    StepMethod method;
    int n;            /* states */
    int n_roots;
    int max_order;    /* CVODE's maximum order (0: its default) */
    int erk_table;    /* STEP_ERK: an ARKODE_ERKTableID, or one of the STEPPER_ERK_* above */
    long max_steps;   /* internal steps per advance */
    long max_rhs;     /* right-hand-side evaluations per advance (0: 20 per step allowed) */
    int native_loop;  /* advances are the integrator's own loop to t_end (see above); no on_step */
    int n_vector;     /* the integrator's vector length, >= n (0: n). The entries from n on stay
                       * zero with unit absolute tolerance: CVODE's error norm is an RMS over the
                       * vector, so this gives the step control of a problem of that length */
    double erk_safety; /* STEP_ERK: 0, ARKODE's default step control (PID); else an I controller
                        * with this safety factor that adjusts h at every step (ARKODE's default
                        * keeps h while the growth factor lies in [1, 1.5]) */
} StepperConfig;

typedef enum {
    STEPPER_REACHED = 0, /* at t_end */
    STEPPER_ROOT,        /* a root function crossed zero: *t_reached is the crossing */
    STEPPER_FAILED       /* the integrator or a callback failed: see stepper_message */
} StepperResult;

typedef struct Stepper Stepper;

/* NULL if out of memory. user is passed to every callback. */
Stepper *stepper_new(const StepperConfig *config, const StepperCallbacks *callbacks, void *user);
void stepper_free(Stepper *s);

/* The state vector: fill it before stepper_start; it holds the solution after an advance. */
double *stepper_y(Stepper *s);
/* (Re)start at t from stepper_y with relative tolerance rtol and absolute tolerances atol[n]. */
int stepper_start(Stepper *s, double t, double rtol, const double *atol);
/* The first internal step of the ERK starts from now on (0: the integrator's own estimate;
 * CVODE, which starts at order 1, always sizes its own). */
void stepper_first_step(Stepper *s, double h0);
/* Integrate to t_end (>= the current time), stepping no further than t_stop (>= t_end): with
 * t_stop > t_end stepper_y(t_end) comes from the internal step that passed it. On
 * STEPPER_ROOT, which[i] != 0 for the crossing root functions (which may be NULL).
 * native_loop: t_end and t_stop on either side of the current time, t_stop not before t_end. */
StepperResult stepper_advance(Stepper *s, double t_end, double t_stop, double *t_reached,
                              int *which);
/* From now until the next stepper_start, all advances together evaluate the right-hand side
 * at most max_rhs times (instead of max_rhs per target): the work limit of a stage that takes
 * several advances (a table of outputs). */
void stepper_limit(Stepper *s, long max_rhs);
/* The k-th derivative of the dense output at t within the last internal step. */
int stepper_dky(Stepper *s, double t, int k, double *out);
/* The last internal step, [*t_begin, *t_end] (the one on_step's piece lies in). */
void stepper_step(const Stepper *s, double *t_begin, double *t_end);
/* The state at t within the last internal step, as accurate as the internal steps (ERK: one
 * step of the same method from the step's start, on a second memory; CVODE: its dense
 * output); 0 on success. The right-hand side is evaluated on the way. */
int stepper_state_at(Stepper *s, double t, double *y);
/* Why the last call failed ("" if it did not), whether a work limit was the cause (0, or
 * which: right-hand-side evaluations or internal steps), and the integrator's flag (< 0 for
 * a failure: CV_* or ARK_*). */
enum { STEPPER_LIMIT_RHS = 1, STEPPER_LIMIT_STEPS = 2 };
const char *stepper_message(const Stepper *s);
int stepper_work_limit(const Stepper *s);
int stepper_flag(const Stepper *s);
/* Right-hand-side evaluations since the last stepper_start (the advances since, with
 * stepper_limit: the work of the stage) and internal steps (for the benchmark). */
void stepper_counts(const Stepper *s, long *rhs_evals, long *steps);

#endif
