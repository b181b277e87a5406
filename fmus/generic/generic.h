/* The generic kernel: any linkage of the class of docs/mechanisms.md (the end-effector
 * chi = (x, y) tied to the ground by one or two two-link dyads) from tables generated out
 * of a description file (python -m pipeline.mechanisms <file.toml> <outdir>), one
 * implementation of fmus/linkage/linkage.h.
 *
 * The links are numbered along the chain: from the first ground pivot through the first
 * dyad to the end-effector, then (two dyads) through the second dyad to its pivot. A link's
 * angle th_i is the direction it points along the chain; q1 = th1 and q_i = th_i - th_{i-1}
 * (wrapped) are the joint outputs. Dyad 1 is solved from its pivot to chi, dyad 2 from chi
 * to its pivot, each on its branch (the sign of sin of the angle between its two links).
 *
 * The generated tables.c fills LinkageParams from an FMU's values (lk_params_from_values:
 * lengths, masses, centres, inertias, springs as the description's products and quotients
 * of parameters, point masses folded in by gen_add_point_mass) and defines LINKAGE, the
 * status texts (GEN_TEXTS), the structure cost and outputs. The physics here is generic:
 * closed-form dyads, link rates th_d = K^-1 chi_d, and Kane's equations on every link's
 * centre (no numerical differentiation, so the double complex instantiation gives exact
 * complex-step derivatives). No globals, no allocation.
 */
#ifndef GENERIC_H
#define GENERIC_H

#include <complex.h>

#include "../linkage/linkage.h"

#define GEN_MAX_DYADS 2
#define GEN_MAX_LINKS (2 * GEN_MAX_DYADS)
#define GEN_MAX_SPRINGS GEN_MAX_LINKS
#define GEN_MAX_STRUCTURE 8 /* structure outputs (pipeline/mechanisms/description.py) */

/* A spring's angle: the absolute angle th_i of a link, or the joint angle q_i (i >= 1,
 * th_i - th_{i-1}; q_0 is th_0). */
enum { GEN_ANGLE_ABSOLUTE = 0, GEN_ANGLE_JOINT = 1 };

typedef struct {
    int link;    /* chain index of the link (0-based) */
    int kind;    /* GEN_ANGLE_ABSOLUTE or GEN_ANGLE_JOINT */
} GenAngle;

struct LinkageParams {
    int n_dyads;                /* 1 or 2; links 2d, 2d + 1 belong to dyad d */
    double pivot[GEN_MAX_DYADS][2];
    double branch[GEN_MAX_DYADS]; /* +1: sin of the dyad's joint angle < 0, -1: > 0 */
    double l[GEN_MAX_LINKS], inv_l[GEN_MAX_LINKS];
    /* each link with its point masses: mass, centroidal inertia, centre from its chain
     * start point along the link and across it (to the left) */
    double m[GEN_MAX_LINKS], J[GEN_MAX_LINKS], along[GEN_MAX_LINKS], across[GEN_MAX_LINKS];
    int n_springs;
    GenAngle spring_angle[GEN_MAX_SPRINGS];
    double k[GEN_MAX_SPRINGS], rest[GEN_MAX_SPRINGS];
    double cos_rest[GEN_MAX_SPRINGS], sin_rest[GEN_MAX_SPRINGS];
    GenAngle actuated;
    double gravity[2];
    double singular_min;
    /* the structure outputs (lk_structure_outputs), computed with the parameters */
    double structure[GEN_MAX_STRUCTURE];
};

/* The texts of the statuses, per dyad (generated). */
typedef struct {
    const char *unreachable[GEN_MAX_DYADS];
    const char *dead_point[GEN_MAX_DYADS];
    const char *alpha_zero;
    const char *no_equilibrium;
} GenTexts;

extern const GenTexts GEN_TEXTS;

/* Start link i with its own mass, inertia and centre (before its point masses). */
void gen_set_link(LinkageParams *p, int i, double length, double mass, double inertia,
                  double along, double across);
/* Fold a point mass at (along, across) on link i into its mass, centre and inertia
 * (parallel axis theorem). */
void gen_add_point_mass(LinkageParams *p, int i, double mass, double along, double across);
/* A spring of stiffness k on an angle, unloaded at rest. */
void gen_add_spring(LinkageParams *p, GenAngle angle, double k, double rest);

/* The pose of the generic kernel, for the tests (the probe) and the minimal form. */
typedef struct {
    double c[GEN_MAX_LINKS], s[GEN_MAX_LINKS]; /* link directions */
    double th[GEN_MAX_LINKS];
    double Jth[GEN_MAX_LINKS][2];              /* d th / d chi */
    double sin_q[GEN_MAX_DYADS];               /* sin of each dyad's joint angle */
    double start[GEN_MAX_LINKS][2];            /* every link's chain start point */
} GenPose;

typedef struct {
    double complex c[GEN_MAX_LINKS], s[GEN_MAX_LINKS];
    double complex th[GEN_MAX_LINKS];
    double complex Jth[GEN_MAX_LINKS][2];
    double complex sin_q[GEN_MAX_DYADS];
    double complex start[GEN_MAX_LINKS][2];
} GenPoseCS;

LinkageStatus gen_pose(const LinkageParams *p, const double chi[2], GenPose *pose);
LinkageStatus gencs_pose(const LinkageParams *p, const double complex chi[2], GenPoseCS *pose);

#endif
