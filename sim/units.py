"""Units in the co-simulation loop: an FMU (FMI 2.0 or 3.0) stepped through FMPy's low-level calls
with preallocated buffers, or a Python function with the same interface (for tests and examples).

Every unit offers `set_inputs(x, y, r)`, `do_step(t, h)` and `outputs` (an array, valid after
`do_step`; for an observer it may be empty). Ports follow the port convention: inputs `x[1..n]`,
outputs `y[1..m]`, optional input `r` (FMI 3.0: arrays `x`, `y`). An observer unit may also declare
`y[1..m]` as *inputs*: it then receives the motor commands.
"""

import ctypes
import shutil
import tempfile
from pathlib import Path

import numpy as np
from fmpy.fmi3 import fmi3Boolean, fmi3Float64

from homeo.errors import HomeoError
from homeo.fmu.access import FLOAT_TYPES as _FLOAT_TYPES
from homeo.fmu.access import check_integer, check_status, find_matrix, find_port, read_description
from homeo.fmu.archive import safe_extract
from homeo.fmu.instance import Instance
from sim.faults import UnitLog

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_UINT_P = ctypes.POINTER(ctypes.c_uint32)
_INT_TYPES = (
    "Integer",
    "Int8",
    "UInt8",
    "Int16",
    "UInt16",
    "Int32",
    "UInt32",
    "Int64",
    "UInt64",
    "Enumeration",
)


def check_parameters(variables, given, prefix, fmu_name, what="parameter", fmi3=None):
    """The values `given` (name → value) for the parameters `variables` (name → ModelVariable) of
    the FMU `fmu_name`, checked and converted to their FMI types: unknown names, a wrong type, a
    non-integer for an integer, an integer its C type cannot hold (`homeo.fmu.access.check_integer`;
    `fmi3` tells an FMI 3.0 Enumeration, an Int64, from an FMI 2.0 one; None: the narrower range),
    values outside min/max are refused in one line `prefix.<name>: …`."""
    out = {}
    for key, value in given.items():
        full = f"{prefix}.{key}"
        v = variables.get(key)
        if v is None:
            raise HomeoError(
                f"{full}: {fmu_name} has no such {what}; expected one of {', '.join(sorted(variables)) or '(none)'}"
            )
        if v.type == "Boolean":
            if not isinstance(value, (bool, int)) or value not in (0, 1):
                raise HomeoError(f"{full}: expected true or false, got {value!r}")
            out[key] = bool(value)
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise HomeoError(f"{full}: expected a number, got {value!r}")
        if v.type in _INT_TYPES and (not np.isfinite(value) or value != int(value)):
            raise HomeoError(f"{full}: expected an integer, got {value!r}")
        if v.type in _INT_TYPES:
            check_integer(full, int(value), v.type, fmi3)
        lo = float(v.min) if v.min is not None else -np.inf
        hi = float(v.max) if v.max is not None else np.inf
        if not (np.isfinite(value) and lo <= value <= hi):
            raise HomeoError(f"{full}: expected a value in [{lo:g}, {hi:g}] ({fmu_name}), got {value!r}")
        out[key] = int(value) if v.type in _INT_TYPES else float(value)
    return out


class Port:
    """The value references of one port (x, y or r) and a float64 buffer of its values."""

    def __init__(self, refs, size):
        self.refs = np.asarray(refs, dtype=np.uint32)
        self.values = np.zeros(size)
        self.size = size
        self.refs_p = self.refs.ctypes.data_as(_UINT_P)
        self.values_p = self.values.ctypes.data_as(_DOUBLE_P)


def _port(md, name, causality):
    """The Port (buffers for the raw calls) of variable `name`, resolved by
    `homeo.fmu.access.find_port`, or None when the unit has none."""
    found = find_port(md, name, causality)
    return Port(*found) if found else None


class FmuUnit:
    """An FMU co-simulation unit in the loop.

    `name` (the [units.<name>] key), `path`, `parameters` (name → value, checked against the
    modelDescription: unknown names, read-only variables and values outside min/max are refused),
    `role` ('controller' needs x inputs and y outputs; 'observer' needs x inputs), `seed` (set as the
    unit's `seed` parameter when it has one and `parameters` does not give it), `h` (the control
    interval, set as the unit's `dt` parameter when it has one and `parameters` does not give it:
    units that count their own time, like TripodPattern, then keep the master's clock).
    """

    def __init__(self, name, path, parameters=None, role="controller", seed=None, t0=0.0, where=None, h=None):
        self.name, self.path, self.role = name, Path(path), role
        self.where = where or str(path)
        self._dir = Path(tempfile.mkdtemp(prefix=f"homeo_{name}_"))
        self.fmu = self.instance = None
        try:
            self.info = safe_extract(path, self._dir, require_ports=(role == "controller"))
            self.md = read_description(self._dir, self.path)
            self.fmi3 = self.info.fmi_version == "3.0"
            self.x = _port(self.md, "x", "input")
            self.y = _port(self.md, "y", "output")
            self.y_in = _port(self.md, "y", "input")
            self.r = _port(self.md, "r", "input")
            if self.x is None:
                raise HomeoError(f"{self.path}: unit {name!r} has no inputs x[1..n] (port convention)")
            if role == "controller" and self.y is None:
                raise HomeoError(f"{self.path}: unit {name!r} has no outputs y[1..m] (port convention)")
            self.parameters = self._check_parameters(dict(parameters or {}), seed, h)
            self._open(t0)
        except Exception:
            self.close()
            raise
        self.outputs = self.y.values if self.y is not None else np.zeros(0)

    # -- parameters ---------------------------------------------------------------------------

    def tunable_parameters(self):
        """name → ModelVariable of the unit's parameters that may be set before initialisation."""
        return {
            v.name: v
            for v in self.md.modelVariables
            if v.causality == "parameter" and v.variability in ("fixed", "tunable")
        }

    def _check_parameters(self, given, seed, h=None):
        params = self.tunable_parameters()
        prefix = f"{self.where}: units.{self.name}.parameters"
        out = check_parameters(params, given, prefix, self.path.name, "tunable parameter", fmi3=self.fmi3)
        if h is not None and "dt" in params and "dt" not in out and params["dt"].type in _FLOAT_TYPES:
            out["dt"] = float(h)  # a unit that counts its own time gets the control interval
        if seed is not None and "seed" in params and "seed" not in out:
            v = params["seed"]
            hi = int(float(v.max)) if v.max is not None else 2**31 - 1
            out["seed"] = int(seed) % (hi + 1) if v.type in _INT_TYPES else float(int(seed) % (hi + 1))
        return out

    def _set_parameter(self, var, value):
        """Set one scalar parameter (any FMI type) through the instance's status gate."""
        self.instance.set_values(var.type, [var.valueReference], [value])

    # -- life cycle ---------------------------------------------------------------------------

    def _open(self, t0):
        """Instantiate and initialise (`homeo.fmu.instance.Instance`: the parameters set before
        initialization mode), then prepare the raw calls of the loop."""
        self.log = UnitLog()  # the unit's last log messages, quoted when it fails
        self.instance = Instance(
            self._dir, self.md, self.name, log=self.log.record, where=f"{self.path}: unit {self.name!r}"
        )
        self.fmu = self.instance.fmu
        params = self.tunable_parameters()
        self.instance.initialize(t0, [(params[key], value) for key, value in self.parameters.items()])
        c = self.fmu.component
        for p in (self.x, self.y, self.y_in, self.r):
            if p is not None:
                self._port_args(p)
        # The C functions FMPy loaded (ctypes, argument types set by FMPy), called directly on the
        # hot path; every status is checked as FMPy's wrappers do (worse than warning → raise).
        raw = self.fmu._functions
        if self.fmi3:
            self._event, self._terminate, self._early, self._last = (
                fmi3Boolean(),
                fmi3Boolean(),
                fmi3Boolean(),
                fmi3Float64(),
            )
            self._names = ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep")
            self._step_tail = (
                fmi3Boolean(True),
                ctypes.byref(self._event),
                ctypes.byref(self._terminate),
                ctypes.byref(self._early),
                ctypes.byref(self._last),
            )
        else:
            self._names = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep")
            self._step_tail = (1,)  # noSetFMUStatePriorToCurrentPoint = fmi2True
        self._set_f, self._get_f, self._step_f = (raw[n] for n in self._names)
        self._c = c
        self._inputs = self._input_group()

    def _input_group(self):
        """x and r written by one set call (their references and values side by side, in one
        buffer): one FMI crossing per step instead of two. The x and r buffers become views of it."""
        ports = [self.x] + ([self.r] if self.r is not None else [])
        group = Port(np.concatenate([p.refs for p in ports]), sum(p.size for p in ports))
        if self.fmi3:  # FMI 3: nValueReferences counts the variables, nValues their elements
            group.args = (self._c, group.refs_p, len(group.refs), group.values_p, group.size)
        else:
            group.args = (self._c, group.refs_p, group.size, group.values_p)
        offset = 0
        for p in ports:
            p.values = group.values[offset : offset + p.size]
            p.values_p, p.args = p.values.ctypes.data_as(_DOUBLE_P), None
            self._port_args(p)
            offset += p.size
        return group

    def port(self, refs, size):
        """A Port over value references `refs` (`size` values), prepared for `read`."""
        p = Port(refs, size)
        self._port_args(p)
        return p

    def read(self, p):
        """Read the unit's values of Port `p` (from `port`) into `p.values`; one FMI call."""
        status = self._get_f(*self._port_args(p))
        if status > 1:
            self._failed(1, status)
        return p.values

    def _failed(self, which, status):
        """The status gate (`homeo.fmu.access.check_status`) for the raw call `_names[which]`; the
        hot path calls it only for a status worse than warning."""
        check_status(self._names[which], status)

    def _port_args(self, p):
        """The argument tuple of fmi2Set/GetReal or fmi3Set/GetFloat64 for port `p`, built once."""
        if getattr(p, "args", None) is None:
            c = self.fmu.component
            p.args = (
                (c, p.refs_p, len(p.refs), p.values_p, p.size)
                if self.fmi3
                else (c, p.refs_p, p.size, p.values_p)
            )
        return p.args

    def _set(self, p):
        """Write the buffer of port `p` into the unit."""
        status = self._set_f(*self._port_args(p))
        if status > 1:
            self._failed(0, status)

    # -- the loop -----------------------------------------------------------------------------

    @property
    def n_inputs(self):
        return self.x.size

    @property
    def n_outputs(self):
        return self.y.size if self.y is not None else 0

    def set_inputs(self, x, y=None, r=0.0):
        """Write x (and, for an observer with y inputs, the motor commands y) and r into the unit."""
        self.x.values[:] = x
        if self.r is not None:
            self.r.values[0] = r
        status = self._set_f(*self._inputs.args)
        if status > 1:
            self._failed(0, status)
        if self.y_in is not None and y is not None:
            self.y_in.values[:] = y
            self._set(self.y_in)

    def do_step(self, t, h):
        """doStep(t, h), then read the outputs into `self.outputs` (they belong to t + h)."""
        status = self._step_f(self._c, t, h, *self._step_tail)
        if status > 1:
            self._failed(2, status)
        if self.fmi3 and self._terminate.value:  # the unit asks to end the simulation here
            raise HomeoError(
                f"{self.path}: unit {self.name!r} asked to end the simulation at t = {t + h:.17g} "
                "(fmi3DoStep returned terminateSimulation = true)"
            )
        if self.y is not None:
            status = self._get_f(*self.y.args)
            if status > 1:
                self._failed(1, status)

    def set_parameter(self, name, value):
        """Set the tunable parameter `name` during the run: a scalar (e.g. γ) or a matrix or vector
        (e.g. H; FMI 2.0 scalars `H[i,j]`, FMI 3.0 one array), values row-major."""
        var = self.tunable_parameters().get(name)
        if var is not None and not var.shape:
            self._set_parameter(var, value)
            return
        found = self._locals(name)
        if found is None:
            raise HomeoError(
                f"{self.path}: unit {self.name!r} has no tunable parameter {name!r}; "
                f"expected one of {', '.join(sorted(self.tunable_parameters()))}"
            )
        refs, shape, _ = found
        values = np.asarray(value, dtype=float).reshape(-1)
        if values.size != int(np.prod(shape)):
            raise HomeoError(
                f"{self.path}: unit {self.name!r}: parameter {name!r} has shape {shape}, got {np.shape(value)}"
            )
        self.instance.set_real(refs, values)

    def _locals(self, name):
        """`homeo.fmu.access.find_matrix` of `name`, looked up once per unit."""
        cache = self.__dict__.setdefault("_locals_found", {})
        if name not in cache:
            cache[name] = find_matrix(self.md, name)
        return cache[name]

    def read_local(self, name):
        """A learned matrix or vector exposed as locals (e.g. 'C'), as an array, or None."""
        found = self._locals(name)
        if found is None:
            return None
        refs, shape, is_array = found
        values = self.instance.get_real(refs, int(np.prod(shape)))
        return np.asarray(values, dtype=float).reshape(shape)

    def close(self):
        """Terminate and free the instance (a refused terminate ignored), remove the extracted unit."""
        if self.instance is not None:
            self.instance.close()
        self.fmu = self.instance = None
        shutil.rmtree(self._dir, ignore_errors=True)


class ActorCriticFmu(FmuUnit):
    """The ActorCritic2 unit in the master's loop: its input `r` gets the critic's reward computed
    from (x, master's r), its input `y_teacher` the motor commands y_{k−1} the master hands to
    observers; `switch()` sets the tunable parameter phase to 1 (the unit propagates and starts RL).
    """

    def __init__(self, name, path, parameters, role, reward):
        super().__init__(name, path, parameters=parameters, role="controller")
        self.role, self.reward = role, reward
        self.teacher = self.port(*find_port(self.md, "y_teacher", "input"))

    def set_inputs(self, x, y=None, r=0.0):
        super().set_inputs(x, None, self.reward(x, r))
        if y is not None:
            self.teacher.values[:] = y
            self._set(self.teacher)

    def switch(self):
        self._set_parameter(self.tunable_parameters()["phase"], 1)

    @property
    def W_A(self):
        return self.read_local("W_A")

    @property
    def w_V(self):
        return self.read_local("w_V")

    @property
    def visits(self):
        return self.read_local("visits")

    @property
    def advantage(self):
        return self.read_local("advantage")

    @property
    def flipped(self):
        return int(self.read_local_scalar("flipped"))

    @property
    def fit_error(self):
        return self.read_local_scalar("fit_error")

    def read_local_scalar(self, name):
        v = {v.name: v for v in self.md.modelVariables}[name]
        return float(self.instance.get_real([v.valueReference])[0])


class PythonUnit:
    """A Python function in the loop with a unit's interface: `fn(t, x, r) -> y` (m values).

    For tests and examples: an open-loop pattern written in numpy. A numpy rule (controller or
    observer) goes through `NumpyUnit`.
    """

    fmi3 = False

    def __init__(self, fn, n_inputs, n_outputs, name="python", role="controller"):
        self.fn, self.name, self.role = fn, name, role
        self.x = np.zeros(n_inputs)
        self.r = 0.0
        self.outputs = np.zeros(n_outputs)
        self.parameters = {}
        self.path = None
        self.info = None

    @property
    def n_inputs(self):
        return self.x.size

    @property
    def n_outputs(self):
        return self.outputs.size

    def set_inputs(self, x, y=None, r=0.0):
        self.x[:] = x
        self.y_in = None if y is None else np.array(y)
        self.r = r

    def do_step(self, t, h):
        self.outputs[:] = self.fn(t, self.x.copy(), self.r)

    def read_local(self, name):
        return None

    def close(self):
        pass


class NumpyUnit:
    """A numpy rule in the master's loop through the port convention: the reference backend of
    every controller and observer unit (`sim.backends.make_unit(..., backend='numpy')`).

    Every rule has the same step contract, `rule.step(x, y, r) -> y` (y: the motor commands the
    master hands an observer, None for a controller; r: the reward), so this one adapter serves
    all of them. `reward(x, r)`, when given, turns the master's r into the rule's (e.g. |speed|
    for the actor-critic); `role` 'observer' has no outputs.
    """

    fmi3 = False

    def __init__(self, rule, name="numpy", role="controller", reward=None):
        self.rule, self.name, self.role, self.reward = rule, name, role, reward
        self.x = np.zeros(rule.n)
        self.y_in = None
        self.r = 0.0
        self.outputs = np.zeros(rule.m if role == "controller" else 0)
        self.parameters = dict(rule.params)
        self.path = self.info = None

    n_inputs = property(lambda self: self.x.size)
    n_outputs = property(lambda self: self.outputs.size)

    def set_inputs(self, x, y=None, r=0.0):
        """Hold x, the motor commands y (observers) and r for the next `do_step`."""
        self.x[:] = x
        self.y_in = None if y is None else np.array(y, dtype=float)
        self.r = r

    def do_step(self, t, h):
        """One step of the rule; its motor commands become `outputs` (controllers)."""
        r = self.r if self.reward is None else self.reward(self.x, self.r)
        out = self.rule.step(self.x.copy(), self.y_in, r)
        if self.role == "controller":
            self.outputs[:] = out

    def set_parameter(self, name, value):
        """Change a tunable parameter during the run (`rule.set_param`, as the unit's)."""
        self.rule.set_param(name, value)

    def read_local(self, name):
        """A learned matrix or vector (`rule.inspect()`), or None."""
        return self.rule.inspect().get(name)

    def close(self):
        pass
