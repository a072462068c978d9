/* LinearController unit: y = tanh(((1 - gamma) P + gamma H) x), as homeo.linear_controller
 * (matrices row-major, m x n). The blended entry is formed first, then the row sum runs over j in
 * order, as numpy's matrix-vector product of the blended matrix. */
#include <math.h>
#include <string.h>

#include "unit.h"

void model_initialize(Variables *v, ModelState *s) {
    (void)s;
    memset(v->y, 0, sizeof v->y);
}

int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len) {
    const double g = v->gamma;
    int i, j;
    (void)s; (void)w; (void)k; (void)why; (void)why_len;
    for (i = 0; i < UNIT_M; i++) {
        double z = 0.0;
        for (j = 0; j < UNIT_N; j++) {
            double a = (1.0 - g) * v->P[i * UNIT_N + j] + g * v->H[i * UNIT_N + j];
            z += a * v->x[j];
        }
        v->y[i] = tanh(z);
    }
    return 0;
}
