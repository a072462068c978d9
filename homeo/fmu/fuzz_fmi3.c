/* Randomized call-sequence harness for FMI 3.0 co-simulation units.
 *
 * Loads a unit's shared library with dlopen and calls its FMI functions in random orders, in and
 * out of the legal state sequence, with random value references (valid and invalid) and random
 * values (0, +-1, normals, +-1e300, +-DBL_MAX, denormals, NaN, +-Inf), random step sizes, FMU-state
 * save/restore/serialize round trips with corrupted and truncated buffers, and two live instances.
 * The unit may answer fmi3Error/fmi3Discard; it must never crash, leak, or touch memory it does not
 * own (build the unit and this harness with -fsanitize=address,undefined, or run under valgrind).
 *
 * usage: fuzz_fmi3 LIB TOKEN RESOURCES fuzz SEED NOPS VR:COUNT...   random call sequences
 *        fuzz_fmi3 LIB TOKEN RESOURCES cycles N VR:COUNT...         N instantiate/step/free cycles
 * (COUNT = number of Float64 elements of the variable: 1 for a scalar, n for an array; in cycles
 * mode the VRs are the inputs that are set before each step)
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

#include "fmi3Functions.h"
#include "fuzz_common.h"

static long n_log;
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    char buf[1024];
    (void)env; (void)status; (void)category;
    snprintf(buf, sizeof buf, "%s", message ? message : "(null)");
    n_log++;
}

typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetUInt64TYPE *get_uint64;
    fmi3DoStepTYPE *do_step;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *ser_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3SetDebugLoggingTYPE *debug_logging;
} Api;

static void *need(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "fuzz_fmi3: the unit does not export %s\n", name);
        exit(3);
    }
    return f;
}

static void load(Api *a, void *lib) {
    a->instantiate = need(lib, "fmi3InstantiateCoSimulation");
    a->free_instance = need(lib, "fmi3FreeInstance");
    a->enter_init = need(lib, "fmi3EnterInitializationMode");
    a->exit_init = need(lib, "fmi3ExitInitializationMode");
    a->terminate = need(lib, "fmi3Terminate");
    a->reset = need(lib, "fmi3Reset");
    a->get_float64 = need(lib, "fmi3GetFloat64");
    a->set_float64 = need(lib, "fmi3SetFloat64");
    a->get_uint64 = need(lib, "fmi3GetUInt64");
    a->do_step = need(lib, "fmi3DoStep");
    a->get_state = need(lib, "fmi3GetFMUState");
    a->set_state = need(lib, "fmi3SetFMUState");
    a->free_state = need(lib, "fmi3FreeFMUState");
    a->ser_size = need(lib, "fmi3SerializedFMUStateSize");
    a->serialize = need(lib, "fmi3SerializeFMUState");
    a->deserialize = need(lib, "fmi3DeserializeFMUState");
    a->debug_logging = need(lib, "fmi3SetDebugLogging");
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

static const char *token, *resources;
static fmi3ValueReference vrs[MAX_VR];
static size_t counts[MAX_VR];
static unsigned n_vr;
static long status_count[6];

static void note(fmi3Status s) { status_count[(unsigned)s <= 4 ? (unsigned)s : 5]++; }

/* Random value references (mostly the unit's own, sometimes invalid) and the element count they need. */
static unsigned random_refs(fmi3ValueReference *out, size_t *n_values) {
    unsigned n = below(n_vr + 3);
    *n_values = 0;
    for (unsigned i = 0; i < n; i++) {
        unsigned k = below(10);
        if (k == 0) { out[i] = (fmi3ValueReference)next_u64(); *n_values += 1; }
        else if (k == 1) { out[i] = 0xFFFFFFFFu; *n_values += 1; }
        else { unsigned j = below(n_vr ? n_vr : 1); out[i] = vrs[j]; *n_values += counts[j]; }
    }
    if (below(6) == 0) *n_values = below((unsigned)*n_values + 2); /* a wrong element count */
    return n;
}

static fmi3Instance new_instance(const Api *a) {
    return a->instantiate("fuzz", token, resources, fmi3False, below(2), fmi3False, fmi3False, NULL, 0, NULL,
                          logger, NULL);
}

static void initialise(const Api *a, fmi3Instance c) {
    note(a->enter_init(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    note(a->exit_init(c));
}

static fmi3Status step(const Api *a, fmi3Instance c, double t, double h) {
    fmi3Boolean event = 0, terminate = 0, early = 0;
    fmi3Float64 last = 0;
    return a->do_step(c, t, h, fmi3True, &event, &terminate, &early, &last);
}

static void fuzz(const Api *a, long n_ops) {
    fmi3Instance inst[2] = {NULL, NULL};
    fmi3FMUState states[2][MAX_STATES];
    unsigned n_states[2] = {0, 0};
    double t[2] = {0, 0};
    fmi3ValueReference refs[MAX_VR + 3];
    memset(states, 0, sizeof states);
    for (long op = 0; op < n_ops; op++) {
        unsigned w = below(2);
        fmi3Instance c = inst[w];
        unsigned kind = below(19);
        if (!c) kind = 0;
        switch (kind) {
        case 0:
            if (c) {
                for (unsigned s = 0; s < n_states[w]; s++) note(a->free_state(c, &states[w][s]));
                n_states[w] = 0;
                a->free_instance(c);
            }
            inst[w] = new_instance(a);
            t[w] = 0;
            if (inst[w] && below(4)) initialise(a, inst[w]);
            break;
        case 1: note(a->enter_init(c, below(2), uniform(), random_value(), below(2), random_value())); break;
        case 2: note(a->exit_init(c)); break;
        case 3: case 4: case 5: { /* set, into a buffer of exactly the claimed size */
            size_t nv;
            unsigned n = random_refs(refs, &nv);
            double *values = malloc((nv ? nv : 1) * sizeof(double));
            for (size_t i = 0; i < nv; i++) values[i] = random_value();
            note(a->set_float64(c, refs, n, values, nv));
            free(values);
            break;
        }
        case 6: case 7: {
            size_t nv;
            unsigned n = random_refs(refs, &nv);
            double *values = malloc((nv ? nv : 1) * sizeof(double));
            note(a->get_float64(c, refs, n, values, nv));
            free(values);
            if (below(4) == 0) {
                uint64_t *u = malloc((nv ? nv : 1) * sizeof(uint64_t));
                note(a->get_uint64(c, refs, n, u, nv));
                free(u);
            }
            break;
        }
        case 8: case 9: case 10: case 11: {
            double h = random_step();
            double tc = below(8) ? t[w] : random_value();
            fmi3Status s = step(a, c, tc, h);
            note(s);
            if (s == fmi3OK && isfinite(h)) t[w] += h;
            break;
        }
        case 12:
            if (n_states[w] < MAX_STATES) {
                fmi3FMUState st = NULL;
                fmi3Status s = a->get_state(c, &st);
                note(s);
                if (s <= fmi3Warning && st) states[w][n_states[w]++] = st;
            }
            break;
        case 13:
            if (n_states[w]) {
                unsigned k = below(n_states[w]);
                if (below(2)) note(a->set_state(c, states[w][k]));
                else {
                    note(a->free_state(c, &states[w][k]));
                    states[w][k] = states[w][--n_states[w]];
                }
            }
            break;
        case 14: {
            fmi3FMUState st = NULL;
            size_t size = 0;
            if (a->get_state(c, &st) > fmi3Warning || !st) break;
            if (a->ser_size(c, st, &size) <= fmi3Warning && size > 0 && size < (1u << 26)) {
                unsigned char *buf = malloc(size);
                if (buf && a->serialize(c, st, (fmi3Byte *)buf, size) <= fmi3Warning) {
                    size_t used = corrupt(buf, size);
                    fmi3FMUState back = NULL;
                    fmi3Status s = a->deserialize(c, (const fmi3Byte *)buf, used, &back);
                    note(s);
                    if (s <= fmi3Warning && back) {
                        note(a->set_state(c, back));
                        note(a->free_state(c, &back));
                    }
                }
                free(buf);
            }
            note(a->free_state(c, &st));
            break;
        }
        case 15: note(a->reset(c)); t[w] = 0; if (below(2)) initialise(a, c); break;
        case 16: note(a->terminate(c)); break;
        case 17: note(a->debug_logging(c, below(2), 0, NULL)); break;
        case 18: { fmi3FMUState none = NULL; note(a->free_state(c, &none)); break; }
        }
    }
    for (unsigned w = 0; w < 2; w++)
        if (inst[w]) {
            for (unsigned s = 0; s < n_states[w]; s++) note(a->free_state(inst[w], &states[w][s]));
            a->free_instance(inst[w]);
        }
}

static void cycles(const Api *a, long n) {
    static double in[MAX_VR * 16];
    long rss_after_first = 0;
    size_t total = 0;
    for (unsigned i = 0; i < n_vr; i++) total += counts[i];
    if (total > sizeof in / sizeof in[0]) total = sizeof in / sizeof in[0];
    for (size_t i = 0; i < total; i++) in[i] = 0.1;
    for (long k = 0; k < n; k++) {
        fmi3Instance c = new_instance(a);
        if (!c) { fprintf(stderr, "fuzz_fmi3: instantiate failed in cycle %ld\n", k); exit(4); }
        initialise(a, c);
        for (int s = 0; s < 10; s++) {
            note(a->set_float64(c, vrs, n_vr, in, total));
            note(step(a, c, 0.01 * s, 0.01));
        }
        fmi3FMUState st = NULL;
        if (a->get_state(c, &st) <= fmi3Warning && st) note(a->free_state(c, &st));
        note(a->terminate(c));
        a->free_instance(c);
        if (k == n / 10) rss_after_first = rss_kb();
    }
    printf("cycles=%ld rss_kb_at_10pct=%ld rss_kb_end=%ld ", n, rss_after_first, rss_kb());
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB TOKEN RESOURCES fuzz SEED NOPS VR:COUNT... | cycles N VR:COUNT...\n", argv[0]);
        return 2;
    }
    token = argv[2];
    resources = argv[3];
    int fuzz_mode = strcmp(argv[4], "fuzz") == 0;
    int first_vr = fuzz_mode ? 7 : 6;
    for (int i = first_vr; i < argc && n_vr < MAX_VR; i++) {
        char *end;
        vrs[n_vr] = (fmi3ValueReference)strtoul(argv[i], &end, 10);
        counts[n_vr] = *end == ':' ? strtoul(end + 1, NULL, 10) : 1;
        n_vr++;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "fuzz_fmi3: %s\n", dlerror()); return 3; }
    Api a;
    load(&a, lib);
    if (fuzz_mode) {
        rng_state = strtoull(argv[5], NULL, 10);
        long n_ops = atol(argv[6]);
        fuzz(&a, n_ops);
        printf("ops=%ld ", n_ops);
    } else {
        cycles(&a, atol(argv[5]));
    }
    printf("ok=%ld warning=%ld discard=%ld error=%ld fatal=%ld other=%ld log=%ld\n", status_count[0],
           status_count[1], status_count[2], status_count[3], status_count[4], status_count[5], n_log);
    dlclose(lib);
    return 0;
}
