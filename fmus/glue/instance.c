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

static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated"};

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

Status instance_error(Instance *in, const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    vlog(in, STATUS_ERROR, CATEGORY_ERROR, format, ap);
    va_end(ap);
    return STATUS_ERROR;
}

Status instance_unsupported(Instance *in, const char *function, const char *why) {
    return instance_error(in, "%s: not supported by " UNIT_IDENTIFIER_STRING ": %s", function, why);
}

Instance *instance_new(const char *name, const char *token, LogFunction log, void *environment,
                       const void *callbacks, void *logger, int logging_on) {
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
        instance_error(in, "instantiate: wrong GUID/instantiationToken %s, expected %s (this binary belongs to "
                       "another build of " UNIT_IDENTIFIER_STRING ")", token ? token : "(null)", UNIT_TOKEN);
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

Status instance_set_debug_logging(Instance *in, int on, size_t n, const char *const categories[]) {
    size_t i;
    in->logging_on = on;
    if (n == 0) {
        in->log_events = on;
        return STATUS_OK;
    }
    if (!categories) return instance_error(in, "setDebugLogging: %u categories announced, none given", (unsigned)n);
    for (i = 0; i < n; i++) {
        const char *c = categories[i];
        if (c && strcmp(c, CATEGORY_EVENTS) == 0) in->log_events = on;
        else if (c && (strcmp(c, CATEGORY_ERROR) == 0 || strcmp(c, CATEGORY_WARNING) == 0)) continue;
        else return instance_error(in, "setDebugLogging: unknown log category %s, expected " CATEGORY_EVENTS
                                   ", " CATEGORY_WARNING " or " CATEGORY_ERROR, c ? c : "(null)");
    }
    return STATUS_OK;
}

Status instance_check_mode(Instance *in, const char *function, unsigned allowed_modes) {
    if (allowed_modes & MASK(in->now.mode)) return STATUS_OK;
    return instance_error(in, "%s: not allowed in %s", function, MODE_NAMES[in->now.mode]);
}

Status instance_reset(Instance *in) {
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

Status instance_enter_initialization(Instance *in, double start_time) {
    if (instance_check_mode(in, "enterInitializationMode", MASK(MODE_INSTANTIATED))) return STATUS_ERROR;
    if (!isfinite(start_time)) return instance_error(in, "enterInitializationMode: start time %g is not finite", start_time);
    in->now.time = start_time;
    in->now.mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *in) {
    if (instance_check_mode(in, "exitInitializationMode", MASK(MODE_INITIALIZATION))) return STATUS_ERROR;
    calculate(in);
    in->now.steps = 0;
    in->now.mode = MODE_STEP;
    instance_log(in, STATUS_OK, CATEGORY_EVENTS, "initialized at t = %.17g", in->now.time);
    return STATUS_OK;
}

Status instance_terminate(Instance *in) {
    if (instance_check_mode(in, "terminate", MASK(MODE_INITIALIZATION) | MASK(MODE_STEP))) return STATUS_ERROR;
    in->now.mode = MODE_TERMINATED;
    return STATUS_OK;
}

Status instance_do_step(Instance *in, double t, double h) {
    double tolerance;
    char a[32], b[32];
    if (instance_check_mode(in, "doStep", MASK(MODE_STEP))) return STATUS_ERROR;
    if (!(isfinite(h) && h > 0.0))
        return instance_error(in, "doStep: communication step size h = %s, expected h > 0", number(a, h));
    tolerance = 1e-9 * fmax(1.0, fabs(in->now.time));
    if (!isfinite(t) || fabs(t - in->now.time) > tolerance)
        return instance_error(in, "doStep: communication point t = %s, expected %s (the end of the last step)",
                              number(a, t), number(b, in->now.time));
    if (model_step(&in->now.v, &in->now.s, &in->scratch, in->now.steps, in->message, sizeof in->message)) {
        char why[sizeof in->message];
        memcpy(why, in->message, sizeof why);
        return instance_error(in, "doStep at t = %s: %s", number(a, t), why);
    }
    in->now.steps++;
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

Status instance_get_state(Instance *in, void **state) {
    if (!state) return instance_error(in, "getFMUState: null state pointer");
    if (!*state) {
        *state = malloc(sizeof(Snapshot));
        if (!*state) return instance_error(in, "getFMUState: out of memory");
    }
    memcpy(*state, &in->now, sizeof(Snapshot));
    return STATUS_OK;
}

Status instance_set_state(Instance *in, const void *state) {
    if (!state) return instance_error(in, "setFMUState: null state");
    memcpy(&in->now, state, sizeof(Snapshot));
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

Status instance_serialize(Instance *in, const void *state, unsigned char *bytes, size_t size) {
    uint64_t hash = token_hash(), payload = sizeof(Snapshot);
    if (!state || !bytes) return instance_error(in, "serializeFMUState: null state or buffer");
    if (size < instance_serialized_size())
        return instance_error(in, "serializeFMUState: buffer of %u bytes, expected %u", (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(bytes, STATE_MAGIC, sizeof STATE_MAGIC);
    memcpy(bytes + sizeof STATE_MAGIC, &hash, sizeof hash);
    memcpy(bytes + sizeof STATE_MAGIC + sizeof hash, &payload, sizeof payload);
    memcpy(bytes + HEADER_SIZE, state, sizeof(Snapshot));
    return STATUS_OK;
}

Status instance_deserialize(Instance *in, const unsigned char *bytes, size_t size, void **state) {
    uint64_t hash, payload;
    Mode mode;
    Snapshot *s;
    if (!bytes || !state) return instance_error(in, "deserializeFMUState: null buffer or state pointer");
    if (size < HEADER_SIZE)
        return instance_error(in, "deserializeFMUState: %u bytes, expected %u", (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(&hash, bytes + sizeof STATE_MAGIC, sizeof hash);
    memcpy(&payload, bytes + sizeof STATE_MAGIC + sizeof hash, sizeof payload);
    if (memcmp(bytes, STATE_MAGIC, sizeof STATE_MAGIC) != 0 || hash != token_hash() || payload != sizeof(Snapshot))
        return instance_error(in, "deserializeFMUState: the bytes are not a state of this build of "
                              UNIT_IDENTIFIER_STRING);
    if (size != instance_serialized_size())
        return instance_error(in, "deserializeFMUState: %u bytes, expected %u", (unsigned)size,
                              (unsigned)instance_serialized_size());
    memcpy(&mode, bytes + HEADER_SIZE + offsetof(Snapshot, mode), sizeof mode);
    if ((unsigned)mode > MODE_TERMINATED)
        return instance_error(in, "deserializeFMUState: corrupt state (mode %u)", (unsigned)mode);
    s = (Snapshot *)(*state ? *state : malloc(sizeof(Snapshot)));
    if (!s) return instance_error(in, "deserializeFMUState: out of memory");
    memcpy(s, bytes + HEADER_SIZE, sizeof(Snapshot));
    *state = s;
    return STATUS_OK;
}
