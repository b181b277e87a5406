/* The five-bar's parameters from an FMU's values, and the structure terms of J2 (linkage.h). */
#include "linkage_vars.h"

void lk_params_from_values(const double *v, MechParams *p) {
    mech_params_default(p);
    p->k_b = v[VR_K_B];
    p->k_t = v[VR_K_T];
    p->delta_b = v[VR_DELTA_B];
    p->delta_t = v[VR_DELTA_T];
    p->A[0] = v[VR_A_X];
    p->A[1] = v[VR_A_Y];
    p->B[0] = v[VR_B_X];
    p->B[1] = v[VR_B_Y];
    for (int i = 0; i < 4; i++) {
        p->l[i] = v[VR_L1 + i];
        p->m_ref[i] = v[VR_M1 + i];
        p->Jc_ref[i] = v[VR_JC1 + i];
    }
    p->delta_ref = v[VR_DELTA_REF];
    p->theta4_rest = v[VR_THETA4_REST];
    p->q4_rest = v[VR_Q4_REST];
    mech_params_update(p);
}

/* cost = (L_b, L_t, delta_min): J1 + L_b (delta_b - delta_min)^2 + L_t (delta_t - delta_min)^2 */
double lk_structure_cost(double j1, const double *v, const double *cost) {
    double db = v[VR_DELTA_B] - cost[2], dt = v[VR_DELTA_T] - cost[2];
    return j1 + cost[0] * db * db + cost[1] * dt * dt;
}

/* the masses of links 3 and 4 at their depths */
void lk_structure_outputs(const MechParams *p, double *out) {
    out[0] = p->m[2];
    out[1] = p->m[3];
}
