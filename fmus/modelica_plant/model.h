/* A Modelica plant (fmus/plants/*.mo, homeo.modelica): its state lives in the declared variables (the
 * Modelica states are the unit's outputs and locals), so the model keeps no state of its own. */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"
#include "plant_rk4.h"
#include "plant_start.h"

typedef struct {
    char none; /* C99 wants a member */
} ModelState;

/* CasADi's work arrays and the states during a step (not part of the FMU state). */
typedef struct {
    const casadi_real *arg[PLANT_RK4_SZ_ARG];
    casadi_real *res[PLANT_RK4_SZ_RES];
    casadi_int iw[PLANT_RK4_SZ_IW + 1];
    casadi_real w[PLANT_RK4_SZ_W + 1];
    double t, h;
    double x[UNIT_STATES], x_next[UNIT_STATES];
} ModelScratch;

#endif
