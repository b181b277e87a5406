/* The phase of a state (projection.h). */
#include "projection.h"

#include <math.h>

double project(const Orbit *o, double x, double xd, double *dist) {
    const double w1 = 1.0 / (o->Delta1 * o->Delta1), w2 = 1.0 / (o->Delta2 * o->Delta2);
    int best = 0;
    double dbest = HUGE_VAL;
    for (int k = 0; k < ORBIT_N; k++) {
        double a = x - o->ox[k], b = xd - o->ov[k], dk = a * a * w1 + b * b * w2;
        if (dk < dbest) dbest = dk, best = k;
    }
    double lo = (best - 1) * o->h, hi = (best + 1) * o->h;
    const double gr = 0.5 * (sqrt(5.0) - 1.0);
    double c = hi - gr * (hi - lo), e = lo + gr * (hi - lo), xo, vo;
    orbit_at(o, c, &xo, &vo);
    double fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    orbit_at(o, e, &xo, &vo);
    double fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    for (int it = 0; it < 60; it++) {
        if (fc < fe) {
            hi = e, e = c, fe = fc;
            c = hi - gr * (hi - lo);
            orbit_at(o, c, &xo, &vo);
            fc = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        } else {
            lo = c, c = e, fc = fe;
            e = lo + gr * (hi - lo);
            orbit_at(o, e, &xo, &vo);
            fe = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
        }
    }
    double s = 0.5 * (lo + hi), fs;
    orbit_at(o, s, &xo, &vo);
    fs = (x - xo) * (x - xo) * w1 + (xd - vo) * (xd - vo) * w2;
    if (dbest < fs) s = best * o->h, fs = dbest; /* never worse than the node */
    *dist = sqrt(fs);
    s = fmod(s, o->T);
    if (s < 0) s += o->T;
    return s;
}
