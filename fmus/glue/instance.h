/* The version-independent part of the FMI co-simulation glue: one instance of a unit, its mode,
 * get/set by value reference with caller checks, the step, the FMU state and logging.
 * fmi2.c and fmi3.c translate the two standards' calls into these functions. No globals: all
 * state lives in the Instance. */
#ifndef HOMEO_INSTANCE_H
#define HOMEO_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "unit.h"

/* Same numbering as fmi2Status and fmi3Status. */
typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 } Status;

/* MODE_ERROR: a call returned an error; the standards allow only reset, free, setFMUState (back to
 * a state saved before) and reading values (for diagnosis) from here. */
typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED, MODE_ERROR } Mode;

typedef struct Instance Instance;

/* Hands one pre-formatted message to the importer's logger callback. */
typedef void (*LogFunction)(const Instance *in, Status status, const char *category, const char *message);

/* Everything that determines future outputs: this is the FMU state. */
typedef struct {
    double time;     /* the next expected communication point */
    uint64_t steps;  /* model steps done since initialization */
    Mode mode;
    int stop_defined; /* the importer gave a stop time: no step may end after it */
    double stop_time;
    double step_size; /* UNIT_STEP_SUBSTEPS without a step parameter: the first doStep's h, else 0 */
    int calculated;  /* calculated variables are up to date with the parameters */
    Variables v;
    ModelState s;
} Snapshot;

struct Instance {
    char *name;
    LogFunction log;
    void *environment;          /* the importer's instance environment, for the logger */
    const void *callbacks;      /* FMI 2.0: the importer's callback struct */
    void *logger;               /* FMI 3.0: the importer's logger */
    int logging_on;
    int log_events;
    Snapshot now;
    ModelScratch scratch;
    char message[1024];
    char failure[512]; /* the error that moved the instance to MODE_ERROR */
};

/* Categories declared in every modelDescription.xml. */
#define CATEGORY_ERROR "logStatusError"
#define CATEGORY_WARNING "logStatusWarning"
#define CATEGORY_EVENTS "logEvents"

Instance *instance_new(const char *function, const char *name, const char *token, LogFunction log,
                       void *environment, const void *callbacks, void *logger, int logging_on);
void instance_free(Instance *in);
void instance_log(Instance *in, Status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
Status instance_error(Instance *in, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
Status instance_set_debug_logging(Instance *in, const char *function, int on, size_t n, const char *const categories[]);
Status instance_check_mode(Instance *in, const char *function, unsigned allowed_modes);
#define MASK(mode) (1u << (mode))

/* `function` is the FMI function being called (fmi2DoStep, fmi3DoStep, ...): messages name it. */
Status instance_reset(Instance *in);
Status instance_enter_initialization(Instance *in, const char *function, double start_time, int stop_defined,
                                     double stop_time);
Status instance_exit_initialization(Instance *in, const char *function);
Status instance_terminate(Instance *in, const char *function);
Status instance_do_step(Instance *in, const char *function, double t, double h);

/* Get or set values; `scalar_vrs` selects FMI 2.0 value references (one per element), otherwise
 * FMI 3.0 (one per variable, `n_values` elements in all). Values are double or int32_t by `type`. */
Status instance_get(Instance *in, const char *function, VarType type, const uint32_t vr[], size_t n_vr,
                    void *values, size_t n_values, int scalar_vrs);
Status instance_set(Instance *in, const char *function, VarType type, const uint32_t vr[], size_t n_vr,
                    const void *values, size_t n_values, int scalar_vrs);

Status instance_get_state(Instance *in, const char *function, void **state);
Status instance_set_state(Instance *in, const char *function, const void *state);
Status instance_free_state(Instance *in, void **state);
size_t instance_serialized_size(void);
Status instance_serialize(Instance *in, const char *function, const void *state, unsigned char *bytes, size_t size);
Status instance_deserialize(Instance *in, const char *function, const unsigned char *bytes, size_t size,
                            void **state);

/* For the standards' functions this unit does not provide: log why and return an error. */
Status instance_unsupported(Instance *in, const char *function, const char *why);

#endif
