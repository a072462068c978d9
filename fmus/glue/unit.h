/* The contract between the generic FMI glue and one unit's model.
 *
 * The generator writes `config.h` (identifier, instantiation token, sizes, the `Variables` struct
 * holding every declared variable, value references) and `variables.c` (the variable table and the
 * start values). The unit's author writes `model.h` (the `ModelState` struct: everything besides the
 * declared variables that determines future outputs; the `ModelScratch` struct: work memory that
 * is not part of the FMU state) and `model.c` (the three functions below). The glue does the rest.
 */
#ifndef HOMEO_UNIT_H
#define HOMEO_UNIT_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "model.h"

typedef enum { TYPE_FLOAT64, TYPE_INT32 } VarType;

/* How a unit treats the communication step size h (UNIT_STEP_RULE in config.h, from the declaration):
 * ANY      the outputs do not depend on h;
 * SUBSTEPS h is a whole multiple n of the model step (the step parameter UNIT_STEP_PARAMETER when
 *          defined, else the h of the first doStep): doStep takes n model steps with its inputs held;
 *          any other h is refused. */
#define UNIT_STEP_ANY 0
#define UNIT_STEP_SUBSTEPS 2
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_LOCAL } Causality;
typedef enum { VARIABILITY_FIXED, VARIABILITY_TUNABLE, VARIABILITY_DISCRETE, VARIABILITY_CONTINUOUS } Variability;

/* One declared variable: `count` elements of `type` at `offset` bytes into `Variables`.
 * FMI 3.0 gives the whole variable the value reference `vr3`; FMI 2.0 gives its elements the value
 * references vr2, vr2 + 1, ..., vr2 + count - 1 (row-major order, as FMI 3.0 arrays). */
typedef struct {
    const char *name;
    uint32_t vr3;
    uint32_t vr2;
    size_t count;
    size_t offset;
    VarType type;
    Causality causality;
    Variability variability;
    double min;
    double max;
} VariableInfo;

extern const VariableInfo UNIT_VARIABLES[UNIT_N_VARIABLES];

/* Written by the generator (variables.c): every variable to its declared start value. */
void unit_start_values(Variables *v);

/* Written by the unit's author (model.c). */

/* Leave initialization mode: compute calculated variables and the model state from the parameters. */
void model_initialize(Variables *v, ModelState *s);

/* One communication step: read inputs and parameters from `v`, update `s`, write outputs and
 * locals to `v`. The step counter `k` counts the steps done before this one. Returns 0, or
 * nonzero with a reason in `why` when the step cannot be taken (nothing is changed then). */
int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t why_len);

#ifdef UNIT_STEP_WITH_TIME
/* Instead of model_step, for a unit whose config.h defines UNIT_STEP_WITH_TIME (a plant integrating
 * its ODE, fmus/modelica_plant): the model step from time t over the interval h. */
int model_step_over(Variables *v, ModelState *s, ModelScratch *w, double t, double h, char *why, size_t why_len);
#endif

#endif
