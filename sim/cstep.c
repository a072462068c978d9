/* The master's control step around one FMU controller, in one call from Python.
 *
 * sim.master.Master.step does, for a single FMI 2.0 or 3.0 controller wired directly:
 *   x = clip(q + noise, -1, 1), q = clip(q, -1, 1)   (q = θ / limit, computed by the caller)
 *   set x and r (one set call), doStep(t, h), get y, screen y for non-finite values,
 *   y_cmd = clip(y, -1, 1)
 * with numpy calls and four ctypes crossings; this file does the same operations on the same
 * doubles in one crossing (sim/cstep.py builds and loads it). Every value is the same bit for bit:
 * additions and comparisons only, each in the order numpy does them.
 * Returns 0, or which step failed: 1 set, 2 doStep, 3 get (status in `status`), 4 the unit asked to
 * terminate (FMI 3.0), 5 a non-finite output (the caller names it).
 *
 * Built with HOMEO_CSTEP_PYTHON, the same file is also a Python extension module, homeo_cstep, whose
 * `step` does the rest of the master's work around the call as well: q = θ / limit, and the row's t,
 * x, q, y, r, pose and up written from C, so the master's step makes one call of a built-in function
 * instead of a ctypes call, a numpy divide and three row assignments (sim/cstep.py; ctypes is the
 * fallback where Python's headers are missing). */
#ifdef HOMEO_CSTEP_PYTHON
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#endif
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
    double h;                /* the control interval (homeo_cstep.step) */
    const double *limits;    /* the n joint limits: q = angle / limit (homeo_cstep.step) */
    int64_t row_len;         /* 1 + 2n + m + 1 + 6 + 1: t, x, q, y, r, pose, up (homeo_cstep.step) */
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

#ifdef HOMEO_CSTEP_PYTHON
/* A float64 ndarray of `len` values, aligned and in native byte order (writable when `write`):
 * its data, else NULL. */
static char *float_array(PyObject *a, npy_intp len, int write, npy_intp *stride) {
    PyArrayObject *x = (PyArrayObject *)a;
    if (!PyArray_Check(a) || PyArray_TYPE(x) != NPY_DOUBLE || PyArray_NDIM(x) != 1 || PyArray_DIM(x, 0) != len)
        return NULL;
    if (!PyArray_ISALIGNED(x) || PyArray_ISBYTESWAPPED(x) || (write && !PyArray_ISWRITEABLE(x))) return NULL;
    *stride = PyArray_STRIDE(x, 0);
    return PyArray_BYTES(x);
}

/* step(loop, row, angles, pose, up, t, r, noise_row, write_row) -> code
 * loop: the address of a Loop; angles: the n joint angles (float64 array); pose: a tuple of 6
 * floats; up, t, r: floats; noise_row: the noise block's row or -1. q = angles / limits, then
 * homeo_control_step; when it returns 0 and write_row is true, the row (a float64 array of row_len)
 * gets t, x, q, y, r, pose, up, and the code is 0; -1 when the row was not written because it is
 * not such an array (the caller writes it). Any other code is homeo_control_step's. */
static PyObject *py_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Loop *L;
    char *a, *row;
    npy_intp sa, sr, i, n;
    double t, r, up, pose[6];
    long long noise_row;
    int write, code;
    (void)self;
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "step: expected 9 arguments");
        return NULL;
    }
    L = (Loop *)PyLong_AsVoidPtr(args[0]);
    if (L == NULL) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "step: null loop");
        return NULL;
    }
    n = (npy_intp)L->n;
    a = float_array(args[2], n, 0, &sa);
    if (a == NULL) {
        PyErr_SetString(PyExc_TypeError, "step: angles must be a float64 array of the sensors' length");
        return NULL;
    }
    t = PyFloat_AsDouble(args[5]);
    r = PyFloat_AsDouble(args[6]);
    noise_row = PyLong_AsLongLong(args[7]);
    write = PyObject_IsTrue(args[8]);
    if (PyErr_Occurred()) return NULL;
    for (i = 0; i < n; i++) L->xqy[n + i] = *(const double *)(a + i * sa) / L->limits[i];
    code = homeo_control_step(L, t, L->h, r, (int64_t)noise_row);
    if (code != 0 || !write) return PyLong_FromLong(code);
    row = float_array(args[1], (npy_intp)L->row_len, 1, &sr);
    if (row == NULL || !PyTuple_Check(args[3]) || PyTuple_GET_SIZE(args[3]) != 6) return PyLong_FromLong(-1);
    up = PyFloat_AsDouble(args[4]);
    for (i = 0; i < 6; i++) pose[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(args[3], i));
    if (PyErr_Occurred()) return NULL;
    {
        npy_intp nxqy = 2 * n + (npy_intp)L->m;
        *(double *)row = t;
        for (i = 0; i < nxqy; i++) *(double *)(row + (1 + i) * sr) = L->xqy[i];
        *(double *)(row + (1 + nxqy) * sr) = r;
        for (i = 0; i < 6; i++) *(double *)(row + (2 + nxqy + i) * sr) = pose[i];
        *(double *)(row + (8 + nxqy) * sr) = up;
    }
    return PyLong_FromLong(0);
}

static PyMethodDef methods[] = {
    {"step", (PyCFunction)(void (*)(void))py_step, METH_FASTCALL, "The master's control step (sim/cstep.c)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "homeo_cstep", NULL, -1, methods, NULL, NULL, NULL, NULL};

EXPORT PyObject *PyInit_homeo_cstep(void) {
    import_array();
    return PyModule_Create(&module);
}
#endif
