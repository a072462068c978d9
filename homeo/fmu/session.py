"""Drive a co-simulation unit through FMPy: the loop of docs/fmu_reference.md in a few calls.

`Session(path)` instantiates and initializes the unit; `step(x)` sets the inputs, calls
doStep(t_k, h) with t_k = t0 + k·h from an integer counter, and returns the outputs, which belong
to t_k + h. Works for FMI 2.0 (scalar variables) and FMI 3.0 (arrays) units.
"""

import shutil

import numpy as np
from fmpy import extract, read_model_description

from homeo.errors import HomeoError
from homeo.fmu.access import find_matrix, find_port
from homeo.fmu.instance import Instance


def _variables_by_name(md):
    return {v.name: v for v in md.modelVariables}


class Session(Instance):
    """One instance of a unit at `path` (a .fmu file or an extracted folder), a
    `homeo.fmu.instance.Instance` that knows its variables by name.

    The unit's log messages are collected in `messages` as (status, category, text); `guid`
    overrides the token passed to instantiate (to test refusals); `call_log(function, status)`
    sees every FMI call (e.g. `call_log=print`).
    """

    def __init__(
        self,
        path,
        params=None,
        h=0.01,
        t0=0.0,
        instance_name="unit",
        unzipdir=None,
        model_description=None,
        guid=None,
        logging_on=False,
        call_log=None,
    ):
        md = model_description or read_model_description(str(path))
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(str(path))
        self.vars = _variables_by_name(md)
        self.messages = []
        self.component = None
        log = lambda status, category, text: self.messages.append((status, category, text))  # noqa: E731
        try:
            super().__init__(self.unzipdir, md, instance_name, log, call_log, logging_on, token=guid)
            self.h, self.k = h, 0
            # the ports x, y of the port convention, when the unit has them
            self.x_refs, self.n_x = self.refs("x") if self.has("x") else ([], 0)
            self.y_refs, self.n_y = self.refs("y") if self.has("y") else ([], 0)
            self.setup(t0)
            self.enter_initialization()
            for name, value in (params or {}).items():
                self.set(name, value)
            self.exit_initialization()
        except BaseException:
            self._release()
            raise

    def has(self, name):
        """Whether the unit has a variable `name` (FMI 2.0: or its elements `name[1]`, …)."""
        return name in self.vars or any(v.startswith(name + "[") for v in self.vars)

    def refs(self, name):
        """Value references of variable `name` (its elements for FMI 2.0) and its element count
        (`homeo.fmu.access.find_port`, or `find_matrix` for FMI 2.0 matrix elements `P[i,j]`)."""
        found = find_port(self.md, name, types=None)
        if found is None and (matrix := find_matrix(self.md, name)) is not None:
            found = matrix[0], int(np.prod(matrix[1]))
        if found is None:
            raise HomeoError(f"{self.md.modelName}: no variable {name!r}")
        return found

    def _type(self, name):
        v = self.vars.get(name) or self.vars.get(name + "[1]") or self.vars.get(name + "[1,1]")
        return v.type

    def set(self, name, value):
        """Set a variable (scalar or array, row-major) by name."""
        refs, count = self.refs(name)
        values = np.ravel(np.asarray(value, dtype=float))
        kind = self._type(name)
        if kind in ("Integer", "Int32"):
            self.set_values(kind, refs, [int(v) for v in values])
        else:
            self.set_real(refs, values)

    def get(self, name):
        """The value of a variable by name: float for a scalar, else a flat numpy array."""
        refs, count = self.refs(name)
        kind = self._type(name)
        if kind in ("Integer", "Int32"):
            values = self.get_values(kind, refs, count)
        else:
            values = self.get_real(refs, count)
        a = np.array(values, dtype=float)
        scalar = name in self.vars and not getattr(self.vars[name], "dimensions", None)
        return float(a[0]) if scalar else a

    def step(self, x):
        """Set inputs x, doStep(t_k, h), return the outputs (the values at t_k + h)."""
        if self.n_x:
            self.set("x", x)
        self.do_step(self.t0 + self.k * self.h, self.h)
        self.k += 1
        return self.get("y")

    def close(self):
        """Terminate and free the instance (a refused terminate is raised after freeing)."""
        try:
            super().close(strict=True)
        finally:
            self._release()

    def _release(self):
        """Close the instance (a refused terminate ignored) and remove the folder this session made."""
        Instance.close(self)
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
