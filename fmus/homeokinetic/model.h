/* Homeokinetic unit: the model's own state and work memory (see fmus/glue/unit.h). */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"
#include "homeokinetic_step.h"

/* Besides the declared variables (C, c, D, d, y, ...): the step's memory of x_{t-1}, y_{t-1}. */
typedef struct {
    double x_prev[UNIT_N];
    double y_prev[UNIT_M];
} ModelState;

/* CasADi's work arrays and column-major copies of the matrices (not part of the FMU state). */
typedef struct {
    const casadi_real *arg[HOMEOKINETIC_STEP_SZ_ARG];
    casadi_real *res[HOMEOKINETIC_STEP_SZ_RES];
    casadi_int iw[HOMEOKINETIC_STEP_SZ_IW + 1];
    casadi_real w[HOMEOKINETIC_STEP_SZ_W + 1];
    double C[UNIT_M * UNIT_N], D[UNIT_N * UNIT_M];
    double C_next[UNIT_M * UNIT_N], c_next[UNIT_M], D_next[UNIT_N * UNIT_M], d_next[UNIT_N], y[UNIT_M];
} ModelScratch;

#endif
