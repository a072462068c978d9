/* A foreign FMI 2.0 co-simulation unit, written by hand against the standard's headers (not homeo's
 * glue or generator): y = tanh(H x) with 12 sensors x[1..12] (value references 0..11), 12 motors
 * y[1..12] (12..23) and a tunable matrix H[i,j] (24 + 12(i-1) + (j-1), row-major, rows motors).
 * It follows homeo's port convention, so an experiment can run it in place of the LinearController.
 * Outputs belong to t + h: doStep computes y from the x set before it. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define N 12
#define NVARS (N + N + N * N)

typedef struct {
    double v[NVARS]; /* x, y, H */
    fmi2CallbackFunctions cb;
} Instance;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Instance *s;
    (void)name; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, "{6f2c1a40-0000-4000-8000-00000000f012}") != 0) return NULL;
    s = calloc(1, sizeof *s);
    if (s != NULL && cb != NULL) s->cb = *cb;
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    (void)c; (void)tolDefined; (void)tol; (void)start; (void)stopDefined; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    memset(((Instance *)c)->v, 0, sizeof ((Instance *)c)->v);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] >= NVARS) return fmi2Error;
        value[k] = ((Instance *)c)->v[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] >= NVARS || (vr[k] >= N && vr[k] < 2 * N)) return fmi2Error; /* outputs are read-only */
        ((Instance *)c)->v[vr[k]] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    double *v = ((Instance *)c)->v;
    const double *x = v, *H = v + 2 * N;
    int i, j;
    (void)t; (void)h; (void)noSetPrior;
    for (i = 0; i < N; i++) {
        double z = 0.0;
        for (j = 0; j < N; j++) z += H[i * N + j] * x[j];
        v[N + i] = tanh(z);
    }
    return fmi2OK;
}

/* Everything else this unit does not offer. */
#define REFUSE(...) { return fmi2Error; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) REFUSE()
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) REFUSE()
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) REFUSE()
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) REFUSE()
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) REFUSE()
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) REFUSE()
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) REFUSE()
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) REFUSE()
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) REFUSE()
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) REFUSE()
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) REFUSE()
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) REFUSE()
fmi2Status fmi2CancelStep(fmi2Component c) REFUSE()
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) REFUSE()
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) REFUSE()
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) REFUSE()
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) REFUSE()
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) REFUSE()
