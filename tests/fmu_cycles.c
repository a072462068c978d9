/* Instantiate/free cycles of a homeo FMI 2.0 or 3.0 unit, for valgrind: every cycle instantiates,
 * initializes, steps, saves/serializes/deserializes/restores/frees the FMU state, makes one refused
 * call and one refused instantiation, then frees.
 * usage: fmu_cycles 2|3 LIBRARY TOKEN N_INPUTS CYCLES [leak]
 * With "leak" the last instance is not freed: valgrind must then report it (the check can fail). */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

static void log2(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; (void)m;
}
static void log3(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m) {
    (void)e; (void)s; (void)c; (void)m;
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }

static int leak_last;

static int cycles2(void *lib, const char *token, int n, int cycles) {
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2DoStep) LOAD(fmi2GetFMUstate)
    LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance) LOAD(fmi2Reset)
    fmi2CallbackFunctions cb = {log2, calloc, free, NULL, NULL};
    fmi2ValueReference vr[64];
    fmi2Real x[64];
    int i, k;
    for (i = 0; i < n; i++) { vr[i] = (fmi2ValueReference)(i + 1); x[i] = 0.1 * i; }
    for (k = 0; k < cycles; k++) {
        fmi2FMUstate s = NULL, t = NULL;
        size_t size;
        fmi2Byte *bytes;
        fmi2Component c = fmi2Instantiate("cycle", fmi2CoSimulation, token, "", &cb, fmi2False, fmi2False);
        if (!c || fmi2Instantiate("bad", fmi2CoSimulation, "{wrong}", "", &cb, fmi2False, fmi2False)) return 1;
        fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        for (i = 0; i < 3; i++) {
            fmi2SetReal(c, vr, (size_t)n, x);
            if (fmi2DoStep(c, 0.01 * i, 0.01, fmi2True) != fmi2OK) return 1;
        }
        fmi2GetFMUstate(c, &s);
        fmi2SerializedFMUstateSize(c, s, &size);
        bytes = (fmi2Byte *)malloc(size);
        fmi2SerializeFMUstate(c, s, bytes, size);
        fmi2DeSerializeFMUstate(c, bytes, size, &t);
        fmi2SetFMUstate(c, t);
        free(bytes);
        fmi2FreeFMUstate(c, &s);
        fmi2FreeFMUstate(c, &t);
        fmi2Terminate(c);
        if (fmi2DoStep(c, 0.0, -1.0, fmi2True) != fmi2Error) return 1; /* into the error state */
        if (fmi2Terminate(c) != fmi2Error) return 1;                    /* refused there */
        fmi2Reset(c);
        if (!(leak_last && k == cycles - 1)) fmi2FreeInstance(c);
    }
    return 0;
}

static int cycles3(void *lib, const char *token, int n, int cycles) {
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3EnterInitializationMode) LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3SetFloat64) LOAD(fmi3DoStep) LOAD(fmi3GetFMUState) LOAD(fmi3SetFMUState) LOAD(fmi3FreeFMUState)
    LOAD(fmi3SerializedFMUStateSize) LOAD(fmi3SerializeFMUState) LOAD(fmi3DeserializeFMUState)
    LOAD(fmi3Terminate) LOAD(fmi3FreeInstance) LOAD(fmi3Reset)
    fmi3ValueReference vr = 1;
    fmi3Float64 x[64];
    fmi3Boolean b;
    fmi3Float64 last;
    int i, k;
    for (i = 0; i < n; i++) x[i] = 0.1 * i;
    for (k = 0; k < cycles; k++) {
        fmi3FMUState s = NULL, t = NULL;
        size_t size;
        fmi3Byte *bytes;
        fmi3Instance c = fmi3InstantiateCoSimulation("cycle", token, "", fmi3False, fmi3False, fmi3False, fmi3False,
                                                     NULL, 0, NULL, log3, NULL);
        if (!c || fmi3InstantiateCoSimulation("bad", "{wrong}", "", fmi3False, fmi3False, fmi3False, fmi3False,
                                              NULL, 0, NULL, log3, NULL)) return 1;
        fmi3EnterInitializationMode(c, fmi3False, 0, 0, fmi3False, 0);
        fmi3ExitInitializationMode(c);
        for (i = 0; i < 3; i++) {
            fmi3SetFloat64(c, &vr, 1, x, (size_t)n);
            if (fmi3DoStep(c, 0.01 * i, 0.01, fmi3True, &b, &b, &b, &last) != fmi3OK) return 1;
        }
        fmi3GetFMUState(c, &s);
        fmi3SerializedFMUStateSize(c, s, &size);
        bytes = (fmi3Byte *)malloc(size);
        fmi3SerializeFMUState(c, s, bytes, size);
        fmi3DeserializeFMUState(c, bytes, size, &t);
        fmi3SetFMUState(c, t);
        free(bytes);
        fmi3FreeFMUState(c, &s);
        fmi3FreeFMUState(c, &t);
        fmi3Terminate(c);
        if (fmi3DoStep(c, 0.0, -1.0, fmi3True, &b, &b, &b, &last) != fmi3Error) return 1; /* error state */
        if (fmi3Terminate(c) != fmi3Error) return 1;                                     /* refused */
        fmi3Reset(c);
        if (!(leak_last && k == cycles - 1)) fmi3FreeInstance(c);
    }
    return 0;
}

int main(int argc, char **argv) {
    void *lib;
    int rc;
    if (argc != 6 && argc != 7) {
        fprintf(stderr, "usage: fmu_cycles 2|3 LIBRARY TOKEN N_INPUTS CYCLES [leak]\n");
        return 2;
    }
    leak_last = argc == 7;
    lib = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    rc = argv[1][0] == '2' ? cycles2(lib, argv[3], atoi(argv[4]), atoi(argv[5]))
                           : cycles3(lib, argv[3], atoi(argv[4]), atoi(argv[5]));
    dlclose(lib);
    if (rc == 0) printf("%s cycles ok\n", argv[5]);
    return rc;
}
