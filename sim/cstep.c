/* The master's control step around one FMU controller, in one call from Python (issue 15).
 *
 * sim.master.Master.step does, for a single FMI 2.0 or 3.0 controller wired directly:
 *   x = clip(q + noise, -1, 1), q = clip(q, -1, 1)   (q = θ / limit, computed by the caller)
 *   set x and r (one set call), doStep(t, h), get y, screen y for non-finite values,
 *   y_cmd = clip(y, -1, 1)
 * with numpy calls and four ctypes crossings; this file does the same operations on the same
 * doubles in one crossing (sim/cstep.py builds and loads it). Every value is the same bit for bit:
 * additions and comparisons only, each in the order numpy does them.
 * Returns 0, or which step failed: 1 set, 2 doStep, 3 get (status in `status`), 4 the unit asked to
 * terminate (FMI 3.0), 5 a non-finite output (the caller names it). */
#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

typedef int (*Set2)(void *, const uint32_t *, size_t, const double *);
typedef int (*Get2)(void *, const uint32_t *, size_t, double *);
typedef int (*Step2)(void *, double, double, int);
typedef int (*Set3)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*Get3)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*Step3)(void *, double, double, _Bool, _Bool *, _Bool *, _Bool *, double *);

typedef struct {
    int64_t fmi3;
    void *component;
    void *set, *step, *get;
    const uint32_t *in_refs; /* x[1..n] then r: one set call */
    int64_t n_in_refs;       /* value references (FMI 3.0: variables) */
    double *in_values;       /* n x values then r when has_r */
    int64_t n_in_values;
    int64_t has_r;
    const uint32_t *out_refs;
    int64_t n_out_refs;
    double *out_values;      /* the unit's outputs y[1..m] */
    int64_t m;
    int64_t n;               /* sensors */
    double *xqy;             /* x[n], q[n], y_cmd[m]: q written by the caller */
    const double *noise;     /* NOISE_BLOCK rows of n, or NULL */
    int64_t status;          /* the failed call's status */
    _Bool event, terminate, early;
    double last;
} Loop;

static double clip1(double v) { /* np.minimum(v, 1.0) then np.maximum(v, -1.0), NaN kept */
    v = v > 1.0 ? 1.0 : v;
    return v < -1.0 ? -1.0 : v;
}

EXPORT int homeo_control_step(Loop *L, double t, double h, double r, int64_t noise_row) {
    int64_t i, n = L->n, m = L->m;
    double *x = L->xqy, *q = L->xqy + n, *y = L->xqy + 2 * n;
    int status;
    if (noise_row >= 0) {
        const double *e = L->noise + noise_row * n;
        for (i = 0; i < n; i++) x[i] = clip1(q[i] + e[i]);
    } else {
        for (i = 0; i < n; i++) x[i] = clip1(q[i]);
    }
    for (i = 0; i < n; i++) q[i] = clip1(q[i]);
    for (i = 0; i < n; i++) L->in_values[i] = x[i];
    if (L->has_r) L->in_values[n] = r;
    if (L->fmi3) {
        status = ((Set3)L->set)(L->component, L->in_refs, (size_t)L->n_in_refs, L->in_values, (size_t)L->n_in_values);
        if (status > 1) { L->status = status; return 1; }
        status = ((Step3)L->step)(L->component, t, h, 1, &L->event, &L->terminate, &L->early, &L->last);
        if (status > 1) { L->status = status; return 2; }
        if (L->terminate) return 4;
        status = ((Get3)L->get)(L->component, L->out_refs, (size_t)L->n_out_refs, L->out_values, (size_t)m);
        if (status > 1) { L->status = status; return 3; }
    } else {
        status = ((Set2)L->set)(L->component, L->in_refs, (size_t)L->n_in_values, L->in_values);
        if (status > 1) { L->status = status; return 1; }
        status = ((Step2)L->step)(L->component, t, h, 1);
        if (status > 1) { L->status = status; return 2; }
        status = ((Get2)L->get)(L->component, L->out_refs, (size_t)m, L->out_values);
        if (status > 1) { L->status = status; return 3; }
    }
    for (i = 0; i < m; i++) {
        double v = L->out_values[i];
        if (!(v - v == 0.0)) return 5; /* inf or NaN */
    }
    for (i = 0; i < m; i++) y[i] = clip1(L->out_values[i]);
    return 0;
}
