/* ActorCritic unit: the model's own state and work memory (see fmus/glue/unit.h). */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include <stdint.h>

#include "config.h"

/* Besides the declared variables (W_A, w_V, e, n, ...): the step's memory of step t-1. */
typedef struct {
    uint64_t rng;                 /* SplitMix64 state of the probe noise */
    double b_prev[UNIT_K];        /* b(x_{t-1}) */
    double noise_prev[UNIT_M];    /* n_{t-1}, the probe that the reward r_t credits */
    double V_prev;                /* V(x_{t-1}) */
    double below_time;            /* seconds the low-passed fit error has been below the threshold */
    int32_t switched_at;          /* step of the switch to RL, -1 before */
    int32_t last_phase;           /* the phase parameter at the end of the last step */
} ModelState;

/* Work memory, not part of the FMU state. */
typedef struct {
    double b[UNIT_K];
    double bc[UNIT_K];
    double A[UNIT_M];
} ModelScratch;

#endif
