/* Randomized call-sequence harness for FMI 2.0 co-simulation units.
 *
 * Loads a unit's shared library with dlopen and calls its FMI functions in random orders, in and
 * out of the legal state sequence, with random value references (valid and invalid) and random
 * values (0, +-1, normals, +-1e300, +-DBL_MAX, denormals, NaN, +-Inf), random step sizes, FMU-state
 * save/restore/serialize round trips with corrupted and truncated buffers, and two live instances.
 * The unit may answer fmi2Error/fmi2Discard; it must never crash, leak, or touch memory it does not
 * own (build the unit and this harness with -fsanitize=address,undefined, or run under valgrind).
 *
 * usage: fuzz_fmi2 LIB GUID RESOURCES fuzz SEED NOPS VR...      random call sequences
 *        fuzz_fmi2 LIB GUID RESOURCES cycles N VR...            N instantiate/step/free cycles
 *        (in cycles mode the VRs are the inputs that are set before each step)
 * Prints one summary line "key=value ..." on stdout; exit status 0 when the run completed.
 */
#include <dlfcn.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fuzz_common.h"

/* Memory callbacks that count what the unit allocates and frees through them. */
static long n_alloc, n_free, n_log;
static void *count_alloc(size_t n, size_t size) {
    void *p = calloc(n ? n : 1, size ? size : 1);
    if (p) n_alloc++;
    return p;
}
static void count_free(void *p) {
    if (p) n_free++;
    free(p);
}
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char buf[1024];
    va_list ap;
    (void)env; (void)name; (void)status; (void)category;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "(null)", ap);
    va_end(ap);
    n_log++;
}

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *ser_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2SetDebugLoggingTYPE *debug_logging;
    fmi2GetStatusTYPE *get_status;
} Api;

static void *need(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "fuzz_fmi2: the unit does not export %s\n", name);
        exit(3);
    }
    return f;
}

static void load(Api *a, void *lib) {
    a->instantiate = need(lib, "fmi2Instantiate");
    a->free_instance = need(lib, "fmi2FreeInstance");
    a->setup = need(lib, "fmi2SetupExperiment");
    a->enter_init = need(lib, "fmi2EnterInitializationMode");
    a->exit_init = need(lib, "fmi2ExitInitializationMode");
    a->terminate = need(lib, "fmi2Terminate");
    a->reset = need(lib, "fmi2Reset");
    a->get_real = need(lib, "fmi2GetReal");
    a->set_real = need(lib, "fmi2SetReal");
    a->get_integer = need(lib, "fmi2GetInteger");
    a->do_step = need(lib, "fmi2DoStep");
    a->get_state = need(lib, "fmi2GetFMUstate");
    a->set_state = need(lib, "fmi2SetFMUstate");
    a->free_state = need(lib, "fmi2FreeFMUstate");
    a->ser_size = need(lib, "fmi2SerializedFMUstateSize");
    a->serialize = need(lib, "fmi2SerializeFMUstate");
    a->deserialize = need(lib, "fmi2DeSerializeFMUstate");
    a->debug_logging = need(lib, "fmi2SetDebugLogging");
    a->get_status = need(lib, "fmi2GetStatus");
}

static long rss_kb(void) {
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f) {
        if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
        fclose(f);
    }
    return resident * 4;
}

static fmi2CallbackFunctions callbacks = {logger, count_alloc, count_free, NULL, NULL};
static const char *guid, *resources;
static fmi2ValueReference vrs[MAX_VR];
static unsigned n_vr;
static long status_count[6];

static void note(fmi2Status s) { status_count[(unsigned)s <= 4 ? (unsigned)s : 5]++; }

/* A random list of value references: mostly the unit's own, sometimes out of range. */
static unsigned random_refs(fmi2ValueReference *out) {
    unsigned n = below(n_vr + 3);
    for (unsigned i = 0; i < n; i++) {
        unsigned k = below(10);
        out[i] = k == 0 ? (fmi2ValueReference)next_u64() : k == 1 ? 0xFFFFFFFFu : vrs[below(n_vr ? n_vr : 1)];
    }
    return n;
}

static fmi2Component new_instance(const Api *a) {
    return a->instantiate("fuzz", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, below(2));
}

static void initialise(const Api *a, fmi2Component c) {
    note(a->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    note(a->enter_init(c));
    note(a->exit_init(c));
}

static void fuzz(const Api *a, long n_ops) {
    fmi2Component inst[2] = {NULL, NULL};
    fmi2FMUstate states[2][MAX_STATES];
    unsigned n_states[2] = {0, 0};
    double t[2] = {0, 0};
    fmi2ValueReference refs[MAX_VR + 3];
    memset(states, 0, sizeof states);
    for (long op = 0; op < n_ops; op++) {
        unsigned w = below(2);
        fmi2Component c = inst[w];
        unsigned kind = below(20);
        if (!c) kind = 0;
        switch (kind) {
        case 0: /* instantiate (after freeing an existing instance) */
            if (c) {
                for (unsigned s = 0; s < n_states[w]; s++) note(a->free_state(c, &states[w][s]));
                n_states[w] = 0;
                a->free_instance(c);
            }
            inst[w] = new_instance(a);
            t[w] = 0;
            if (inst[w] && below(4)) initialise(a, inst[w]);
            break;
        case 1: note(a->setup(c, below(2), uniform(), random_value(), below(2), random_value())); break;
        case 2: note(a->enter_init(c)); break;
        case 3: note(a->exit_init(c)); break;
        case 4: case 5: case 6: { /* set inputs/parameters */
            unsigned n = random_refs(refs);
            double *values = malloc((n ? n : 1) * sizeof(double)); /* exactly n: overruns are caught */
            for (unsigned i = 0; i < n; i++) values[i] = random_value();
            note(a->set_real(c, refs, n, values));
            free(values);
            break;
        }
        case 7: case 8: { /* get */
            unsigned n = random_refs(refs);
            double *values = malloc((n ? n : 1) * sizeof(double));
            note(a->get_real(c, refs, n, values));
            free(values);
            if (below(4) == 0) {
                int *ivalues = malloc((n ? n : 1) * sizeof(int));
                note(a->get_integer(c, refs, n, ivalues));
                free(ivalues);
            }
            break;
        }
        case 9: case 10: case 11: case 12: { /* step, sometimes at a wrong time or with a wrong h */
            double h = random_step();
            double tc = below(8) ? t[w] : random_value();
            fmi2Status s = a->do_step(c, tc, h, below(2));
            note(s);
            if (s == fmi2OK && isfinite(h)) t[w] += h;
            break;
        }
        case 13: /* save a state */
            if (n_states[w] < MAX_STATES) {
                fmi2FMUstate st = NULL;
                fmi2Status s = a->get_state(c, &st);
                note(s);
                if (s <= fmi2Warning && st) states[w][n_states[w]++] = st;
            }
            break;
        case 14: /* restore or free a saved state */
            if (n_states[w]) {
                unsigned k = below(n_states[w]);
                if (below(2)) note(a->set_state(c, states[w][k]));
                else {
                    note(a->free_state(c, &states[w][k]));
                    states[w][k] = states[w][--n_states[w]];
                }
            }
            break;
        case 15: { /* serialize a state, damage the bytes, deserialize */
            fmi2FMUstate st = NULL;
            size_t size = 0;
            if (a->get_state(c, &st) > fmi2Warning || !st) break;
            if (a->ser_size(c, st, &size) <= fmi2Warning && size > 0 && size < (1u << 26)) {
                unsigned char *buf = malloc(size);
                if (buf && a->serialize(c, st, (fmi2Byte *)buf, size) <= fmi2Warning) {
                    size_t used = corrupt(buf, size);
                    fmi2FMUstate back = NULL;
                    fmi2Status s = a->deserialize(c, (const fmi2Byte *)buf, used, &back);
                    note(s);
                    if (s <= fmi2Warning && back) {
                        note(a->set_state(c, back));
                        note(a->free_state(c, &back));
                    }
                }
                free(buf);
            }
            note(a->free_state(c, &st));
            break;
        }
        case 16: note(a->reset(c)); t[w] = 0; if (below(2)) initialise(a, c); break;
        case 17: note(a->terminate(c)); break;
        case 18: note(a->debug_logging(c, below(2), 0, NULL)); break;
        case 19: { fmi2Status st; note(a->get_status(c, fmi2DoStepStatus, &st)); break; }
        }
    }
    for (unsigned w = 0; w < 2; w++)
        if (inst[w]) {
            for (unsigned s = 0; s < n_states[w]; s++) note(a->free_state(inst[w], &states[w][s]));
            a->free_instance(inst[w]);
        }
}

/* N cycles of instantiate, initialise, 10 steps, save/free a state, free; RSS sampled along the way. */
static void cycles(const Api *a, long n) {
    double in[MAX_VR];
    long rss_after_first = 0;
    for (unsigned i = 0; i < n_vr; i++) in[i] = 0.1;
    for (long k = 0; k < n; k++) {
        fmi2Component c = new_instance(a);
        if (!c) { fprintf(stderr, "fuzz_fmi2: instantiate failed in cycle %ld\n", k); exit(4); }
        initialise(a, c);
        for (int s = 0; s < 10; s++) {
            note(a->set_real(c, vrs, n_vr, in));
            note(a->do_step(c, 0.01 * s, 0.01, fmi2True));
        }
        fmi2FMUstate st = NULL;
        if (a->get_state(c, &st) <= fmi2Warning && st) note(a->free_state(c, &st));
        note(a->terminate(c));
        a->free_instance(c);
        if (k == n / 10) rss_after_first = rss_kb();
    }
    printf("cycles=%ld rss_kb_at_10pct=%ld rss_kb_end=%ld ", n, rss_after_first, rss_kb());
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB GUID RESOURCES fuzz SEED NOPS VR... | cycles N VR...\n", argv[0]);
        return 2;
    }
    guid = argv[2];
    resources = argv[3];
    int fuzz_mode = strcmp(argv[4], "fuzz") == 0;
    int first_vr = fuzz_mode ? 7 : 6;
    for (int i = first_vr; i < argc && n_vr < MAX_VR; i++) vrs[n_vr++] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "fuzz_fmi2: %s\n", dlerror()); return 3; }
    Api a;
    load(&a, lib);
    if (fuzz_mode) {
        rng_state = strtoull(argv[5], NULL, 10);
        long n_ops = argc > 6 ? atol(argv[6]) : 1000;
        fuzz(&a, n_ops);
        printf("ops=%ld ", n_ops);
    } else {
        cycles(&a, atol(argv[5]));
    }
    printf("ok=%ld warning=%ld discard=%ld error=%ld fatal=%ld other=%ld alloc=%ld free=%ld log=%ld\n",
           status_count[0], status_count[1], status_count[2], status_count[3], status_count[4], status_count[5],
           n_alloc, n_free, n_log);
    dlclose(lib);
    return 0;
}
