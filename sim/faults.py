"""Faults of a unit during a run: an error status, non-finite outputs, diverging learning.

Each becomes a `UnitFault` (a `HomeoError`: one line, no traceback) naming the unit, the control
step k, the time t_k and the variable or FMI function at fault, plus the unit's last error message
from its logger. The run loop stops at the first fault; what was computed up to that step stays in
the run folder (see `sim.run`), together with the fault.
"""

import collections

import numpy as np
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError

# A learned variable larger than this in magnitude counts as diverged (homeokinetic C, A stay O(1)).
DIVERGENCE_BOUND = 1e6


class UnitFault(HomeoError):
    """A unit failed mid-run. Attributes: unit, step, t, variable (or FMI function), what."""

    def __init__(self, unit, step, t, variable, what):
        self.unit, self.step, self.t, self.variable, self.what = unit, step, t, variable, what
        super().__init__(
            f"units.{unit}: {variable} {what} at step {step} (t = {t:.6g} s); the run stopped there"
        )


class UnitLog:
    """Keeps a unit's last log messages (status, category, text): `record` is the `log` of its
    `homeo.fmu.instance.Instance`, which hands it the decoded messages of the FMI logger."""

    STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")

    def __init__(self, keep=20):
        self.messages = collections.deque(maxlen=keep)

    def record(self, status, category, text):
        self.messages.append((int(status), category, text))

    def last_error(self):
        """The most recent message with status warning or worse, as 'status: text', or ''."""
        for status, _, text in reversed(self.messages):
            if status >= 1:
                return f"{self.STATUS[status] if status < 6 else status}: {text}"
        return ""


def call_failed(unit, step, t, exc, log=None):
    """The UnitFault for an FMI call that returned an error status (FMPy's FMICallException)."""
    status = getattr(exc, "status", None)
    label = UnitLog.STATUS[status] if isinstance(status, int) and 0 <= status < 6 else str(status)
    what = f"returned status {label}"
    last = log.last_error() if log is not None else ""
    if last:
        what += f" (the unit said: {last})"
    return UnitFault(unit, step, t, getattr(exc, "function", "an FMI call"), what)


def check_outputs(unit, step, t, values, name="y"):
    """Raise a UnitFault naming the first non-finite element `y[j]` (1-based) of `values`."""
    if np.all(np.isfinite(values)):
        return
    j = int(np.flatnonzero(~np.isfinite(values))[0])
    raise UnitFault(unit, step, t, f"output {name}[{j + 1}]", f"is {float(values[j])!r}")


def learned_variables(md):
    """[(name, value references, element count, shape)] of a unit's Real/Float64 locals.

    FMI 2: each scalar local (e.g. `C[3,4]`) is its own entry; FMI 3: one entry per array.
    """
    out = []
    for v in md.modelVariables:
        if v.causality == "local" and v.type in ("Real", "Float64"):
            shape = tuple(int(s) for s in v.shape) if getattr(v, "shape", None) else ()
            out.append((v.name, v.valueReference, int(np.prod(shape)) if shape else 1, shape))
    return out


def _element_name(name, shape, flat):
    """`C[i,j]` (1-based) for element `flat` of an FMI 3 array `C` of `shape`."""
    if not shape:
        return name
    idx = np.unravel_index(flat, shape)
    return f"{name}[{','.join(str(int(i) + 1) for i in idx)}]"


def check_learning(unit, step, t, names, values, shapes=None, bound=DIVERGENCE_BOUND):
    """Raise a UnitFault if a learned value is non-finite or larger than `bound` in magnitude.

    `names[i]` is the variable of `values[i]` (FMI 2), or, with `shapes`, `names`/`shapes` describe
    consecutive arrays laid out in `values` (FMI 3).
    """
    values = np.asarray(values, dtype=float)
    bad = ~np.isfinite(values) | (np.abs(values) > bound)
    if not bad.any():
        return
    i = int(np.flatnonzero(bad)[0])
    if shapes is None:
        variable = names[i]
    else:
        offset = 0
        for name, shape in zip(names, shapes):
            size = int(np.prod(shape)) if shape else 1
            if i < offset + size:
                variable = _element_name(name, shape, i - offset)
                break
            offset += size
    what = (
        f"is {float(values[i])!r}" if not np.isfinite(values[i]) else f"is {values[i]:.3g}, beyond ±{bound:g}"
    )
    raise UnitFault(unit, step, t, f"learned {variable}", f"{what}: learning diverged")


class LearnedCheck:
    """Reads a unit's learned locals (Real/Float64 `local` variables) and checks them.

    Calling it with (step, t) raises a UnitFault when one is non-finite or beyond `bound`. A unit
    without locals (or a Python unit) is never at fault here.
    """

    def __init__(self, unit, bound=DIVERGENCE_BOUND):
        self.unit, self.bound = unit, bound
        md = getattr(unit, "md", None)
        self.variables = learned_variables(md) if md is not None else []
        self.refs = [vr for _, vr, _, _ in self.variables]
        self.count = sum(n for _, _, n, _ in self.variables)
        # one raw get call into a buffer prepared once (FMPy's getReal builds lists every call)
        self._port = unit.port(self.refs, self.count) if self.variables else None
        self._names = [v[0] for v in self.variables]  # made once: 312 names for the 12 × 12 unit
        self._shapes = [v[3] for v in self.variables] if getattr(unit, "fmi3", False) else None

    def __call__(self, step, t):
        if self._port is None or getattr(self.unit, "fmu", None) is None:
            return
        try:
            values = self.unit.read(self._port)
        except FMICallException as e:
            raise call_failed(self.unit.name, step, t, e, getattr(self.unit, "log", None)) from None
        check_learning(self.unit.name, step, t, self._names, values, self._shapes, self.bound)
