/* TripodPattern unit: the open-loop tripod gait of homeo/units/tripod_pattern.py.
 * After k steps, phi = 2 pi frequency dt k; leg i of tripod A {0,3,4} has s_i = +1, of tripod B
 * {1,2,5} s_i = -1; lift_i = A_l s_i cos(phi), swing_i = direction A_s s_i sin(phi). */
#include <math.h>

#include "unit.h"

static const double TRIPOD_SIGN[UNIT_LEGS] = {+1.0, -1.0, -1.0, +1.0, +1.0, -1.0};

void model_initialize(Variables *v, ModelState *s) {
    int i;
    (void)s;
    for (i = 0; i < UNIT_M; i++) v->y[i] = 0.0;
    v->phase = 0.0;
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    const double two_pi = 6.283185307179586;
    double phi = two_pi * v->frequency * v->dt * (double)(k + 1);
    double c = cos(phi), sn = sin(phi);
    int i;
    (void)s; (void)w; (void)why; (void)why_len;
    for (i = 0; i < UNIT_LEGS; i++) {
        v->y[2 * i] = v->amplitude_lift * TRIPOD_SIGN[i] * c;
        v->y[2 * i + 1] = (double)v->direction * v->amplitude_swing * TRIPOD_SIGN[i] * sn;
    }
    v->phase = phi;
    return 0;
}
