/* Prints the mechanism library's closed-form quantities as JSON, for the tests to compare
 * with the reference values of docs/case_study.md sec. 7 and the SciPy model:
 *   mechanism_probe k_b k_t delta_b delta_t x y xd yd
 * (pose and minimal form at chi = (x, y), chi_d = (xd, yd); zero dynamics and centre at x
 * with r_y = y). */
#include <stdio.h>
#include <stdlib.h>

#include "../mechanism/mechanism.h"

static void vec(const char *name, const double *v, int n, const char *end) {
    printf("\"%s\": [", name);
    for (int i = 0; i < n; i++) printf("%.17g%s", v[i], i + 1 < n ? ", " : "");
    printf("]%s\n", end);
}

int main(int argc, char **argv) {
    if (argc != 9) {
        fprintf(stderr, "usage: mechanism_probe k_b k_t delta_b delta_t x y xd yd\n");
        return 2;
    }
    double a[8];
    for (int i = 0; i < 8; i++) a[i] = strtod(argv[i + 1], NULL);
    MechParams p;
    mech_params_default(&p);
    p.k_b = a[0];
    p.k_t = a[1];
    p.delta_b = a[2];
    p.delta_t = a[3];
    mech_params_update(&p);
    const double chi[2] = {a[4], a[5]}, chid[2] = {a[6], a[7]};
    MechPose pose;
    MechDynamics dyn;
    LinkageZD zd;
    double x0 = 0.0, Omega = 0.0, margins[MECH_N_MARGINS];
    MechStatus st = mech_pose(&p, chi, &pose);
    printf("{\"pose_status\": %d,\n", st);
    if (st != MECH_IK_DYAD1 && st != MECH_IK_DYAD2) {
        mech_dynamics(&p, &pose, chid, &dyn);
        vec("q", pose.q, 4, ",");
        vec("theta", pose.th, 4, ",");
        vec("C", pose.C, 2, ",");
        vec("E", pose.E, 2, ",");
        vec("J_theta", &pose.Jth[0][0], 8, ",");
        vec("M_chi", &dyn.s.M[0][0], 4, ",");
        vec("n_chi", dyn.s.n, 2, ",");
        vec("G_chi", dyn.s.G, 2, ",");
        vec("B_chi", dyn.s.B, 2, ",");
        vec("f", dyn.s.f, 2, ",");
        vec("g", dyn.s.g, 2, ",");
        vec("omega_q", dyn.omega_q, 4, ",");
        printf("\"kinetic\": %.17g, \"potential\": %.17g,\n", dyn.s.kinetic, dyn.s.potential);
        st = lk_zd(&p, chi[0], chi[1], &zd);
        printf("\"zd_status\": %d, \"alpha\": %.17g, \"beta\": %.17g, \"gamma\": %.17g,\n", st,
               zd.alpha, zd.beta, zd.gamma);
        printf("\"tau_a\": %.17g, \"tau_b\": %.17g,\n", zd.tau_a, zd.tau_b);
    }
    lk_margins(&p, chi, margins);
    vec("margins", margins, MECH_N_MARGINS, ",");
    st = lk_center(&p, -0.0125, chi[1], &x0, &Omega);
    printf("\"center_status\": %d, \"x0\": %.17g, \"Omega\": %.17g,\n", st, x0, Omega);
    printf("\"mass\": %.17g, \"m3\": %.17g, \"m4\": %.17g}\n", lk_mass(&p), p.m[2], p.m[3]);
    return 0;
}
