"""Drive a co-simulation unit through FMPy: the loop of docs/fmu_reference.md in a few calls.

`Session(path)` instantiates and initializes the unit; `step(x)` sets the inputs, calls
doStep(t_k, h) with t_k = t0 + k·h from an integer counter, and returns the outputs, which belong
to t_k + h. Works for FMI 2.0 (scalar variables) and FMI 3.0 (arrays) units.
"""

import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from homeo.errors import HomeoError
from homeo.fmu.access import find_matrix, find_port, fmi2_callbacks, fmi3_logger


def _variables_by_name(md):
    return {v.name: v for v in md.modelVariables}


class Session:
    """One instance of a unit at `path` (a .fmu file or an extracted folder).

    The unit's log messages are collected in `messages` as (status, category, text); `guid`
    overrides the token passed to instantiate (to test refusals).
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
    ):
        self.md = model_description or read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(str(path))
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        token = guid or (self.md.guid if self.version == 2 else self.md.instantiationToken)
        self.fmu = cls(
            guid=token,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.vars = _variables_by_name(self.md)
        self.messages = []
        log = lambda status, category, text: self.messages.append((status, category, text))  # noqa: E731
        try:
            if self.version == 2:
                self._callbacks = fmi2_callbacks(log)
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
            else:
                self.fmu.instantiate(logMessage=fmi3_logger(log), loggingOn=logging_on)
        except Exception:
            reason = self.messages[-1][2] if self.messages else "no reason logged"
            raise HomeoError(f"{self.md.modelName}: instantiate refused: {reason}") from None
        self.h, self.t0, self.k = h, t0, 0
        # the ports x, y of the port convention, when the unit has them
        self.x_refs, self.n_x = self.refs("x") if self.has("x") else ([], 0)
        self.y_refs, self.n_y = self.refs("y") if self.has("y") else ([], 0)
        if self.version == 2:
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=t0)
        for name, value in (params or {}).items():
            self.set(name, value)
        self.fmu.exitInitializationMode()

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
        integer = self._type(name) in ("Integer", "Int32")
        if self.version == 2:
            if integer:
                self.fmu.setInteger(refs, [int(v) for v in values])
            else:
                self.fmu.setReal(refs, list(values))
        elif integer:
            self.fmu.setInt32(refs, [int(v) for v in values])
        else:
            self.fmu.setFloat64(refs, list(values))

    def get(self, name):
        """The value of a variable by name: float for a scalar, else a flat numpy array."""
        refs, count = self.refs(name)
        integer = self._type(name) in ("Integer", "Int32")
        if self.version == 2:
            values = self.fmu.getInteger(refs) if integer else self.fmu.getReal(refs)
        elif integer:
            values = self.fmu.getInt32(refs, nValues=count)
        else:
            values = self.fmu.getFloat64(refs, nValues=count)
        a = np.array(values, dtype=float)
        scalar = name in self.vars and not getattr(self.vars[name], "dimensions", None)
        return float(a[0]) if scalar else a

    def step(self, x):
        """Set inputs x, doStep(t_k, h), return the outputs (the values at t_k + h)."""
        if self.n_x:
            self.set("x", x)
        self.fmu.doStep(currentCommunicationPoint=self.t0 + self.k * self.h, communicationStepSize=self.h)
        self.k += 1
        return self.get("y")

    def close(self):
        """Terminate and free the instance."""
        self.fmu.terminate()
        self.fmu.freeInstance()
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
