/* The version-independent glue: see instance.h. */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Value reference of the independent variable `time` (FMI 3.0; FMI 2.0 units do not declare it). */
#define VR_TIME 0

static const char STATE_MAGIC[8] = {'H', 'O', 'M', 'E', 'O', 'F', 'M', 'U'};

static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated",
                                         "the error state"};

/* The shortest of %.15g / %.17g that reads back as x. */
static const char *number(char buf[32], double x) {
    snprintf(buf, 32, "%.15g", x);
    if (strtod(buf, NULL) != x) snprintf(buf, 32, "%.17g", x);
    return buf;
}

static char *copy_string(const char *s) {
    size_t n = strlen(s) + 1;
    char *c = (char *)malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

/* FNV-1a of the instantiation token: identifies the unit in a serialized state. */
static uint64_t token_hash(void) {
    uint64_t h = 1469598103934665603ULL;
    const char *p;
    for (p = UNIT_TOKEN; *p; p++) {
        h ^= (unsigned char)*p;
        h *= 1099511628211ULL;
    }
    return h;
}

static void vlog(Instance *in, Status status, const char *category, const char *format, va_list ap) {
    if (!in || !in->log) return;
    if (status == STATUS_OK && !in->log_events) return;
    vsnprintf(in->message, sizeof in->message, format, ap);
    in->log(in, status, category, in->message);
}

void instance_log(Instance *in, Status status, const char *category, const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    vlog(in, status, category, format, ap);
    va_end(ap);
}

/* Log the reason and move the instance to the error state, as both standards prescribe after an
 * error status: only reset, free, setFMUState and reading values are allowed from there. */
Status instance_error(Instance *in, const char *format, ...) {
    va_list ap;
    if (!in) return STATUS_ERROR;
    va_start(ap, format);
    vlog(in, STATUS_ERROR, CATEGORY_ERROR, format, ap);
    va_end(ap);
    if (in->now.mode != MODE_ERROR) {
        va_start(ap, format);
        vsnprintf(in->failure, sizeof in->failure, format, ap);
        va_end(ap);
        in->now.mode = MODE_ERROR;
    }
    return STATUS_ERROR;
}

Status instance_unsupported(Instance *in, const char *function, const char *why) {
    return instance_error(in, "%s: not supported by " UNIT_IDENTIFIER_STRING ": %s", function, why);
}

Instance *instance_new(const char *function, const char *name, const char *token, LogFunction log,
                       void *environment, const void *callbacks, void *logger, int logging_on) {
    Instance *in = (Instance *)calloc(1, sizeof(Instance));
    if (!in) return NULL;
    in->name = copy_string(name ? name : "");
    in->log = log;
    in->environment = environment;
    in->callbacks = callbacks;
    in->logger = logger;
    in->logging_on = logging_on;
    in->log_events = logging_on; /* loggingOn enables every category until setDebugLogging says otherwise */
    if (!in->name) {
        free(in);
        return NULL;
    }
    if (!token || strcmp(token, UNIT_TOKEN) != 0) {
        instance_error(in, "%s: wrong GUID/instantiationToken %s, expected %s (this binary belongs to "
                       "another build of " UNIT_IDENTIFIER_STRING ")", function, token ? token : "(null)", UNIT_TOKEN);
        instance_free(in);
        return NULL;
    }
    instance_reset(in);
    return in;
}

void instance_free(Instance *in) {
    if (!in) return;
    free(in->name);
    free(in);
}

Status instance_set_debug_logging(Instance *in, const char *function, int on, size_t n,
                                  const char *const categories[]) {
    size_t i;
    in->logging_on = on;
    if (n == 0) {
        in->log_events = on;
        return STATUS_OK;
    }
    if (!categories) return instance_error(in, "%s: %u categories announced, none given", function, (unsigned)n);
    for (i = 0; i < n; i++) {
        const char *c = categories[i];
        if (c && strcmp(c, CATEGORY_EVENTS) == 0) in->log_events = on;
        else if (c && (strcmp(c, CATEGORY_ERROR) == 0 || strcmp(c, CATEGORY_WARNING) == 0)) continue;
        else return instance_error(in, "%s: unknown log category %s, expected " CATEGORY_EVENTS ", "
                                   CATEGORY_WARNING " or " CATEGORY_ERROR, function, c ? c : "(null)");
    }
    return STATUS_OK;
}

Status instance_check_mode(Instance *in, const char *function, unsigned allowed_modes) {
    if (allowed_modes & MASK(in->now.mode)) return STATUS_OK;
    if (in->now.mode == MODE_ERROR)
        return instance_error(in, "%s: not allowed in the error state, entered after: %s (reset the instance, "
                              "restore a state saved before, or free it)", function, in->failure);
    return instance_error(in, "%s: not allowed in %s", function, MODE_NAMES[in->now.mode]);
}

Status instance_reset(Instance *in) {
    in->failure[0] = '\0';
    memset(&in->now, 0, sizeof in->now);
    unit_start_values(&in->now.v);
    in->now.mode = MODE_INSTANTIATED;
    in->now.calculated = 0;
    return STATUS_OK;
}

static void calculate(Instance *in) {
    if (in->now.calculated) return;
    memset(&in->now.s, 0, sizeof in->now.s);
    model_initialize(&in->now.v, &in->now.s);
    in->now.calculated = 1;
}

Status instance_enter_initialization(Instance *in, const char *function, double start_time, int stop_defined,
                                     double stop_time) {
    char a[32], b[32];
    if (instance_check_mode(in, function, MASK(MODE_INSTANTIATED))) return STATUS_ERROR;
    if (!isfinite(start_time)) return instance_error(in, "%s: start time %g is not finite", function, start_time);
    if (stop_defined && !(isfinite(stop_time) && stop_time >= start_time))
        return instance_error(in, "%s: stop time %s, expected a finite time >= the start time %s", function,
                              number(a, stop_time), number(b, start_time));
    in->now.time = start_time;
    in->now.stop_defined = stop_defined != 0;
    in->now.stop_time = stop_defined ? stop_time : 0.0;
    in->now.mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *in, const char *function) {
    if (instance_check_mode(in, function, MASK(MODE_INITIALIZATION))) return STATUS_ERROR;
    calculate(in);
    in->now.steps = 0;
    in->now.mode = MODE_STEP;
    instance_log(in, STATUS_OK, CATEGORY_EVENTS, "initialized at t = %.17g", in->now.time);
    return STATUS_OK;
}

Status instance_terminate(Instance *in, const char *function) {
    if (instance_check_mode(in, function, MASK(MODE_INITIALIZATION) | MASK(MODE_STEP))) return STATUS_ERROR;
    in->now.mode = MODE_TERMINATED;
    return STATUS_OK;
}

#define STEP_TOLERANCE 1e-9 /* relative: masters form t and h differently in the last bits */
#define MAX_MODEL_STEPS 10000 /* per doStep: bounds the time one call can take */

/* The number of model steps n that one doStep of size h takes, h = n * the model step (the step
 * parameter, or the h of the first doStep for a unit without one); 0 after refusing h. */
static uint64_t model_steps_for(Instance *in, const char *function, double h) {
#if UNIT_STEP_RULE == UNIT_STEP_SUBSTEPS
    char a[32], b[32];
    double n;
#ifdef UNIT_STEP_PARAMETER
    double dt = in->now.v.UNIT_STEP_PARAMETER;
    const char *what = "the step parameter " UNIT_STEP_PARAMETER_STRING;
#else
    double dt = in->now.step_size;
    const char *what = "the model step, set by the first doStep";
    if (dt == 0.0) in->now.step_size = dt = h;
#endif
    n = floor(h / dt + 0.5);
    if (n > MAX_MODEL_STEPS) {
        instance_error(in, "%s: communication step size h = %s is %.3g model steps of %s = %s, expected at most %d",
                       function, number(a, h), n, what, number(b, dt), MAX_MODEL_STEPS);
        return 0;
    }
    if (n < 1.0 || fabs(n * dt - h) > STEP_TOLERANCE * h) {
        instance_error(in, "%s: communication step size h = %s, expected a whole multiple of %s = %s ("
                       UNIT_IDENTIFIER_STRING " takes h / model step steps per doStep, its inputs held)", function,
                       number(a, h), what, number(b, dt));
        return 0;
    }
    return (uint64_t)n;
#else
    (void)in; (void)function; (void)h;
    return 1;
#endif
}

Status instance_do_step(Instance *in, const char *function, double t, double h) {
    double tolerance;
    uint64_t n, i;
    char a[32], b[32], c[32];
    Snapshot before;
    if (instance_check_mode(in, function, MASK(MODE_STEP))) return STATUS_ERROR;
    if (!(isfinite(h) && h > 0.0))
        return instance_error(in, "%s: communication step size h = %s, expected h > 0", function, number(a, h));
    tolerance = STEP_TOLERANCE * fmax(1.0, fabs(in->now.time));
    if (!isfinite(t) || fabs(t - in->now.time) > tolerance)
        return instance_error(in, "%s: communication point t = %s, expected %s (the end of the last step)", function,
                              number(a, t), number(b, in->now.time));
    if (in->now.stop_defined && t + h > in->now.stop_time + STEP_TOLERANCE * fmax(1.0, fabs(in->now.stop_time)))
        return instance_error(in, "%s: the step from t = %s by h = %s ends after the stop time %s given at "
                              "initialization", function, number(a, t), number(b, h), number(c, in->now.stop_time));
    n = model_steps_for(in, function, h);
    if (n == 0) return STATUS_ERROR;
    if (n > 1) before = in->now; /* a failing model step changes nothing, earlier sub-steps did */
    for (i = 0; i < n; i++) {
#ifdef UNIT_STEP_WITH_TIME
        if (model_step_over(&in->now.v, &in->now.s, &in->scratch, t + (double)i * (h / (double)n), h / (double)n,
                            in->message, sizeof in->message)) {
#else
        if (model_step(&in->now.v, &in->now.s, &in->scratch, in->now.steps, in->message, sizeof in->message)) {
#endif
            char why[sizeof in->message];
            memcpy(why, in->message, sizeof why);
            if (n > 1) in->now = before;
            return instance_error(in, "%s at t = %s: %s", function, number(a, t), why);
        }
        in->now.steps++;
    }
    in->now.time = t + h;
    return STATUS_OK;
}

/* ---- get/set by value reference ---------------------------------------------------------------- */

static const char *type_name(VarType type, int fmi2) {
    if (type == TYPE_FLOAT64) return fmi2 ? "Real" : "Float64";
    return fmi2 ? "Integer" : "Int32";
}

/* The variable holding value reference `vr`; for FMI 2.0 also the element index within it. */
static const VariableInfo *lookup(uint32_t vr, int scalar_vrs, size_t *element) {
    size_t lo = 0, hi = UNIT_N_VARIABLES;
    if (!scalar_vrs) {
        *element = 0;
        if (vr >= 1 && vr <= UNIT_N_VARIABLES && UNIT_VARIABLES[vr - 1].vr3 == vr) return &UNIT_VARIABLES[vr - 1];
        return NULL;
    }
    while (lo < hi) { /* the table is sorted by vr2 */
        size_t mid = lo + (hi - lo) / 2;
        const VariableInfo *var = &UNIT_VARIABLES[mid];
        if (vr < var->vr2) hi = mid;
        else if (vr >= var->vr2 + var->count) lo = mid + 1;
        else {
            *element = vr - var->vr2;
            return var;
        }
    }
    return NULL;
}

static char *address(Instance *in, const VariableInfo *var, size_t element) {
    size_t size = var->type == TYPE_FLOAT64 ? sizeof(double) : sizeof(int32_t);
    return (char *)&in->now.v + var->offset + element * size;
}

/* Resolve the i-th value reference into (variable, first element, element count), checking type. */
static Status resolve(Instance *in, const char *function, VarType type, uint32_t vr, int scalar_vrs,
                      const VariableInfo **var, size_t *first, size_t *count) {
    *count = 0;
    *var = lookup(vr, scalar_vrs, first);
    if (!*var) return instance_error(in, "%s: unknown value reference %u", function, (unsigned)vr);
    if ((*var)->type != type)
        return instance_error(in, "%s: variable %s (value reference %u) is %s, not %s", function, (*var)->name,
                              (unsigned)vr, type_name((*var)->type, scalar_vrs), type_name(type, scalar_vrs));
    *count = scalar_vrs ? 1 : (*var)->count;
    return STATUS_OK;
}

Status instance_get(Instance *in, const char *function, VarType type, const uint32_t vr[], size_t n_vr,
                    void *values, size_t n_values, int scalar_vrs) {
    size_t i, at = 0, size = type == TYPE_FLOAT64 ? sizeof(double) : sizeof(int32_t);
    if (n_vr > 0 && (!vr || !values)) return instance_error(in, "%s: null value reference or value array", function);
    if (in->now.mode == MODE_INSTANTIATED || in->now.mode == MODE_INITIALIZATION) calculate(in);
    for (i = 0; i < n_vr; i++) {
        const VariableInfo *var;
        size_t first, count;
        if (!scalar_vrs && vr[i] == VR_TIME && type == TYPE_FLOAT64 && at < n_values) {
            ((double *)values)[at++] = in->now.time;
            continue;
        }
        if (resolve(in, function, type, vr[i], scalar_vrs, &var, &first, &count)) return STATUS_ERROR;
        if (at + count > n_values)
            return instance_error(in, "%s: %u values given, the value references need more", function,
                                  (unsigned)n_values);
        memcpy((char *)values + at * size, address(in, var, first), count * size);
        at += count;
    }
    if (at != n_values)
        return instance_error(in, "%s: %u values given, the value references need %u", function,
                              (unsigned)n_values, (unsigned)at);
    return STATUS_OK;
}

static Status check_settable(Instance *in, const char *function, const VariableInfo *var) {
    Mode mode = in->now.mode;
    if (var->causality == CAUSALITY_OUTPUT || var->causality == CAUSALITY_LOCAL)
        return instance_error(in, "%s: %s is %s and cannot be set", function, var->name,
                              var->causality == CAUSALITY_OUTPUT ? "an output" : "a local variable");
    if (mode == MODE_TERMINATED) return instance_error(in, "%s: %s cannot be set after terminate", function, var->name);
    if (var->causality == CAUSALITY_PARAMETER && var->variability == VARIABILITY_FIXED && mode == MODE_STEP)
        return instance_error(in, "%s: %s is a fixed parameter, it can be set only before initialization ends",
                              function, var->name);
    return STATUS_OK;
}

static Status check_value(Instance *in, const char *function, const VariableInfo *var, size_t element,
                          const void *value) {
    char label[160], a[32], b[32], c[32];
    double x = var->type == TYPE_FLOAT64 ? *(const double *)value : (double)*(const int32_t *)value;
    if (isfinite(x) && x >= var->min && x <= var->max) return STATUS_OK;
    if (var->count > 1) snprintf(label, sizeof label, "%s (element %u)", var->name, (unsigned)element + 1);
    else snprintf(label, sizeof label, "%s", var->name);
    if (!isfinite(x)) return instance_error(in, "%s: %s = %g, expected a finite value", function, label, x);
    return instance_error(in, "%s: %s = %s, expected a value in [%s, %s]", function, label, number(a, x),
                          number(b, var->min), number(c, var->max));
}

Status instance_set(Instance *in, const char *function, VarType type, const uint32_t vr[], size_t n_vr,
                    const void *values, size_t n_values, int scalar_vrs) {
    size_t i, j, at = 0, size = type == TYPE_FLOAT64 ? sizeof(double) : sizeof(int32_t);
    int changes_parameters = 0;
    if (in->now.mode == MODE_ERROR) return instance_check_mode(in, function, 0);
    if (n_vr > 0 && (!vr || !values)) return instance_error(in, "%s: null value reference or value array", function);
    /* First check everything, so that a refused call changes nothing. */
    for (i = 0; i < n_vr; i++) {
        const VariableInfo *var;
        size_t first, count;
        if (!scalar_vrs && vr[i] == VR_TIME) return instance_error(in, "%s: time (value reference 0) is the independent "
                                                    "variable and cannot be set", function);
        if (resolve(in, function, type, vr[i], scalar_vrs, &var, &first, &count)) return STATUS_ERROR;
        if (check_settable(in, function, var)) return STATUS_ERROR;
        if (at + count > n_values)
            return instance_error(in, "%s: %u values given, the value references need more", function,
                                  (unsigned)n_values);
        for (j = 0; j < count; j++)
            if (check_value(in, function, var, first + j, (const char *)values + (at + j) * size)) return STATUS_ERROR;
        at += count;
    }
    if (at != n_values)
        return instance_error(in, "%s: %u values given, the value references need %u", function,
                              (unsigned)n_values, (unsigned)at);
    at = 0;
    for (i = 0; i < n_vr; i++) {
        const VariableInfo *var;
        size_t first, count;
        resolve(in, function, type, vr[i], scalar_vrs, &var, &first, &count);
        memcpy(address(in, var, first), (const char *)values + at * size, count * size);
        at += count;
        if (var->causality == CAUSALITY_PARAMETER) changes_parameters = 1;
    }
    if (changes_parameters && in->now.mode != MODE_STEP) in->now.calculated = 0;
    return STATUS_OK;
}

/* ---- FMU state --------------------------------------------------------------------------------- */

Status instance_get_state(Instance *in, const char *function, void **state) {
    if (instance_check_mode(in, function, MASK(MODE_INSTANTIATED) | MASK(MODE_INITIALIZATION) | MASK(MODE_STEP) |
                                          MASK(MODE_TERMINATED)))
        return STATUS_ERROR;
    if (!state) return instance_error(in, "%s: null state pointer", function);
    if (!*state) {
        *state = malloc(sizeof(Snapshot));
        if (!*state) return instance_error(in, "%s: out of memory", function);
    }
    memcpy(*state, &in->now, sizeof(Snapshot));
    return STATUS_OK;
}

Status instance_set_state(Instance *in, const char *function, const void *state) {
    if (!state) return instance_error(in, "%s: null state", function);
    memcpy(&in->now, state, sizeof(Snapshot));
    in->failure[0] = '\0';
    return STATUS_OK;
}

Status instance_free_state(Instance *in, void **state) {
    (void)in;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return STATUS_OK;
}

/* Serialized form: 8 magic bytes, the token hash, the payload size (both uint64), the Snapshot. */
#define HEADER_SIZE (sizeof STATE_MAGIC + 2 * sizeof(uint64_t))

size_t instance_serialized_size(void) { return HEADER_SIZE + sizeof(Snapshot); }

Status instance_serialize(Instance *in, const char *function, const void *state, unsigned char *bytes,
                          size_t size) {
    uint64_t hash = token_hash(), payload = sizeof(Snapshot);
    if (!state || !bytes) return instance_error(in, "%s: null state or buffer", function);
    if (size < instance_serialized_size())
        return instance_error(in, "%s: buffer of %u bytes, expected %u", function, (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(bytes, STATE_MAGIC, sizeof STATE_MAGIC);
    memcpy(bytes + sizeof STATE_MAGIC, &hash, sizeof hash);
    memcpy(bytes + sizeof STATE_MAGIC + sizeof hash, &payload, sizeof payload);
    memcpy(bytes + HEADER_SIZE, state, sizeof(Snapshot));
    return STATUS_OK;
}

Status instance_deserialize(Instance *in, const char *function, const unsigned char *bytes, size_t size,
                            void **state) {
    uint64_t hash, payload;
    Mode mode;
    Snapshot *s;
    if (!bytes || !state) return instance_error(in, "%s: null buffer or state pointer", function);
    if (size < HEADER_SIZE)
        return instance_error(in, "%s: %u bytes, expected %u", function, (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(&hash, bytes + sizeof STATE_MAGIC, sizeof hash);
    memcpy(&payload, bytes + sizeof STATE_MAGIC + sizeof hash, sizeof payload);
    if (memcmp(bytes, STATE_MAGIC, sizeof STATE_MAGIC) != 0 || hash != token_hash() || payload != sizeof(Snapshot))
        return instance_error(in, "%s: the bytes are not a state of this build of " UNIT_IDENTIFIER_STRING,
                              function);
    if (size != instance_serialized_size())
        return instance_error(in, "%s: %u bytes, expected %u", function, (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(&mode, bytes + HEADER_SIZE + offsetof(Snapshot, mode), sizeof mode);
    if ((unsigned)mode > MODE_TERMINATED)
        return instance_error(in, "%s: corrupt state (mode %u)", function, (unsigned)mode);
    s = (Snapshot *)(*state ? *state : malloc(sizeof(Snapshot)));
    if (!s) return instance_error(in, "%s: out of memory", function);
    memcpy(s, bytes + HEADER_SIZE, sizeof(Snapshot));
    *state = s;
    return STATUS_OK;
}
