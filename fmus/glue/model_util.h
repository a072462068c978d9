/* Small helpers the models share (included by a model's model.c; static, so each FMU has its own). */
#ifndef HOMEO_MODEL_UTIL_H
#define HOMEO_MODEL_UTIL_H

#include <math.h>
#include <stdint.h>

/* One number in [-1, 1) from SplitMix64, as homeo.rng.uniform_pm1. */
static double uniform_pm1(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return 2.0 * ((double)(z >> 11) * 0x1.0p-53) - 1.0;
}

/* 1 when every one of the n values is finite, else 0. */
static int all_finite(const double *a, int n) {
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(a[i])) return 0;
    return 1;
}

#endif
