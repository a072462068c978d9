"""`homeo bench fmu`: per-step cost of the 12 × 12 Homeokinetic unit beside the numpy step.

The unit is driven through FMPy's raw ctypes functions (set inputs, doStep, get outputs) with
preallocated buffers, the way a master loop calls it; the numpy reference is
`homeo.homeokinetic.Homeokinetic.step` on the same inputs. Both run in this process, alternating,
best of `repeats`; the result is printed as a ratio. Times are CPU time of the calling thread
(`time.thread_time`), so that other processes on a shared machine do not inflate them.
"""

import ctypes
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.fmu.check import test_inputs


@dataclass
class BenchResult:
    """Microseconds per step: the unit for each FMI version, and numpy; steps and repeats."""

    fmu_us: dict
    numpy_us: float
    steps: int
    repeats: int
    n: int


def _time_fmu(path, xs, h=0.01):
    from homeo.fmu.session import Session

    s = Session(path, h=h)
    n = xs.shape[1]
    xs = np.ascontiguousarray(xs)
    y = np.zeros(n)
    y_ptr = y.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    x_ptrs = [xs[k].ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for k in range(len(xs))]
    times = [k * h for k in range(len(xs))]
    dll, c = s.fmu.dll, s.fmu.component
    if s.version == 2:
        x_vr = (ctypes.c_uint32 * n)(*s.x_refs)
        y_vr = (ctypes.c_uint32 * n)(*s.y_refs)
        set_real, do_step, get_real = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
        start = time.thread_time()
        for k in range(len(xs)):
            set_real(c, x_vr, n, x_ptrs[k])
            do_step(c, times[k], h, 1)
            get_real(c, y_vr, n, y_ptr)
        elapsed = time.thread_time() - start
    else:
        x_vr = (ctypes.c_uint32 * 1)(*s.x_refs)
        y_vr = (ctypes.c_uint32 * 1)(*s.y_refs)
        set_f, do_step, get_f = dll.fmi3SetFloat64, dll.fmi3DoStep, dll.fmi3GetFloat64
        flag, last = ctypes.c_bool(), ctypes.c_double()
        ref = ctypes.byref
        start = time.thread_time()
        for k in range(len(xs)):
            set_f(c, x_vr, 1, x_ptrs[k], n)
            do_step(c, times[k], h, True, ref(flag), ref(flag), ref(flag), ref(last))
            get_f(c, y_vr, 1, y_ptr, n)
        elapsed = time.thread_time() - start
    y_last = y.copy()
    s.close()
    return elapsed / len(xs) * 1e6, y_last


def _time_numpy(xs):
    from homeo.homeokinetic import Homeokinetic

    ctrl = Homeokinetic(xs.shape[1], xs.shape[1])
    start = time.thread_time()
    for x in xs:
        y = ctrl.step(x)
    return (time.thread_time() - start) / len(xs) * 1e6, y


def bench_fmu(steps=2000, repeats=3, name="Homeokinetic", dist=DIST):
    """Measure the unit (FMI 2.0 and 3.0 builds) and numpy side by side; returns a `BenchResult`."""
    paths = {v: Path(dist) / f"fmi{v}" / f"{name}.fmu" for v in (2, 3)}
    for p in paths.values():
        if not p.exists():
            raise HomeoError(f"bench fmu: {p} not found (build the units with `homeo fmu build`)")
    xs = test_inputs(12, steps)
    best = {2: np.inf, 3: np.inf, "numpy": np.inf}
    for _ in range(repeats):
        for v in (2, 3):
            us, y_fmu = _time_fmu(paths[v], xs)
            best[v] = min(best[v], us)
        us, y_np = _time_numpy(xs)
        best["numpy"] = min(best["numpy"], us)
        if not np.allclose(y_fmu, y_np, rtol=0, atol=1e-9):
            raise HomeoError("bench fmu: the unit and numpy disagree on the benchmark inputs")
    return BenchResult({2: best[2], 3: best[3]}, best["numpy"], steps, repeats, 12)


def format_bench(r):
    """The bench table, with the ratio and the targets."""
    lines = [f"bench fmu: Homeokinetic {r.n}×{r.n}, {r.steps} steps, best of {r.repeats} (CPU µs per step)"]
    for v, us in sorted(r.fmu_us.items()):
        lines.append(
            f"  unit, FMI {v}.0 via FMPy raw calls (set x, doStep, get y)  {us:8.2f}   "
            f"numpy/unit = {r.numpy_us / us:5.1f}×"
        )
    lines.append(f"  numpy Homeokinetic.step                               {r.numpy_us:8.2f}")
    ok = all(us <= 15.0 and r.numpy_us / us >= 5.0 for us in r.fmu_us.values())
    lines.append(f"  targets: unit ≤ 15 µs per step and ≥ 5× faster than numpy: {'met' if ok else 'NOT met'}")
    return "\n".join(lines)
