/* HomeokineticLegs unit: the model's own state and work memory (see fmus/glue/unit.h). */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"
#include "homeokinetic_step.h"

/* One leg's 2 x 2 block and 2-vectors. */
#define LEG_BLOCK (UNIT_PAIR * UNIT_PAIR)

/* Besides the declared variables (C, c, D, d, y, ...): the step's memory of x_{t-1}, y_{t-1}. */
typedef struct {
    double x_prev[UNIT_N];
    double y_prev[UNIT_M];
} ModelState;

/* CasADi's work arrays (the 2 x 2 step, one leg at a time), each leg's blocks in column-major order
 * and every leg's results, kept until all legs are done (not part of the FMU state). */
typedef struct {
    const casadi_real *arg[HOMEOKINETIC_STEP_SZ_ARG];
    casadi_real *res[HOMEOKINETIC_STEP_SZ_RES];
    casadi_int iw[HOMEOKINETIC_STEP_SZ_IW + 1];
    casadi_real w[HOMEOKINETIC_STEP_SZ_W + 1];
    double C[LEG_BLOCK], D[LEG_BLOCK];
    double C_next[UNIT_LEGS][LEG_BLOCK], D_next[UNIT_LEGS][LEG_BLOCK];
    double c_next[UNIT_M], d_next[UNIT_N], y[UNIT_M];
} ModelScratch;

#endif
