/* FaultyUnit (tests only): y = x, and at chosen steps k (parameters, -1 = never) an output turns
 * NaN (nan_step, nan_index 1-based), the step fails (error_step: model_step reports an error),
 * or the local w, multiplied by growth every step, diverges. */
#include <math.h>
#include <stdio.h>

#include "unit.h"

void model_initialize(Variables *v, ModelState *s) {
    int i;
    (void)s;
    for (i = 0; i < UNIT_M; i++) v->y[i] = 0.0;
    v->w = 1.0;
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    int i;
    (void)s; (void)w;
    if (v->error_step >= 0 && (double)k >= v->error_step) {
        snprintf(why, why_len, "deliberate failure at step %llu", (unsigned long long)k);
        return 1;
    }
    for (i = 0; i < UNIT_M; i++) v->y[i] = v->x[i];
    if (v->nan_step >= 0 && (double)k == v->nan_step && v->nan_index >= 1 && v->nan_index <= UNIT_M)
        v->y[(int)v->nan_index - 1] = NAN;
    v->w *= v->growth;
    return 0;
}
