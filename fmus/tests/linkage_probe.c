/* Prints a kernel's numbers through the linkage interface only (fmus/linkage/linkage.h), as
 * JSON, one line per input line, so that two kernels (the five-bar's hand kernel and the
 * generic kernel on its description) can be held against each other:
 *   linkage_probe < lines of: the kernel's parameter values (VR_FIRST .. VR_LINKAGE_END - 1),
 *                             then x y xd yd x_guess
 *   linkage_probe --time N < one such line: nanoseconds per call of lk_zd, lkcs_zd and
 *                             lk_state there (the least of 5 rounds of N calls), for make bench
 * Linked with one kernel; the kernel's linkage_vars.h on the include path. */
#define _POSIX_C_SOURCE 199309L
#include <complex.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "linkage_vars.h"

#define N_PARAMS (VR_LINKAGE_END - VR_FIRST)

static void vec(const char *name, const double *v, int n) {
    printf("\"%s\": [", name);
    for (int i = 0; i < n; i++) printf("%.17g%s", v[i], i + 1 < n ? ", " : "");
    printf("], ");
}

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* ns per call at (x, y), chi_d = (xd, yd): x moves by 1e-12 per call so nothing is hoisted */
static int timing(const LinkageParams *p, const double a[5], long n) {
    double best[3] = {1e300, 1e300, 1e300}, acc = 0.0;
    for (int round = 0; round < 5; round++) {
        double t0 = seconds();
        LinkageZD zd;
        for (long i = 0; i < n; i++) lk_zd(p, a[0] + 1e-12 * (double)(i % 64), a[1], &zd), acc += zd.alpha;
        double t1 = seconds();
        LinkageZDCS zc;
        for (long i = 0; i < n; i++)
            lkcs_zd(p, a[0] + 1e-12 * (double)(i % 64) + I * LINKAGE_CS_STEP, a[1], &zc), acc += creal(zc.alpha);
        double t2 = seconds();
        LinkageState s;
        double chi[2] = {a[0], a[1]}, chid[2] = {a[2], a[3]};
        for (long i = 0; i < n; i++) chi[0] = a[0] + 1e-12 * (double)(i % 64), lk_state(p, chi, chid, &s), acc += s.f[0];
        double t3 = seconds(), t[3] = {t1 - t0, t2 - t1, t3 - t2};
        for (int k = 0; k < 3; k++) best[k] = t[k] < best[k] ? t[k] : best[k];
    }
    printf("{\"lk_zd_ns\": %.2f, \"lkcs_zd_ns\": %.2f, \"lk_state_ns\": %.2f, \"checksum\": %.17g}\n",
           1e9 * best[0] / (double)n, 1e9 * best[1] / (double)n, 1e9 * best[2] / (double)n, acc);
    return 0;
}

int main(int argc, char **argv) {
    double values[VR_LINKAGE_END] = {0};
    double a[5];
    long n_time = (argc == 3 && strcmp(argv[1], "--time") == 0) ? strtol(argv[2], NULL, 10) : 0;
    for (;;) {
        for (int i = VR_FIRST; i < VR_LINKAGE_END; i++)
            if (scanf("%lf", &values[i]) != 1) return 0;
        for (int i = 0; i < 5; i++)
            if (scanf("%lf", &a[i]) != 1) return 1;
        LinkageParams p;
        lk_params_from_values(values, &p);
        if (n_time > 0) return timing(&p, a, n_time);
        const double chi[2] = {a[0], a[1]}, chid[2] = {a[2], a[3]};
        LinkageState s;
        LinkageStatus st = lk_state(&p, chi, chid, &s);
        printf("{\"state_status\": %d, ", st);
        if (!LINKAGE_NO_POSE(st)) {
            vec("q", s.q, LINKAGE.n_joints);
            vec("M", &s.M[0][0], 4);
            vec("n", s.n, 2);
            vec("G", s.G, 2);
            vec("B", s.B, 2);
            vec("f", s.f, 2);
            vec("g", s.g, 2);
            printf("\"kinetic\": %.17g, \"potential\": %.17g, ", s.kinetic, s.potential);
            /* the complex instantiation: its real part, and d/dx of f by complex step */
            const double h = LINKAGE_CS_STEP;
            const double complex cchi[2] = {a[0] + I * h, a[1]}, cchid[2] = {a[2], a[3]};
            LinkageStateCS cs;
            lkcs_state(&p, cchi, cchid, &cs);
            double re[4] = {creal(cs.f[0]), creal(cs.f[1]), creal(cs.g[0]), creal(cs.g[1])};
            double dx[4] = {cimag(cs.f[0]) / h, cimag(cs.f[1]) / h, cimag(cs.g[0]) / h, cimag(cs.g[1]) / h};
            vec("cs_fg", re, 4);
            vec("cs_dfg_dx", dx, 4);
        }
        LinkageZD zd;
        st = lk_zd(&p, a[0], a[1], &zd);
        printf("\"zd_status\": %d, ", st);
        if (!LINKAGE_NO_POSE(st)) {
            double z[5] = {zd.alpha, zd.beta, zd.gamma, zd.tau_a, zd.tau_b};
            vec("zd", z, 5);
            LinkageZDCS zc;
            lkcs_zd(&p, a[0] + I * LINKAGE_CS_STEP, a[1], &zc);
            double dz[5] = {cimag(zc.alpha), cimag(zc.beta), cimag(zc.gamma), cimag(zc.tau_a), cimag(zc.tau_b)};
            for (int i = 0; i < 5; i++) dz[i] /= LINKAGE_CS_STEP;
            vec("zd_dx", dz, 5);
        }
        double g[LINKAGE_MAX_MARGINS];
        lk_margins(&p, chi, g);
        vec("margins", g, LINKAGE.n_margins);
        int which = -1;
        double sm = lk_singular_margin(&p, chi, &which);
        printf("\"singular_margin\": %.17g, \"singular_which\": %d, ", sm, which);
        double x0 = 0.0, Omega = 0.0;
        st = lk_center(&p, a[4], a[1], &x0, &Omega);
        printf("\"center_status\": %d, \"x0\": %.17g, \"Omega\": %.17g, ", st, x0, Omega);
        double out[LINKAGE_N_STRUCTURE_OUTPUTS];
        lk_structure_outputs(&p, out);
        vec("structure", out, LINKAGE_N_STRUCTURE_OUTPUTS);
        printf("\"mass\": %.17g}\n", lk_mass(&p));
        fflush(stdout);
    }
}
