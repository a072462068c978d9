/* CorrelationLearner unit: the model state besides the declared variables (see fmus/glue/unit.h). */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"

/* The sliding raw moments of Eqs. 13-14, the ring buffers of the last lag + w sensor vectors and
 * the last w motor vectors and rewards (w = reward_window), the running sum of those rewards, the
 * mean of the reward weight (centred options), the sliding mean reward and its best value so far
 * (W_best), and the number of pairs learned from. */
typedef struct {
    double mx[UNIT_N], my[UNIT_M], mxx[UNIT_N], myy[UNIT_M];
    double mr, mrx[UNIT_N], mry[UNIT_M], mrxy[UNIT_N * UNIT_M];
    double x_ring[(UNIT_MAX_LAG + UNIT_MAX_WINDOW) * UNIT_N];
    double y_ring[UNIT_MAX_WINDOW * UNIT_M];
    double r_ring[UNIT_MAX_WINDOW];
    double r_sum, r_mean, r_avg, r_best;
    uint64_t samples;
} ModelState;

typedef struct {
    int unused;
} ModelScratch;

#endif
