/* A deliberately faulty FMI 2.0 co-simulation unit for the reliability tests.
 *
 * y[j] = gain * x[j] (j = 1..N) after each doStep, with three ways to misbehave at a chosen step
 * (parameters, -1 = never): at step `nan_step` output y[nan_index] becomes NaN (or +Inf when
 * `use_inf` is 1); from step `error_step` on, fmi2DoStep returns fmi2Error; the "learned" local `w`
 * (start 1) is multiplied by `growth` every step, so growth > 1 makes learning diverge. Compiled with -DBUG_OVERRUN
 * it writes one element past its output array in fmi2GetReal, with -DBUG_LEAK fmi2FreeInstance
 * frees nothing (for testing that the fuzz harness detects memory errors and leaks). At step
 * `crash_step` it misbehaves in native code as `crash_kind` says: 1 a segfault, 2 abort(), 3 exit(0),
 * 4 a doStep that never returns (for testing that such a unit, run out of process, ends the run in
 * one line). All state is in the instance; the FMU state is the whole instance copy.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#ifndef N
#define N 12
#endif
#define MAGIC 0x46415554u /* "FAUT" */

enum { VR_X = 0, VR_Y = VR_X + N, VR_R = VR_Y + N, VR_GAIN, VR_NAN_STEP, VR_NAN_INDEX, VR_USE_INF, VR_ERROR_STEP,
       VR_GROWTH, VR_CRASH_STEP, VR_CRASH_KIND, VR_W, N_VR };

typedef struct {
    unsigned magic;
    double v[N_VR];
    long k;
    int initialised;
} State;

typedef struct {
    State s;
    fmi2CallbackFunctions cb;
    char name[64];
} Unit;

static void log_error(Unit *u, const char *msg) {
    if (u && u->cb.logger) u->cb.logger(u->cb.componentEnvironment, u->name, fmi2Error, "logStatusError", "%s", msg);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb || !guid || strcmp(guid, "{faulty-unit}") != 0) return NULL;
    Unit *u = calloc(1, sizeof *u);
    if (!u) return NULL;
    u->cb = *cb;
    strncpy(u->name, name ? name : "faulty", sizeof u->name - 1);
    u->s.magic = MAGIC;
    u->s.v[VR_GAIN] = 1.0;
    u->s.v[VR_NAN_STEP] = u->s.v[VR_ERROR_STEP] = u->s.v[VR_CRASH_STEP] = -1;
    u->s.v[VR_GROWTH] = u->s.v[VR_W] = 1.0;
    return u;
}

void fmi2FreeInstance(fmi2Component c) {
#ifndef BUG_LEAK
    free(c);
#else
    (void)c;
#endif
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real t0, fmi2Boolean d, fmi2Real e) {
    (void)a; (void)b; (void)t0; (void)d; (void)e;
    return c ? fmi2OK : fmi2Error;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Unit *)c)->s.initialised = 1;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2Reset(fmi2Component c) {
    Unit *u = c;
    if (!u) return fmi2Error;
    memset(&u->s, 0, sizeof u->s);
    u->s.magic = MAGIC;
    u->s.v[VR_GAIN] = 1.0;
    u->s.v[VR_NAN_STEP] = u->s.v[VR_ERROR_STEP] = u->s.v[VR_CRASH_STEP] = -1;
    u->s.v[VR_GROWTH] = u->s.v[VR_W] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Unit *u = c;
    if (!u || (n && (!vr || !value))) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR) { log_error(u, "fmi2GetReal: unknown value reference"); return fmi2Error; }
        value[i] = u->s.v[vr[i]];
    }
#ifdef BUG_OVERRUN
    if (n) value[n] = 0.0;
#endif
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Unit *u = c;
    if (!u || (n && (!vr || !value))) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR || (vr[i] >= VR_Y && vr[i] < VR_R) || vr[i] == VR_W) {
            log_error(u, "fmi2SetReal: not an input or parameter");
            return fmi2Error;
        }
        if (vr[i] >= VR_GAIN && !isfinite(value[i])) { log_error(u, "fmi2SetReal: parameter not finite"); return fmi2Error; }
        u->s.v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Unit *u = c;
    (void)t; (void)no_prior;
    if (!u || !u->s.initialised || !(h > 0) || !isfinite(h)) return fmi2Error;
    State *s = &u->s;
    if (s->v[VR_ERROR_STEP] >= 0 && s->k >= (long)s->v[VR_ERROR_STEP]) {
        log_error(u, "fmi2DoStep: deliberate failure");
        return fmi2Error;
    }
    if (s->v[VR_CRASH_STEP] >= 0 && s->k == (long)s->v[VR_CRASH_STEP]) {
        switch ((int)s->v[VR_CRASH_KIND]) {
        case 1: *(volatile int *)0 = 1; break; /* segfault */
        case 2: abort();
        case 3: exit(0);
        case 4: for (;;) sleep(1); /* never returns */
        default: break;
        }
    }
    for (int j = 0; j < N; j++) s->v[VR_Y + j] = s->v[VR_GAIN] * s->v[VR_X + j];
    if (s->v[VR_NAN_STEP] >= 0 && s->k == (long)s->v[VR_NAN_STEP]) {
        long j = (long)s->v[VR_NAN_INDEX];
        if (j >= 1 && j <= N) s->v[VR_Y + j - 1] = s->v[VR_USE_INF] != 0 ? INFINITY : NAN;
    }
    s->v[VR_W] *= s->v[VR_GROWTH];
    s->k++;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) {
    Unit *u = c;
    if (!u || !st) return fmi2Error;
    State *copy = *st ? (State *)*st : malloc(sizeof *copy);
    if (!copy) return fmi2Error;
    *copy = u->s;
    *st = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) {
    Unit *u = c;
    if (!u || !st || ((State *)st)->magic != MAGIC) return fmi2Error;
    u->s = *(State *)st;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) {
    if (!c || !st) return fmi2Error;
    free(*st);
    *st = NULL;
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *size) {
    if (!c || !st || !size) return fmi2Error;
    *size = sizeof(State);
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte bytes[], size_t size) {
    if (!c || !st || !bytes || size != sizeof(State)) return fmi2Error;
    memcpy(bytes, st, sizeof(State));
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *st) {
    State tmp;
    if (!c || !bytes || !st || size != sizeof(State)) return fmi2Error;
    memcpy(&tmp, bytes, sizeof tmp);
    if (tmp.magic != MAGIC) return fmi2Error;
    State *copy = *st ? (State *)*st : malloc(sizeof *copy);
    if (!copy) return fmi2Error;
    *copy = tmp;
    *st = copy;
    return fmi2OK;
}

/* Unsupported parts of the interface: exported, answer fmi2Error. */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)on; (void)n; (void)cat;
    return c ? fmi2OK : fmi2Error;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real out[]) { (void)c; (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)out; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Error; }
