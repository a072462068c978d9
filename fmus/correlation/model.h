/* CorrelationLearner unit: the model state besides the declared variables (see fmus/glue/unit.h). */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"

/* The sliding raw moments of Eqs. 13-14, the ring buffer of the last lag + 1 sensor vectors, the
 * sliding mean of the reward weight (centred option) and the number of pairs learned from. */
typedef struct {
    double mx[UNIT_N], my[UNIT_M], mxx[UNIT_N], myy[UNIT_M];
    double mr, mrx[UNIT_N], mry[UNIT_M], mrxy[UNIT_N * UNIT_M];
    double x_ring[(UNIT_MAX_LAG + 1) * UNIT_N];
    double r_mean;
    uint64_t samples;
} ModelState;

typedef struct {
    int unused;
} ModelScratch;

#endif
