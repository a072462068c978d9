"""One instance of a co-simulation FMU (FMI 2.0 or 3.0): the life cycle every importer in homeo
and sim goes through — `homeo.fmu.session.Session`, the checker, the master's units, a plant world.

    inst = Instance(folder, md, "unit", log=...)   load the binary, instantiate (access.py's callbacks)
    inst.initialize(t0, [(variable, value), …])    FMI 2.0 setupExperiment, start values, enter and
                                                   exit initialization mode
    inst.set_real(refs, values); inst.do_step(t, h); inst.get_real(refs, n)
    inst.close()                                   terminate (when initialised), free: also after
                                                   a failure half-way, and only once

Every FMI call goes through one gate, `homeo.fmu.access.check_status` (`call_log(function,
status)` sees each one; a status worse than warning raises FMPy's `FMICallException` naming the
function). The calls are the C functions FMPy loaded (`fmu._functions`), with FMPy's argument
types; `fmu` (FMPy's FMU2Slave / FMU3Slave) stays reachable for what is not wrapped here, and
`sim.units.FmuUnit` keeps its own raw pointers for the master's hot loop.
"""

import ctypes

from homeo.errors import HomeoError
from homeo.fmu.access import check_status, fmi2_callbacks, fmi3_logger

# type of a modelVariable → (the FMI function's type name, its C type), per FMI version
_FMI2_TYPES = {
    "Real": ("Real", ctypes.c_double),
    "Integer": ("Integer", ctypes.c_int),
    "Enumeration": ("Integer", ctypes.c_int),
    "Boolean": ("Boolean", ctypes.c_int),
}
_INTEGERS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
_FMI3_TYPES = {
    "Float64": ("Float64", ctypes.c_double),
    "Float32": ("Float32", ctypes.c_float),
    "Boolean": ("Boolean", ctypes.c_bool),
    "Enumeration": ("Int64", ctypes.c_int64),
    **{name: (name, getattr(ctypes, f"c_{name.lower()}")) for name in _INTEGERS},
}
_TERMINATED = 3  # fmi2Terminated, the fmi2StatusKind of fmi2GetBooleanStatus


class Instance:
    """An instantiated FMU extracted in `folder` with modelDescription `md` (FMPy's).

    `name` is the instance name; `log(status, category, text)` receives the unit's log messages;
    `call_log(function, status)` every FMI call; `token` overrides the GUID/instantiationToken (to
    test refusals). A refused instantiation is a `HomeoError`: '<where>: instantiate refused:
    <the unit's last message>' (`where` defaults to the model name)."""

    def __init__(
        self, folder, md, name="unit", log=None, call_log=None, logging_on=False, token=None, where=None
    ):
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.md, self.name, self.call_log = md, name, call_log
        self.version = int(md.fmiVersion[0])
        self.fmi = f"fmi{self.version}"
        self.types = _FMI2_TYPES if self.version == 2 else _FMI3_TYPES
        self.component, self.initialized = None, False
        self.last_message, self.refusal = "", ""
        self._log = log
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        try:
            self.fmu = cls(
                guid=token or (md.guid if self.version == 2 else md.instantiationToken),
                unzipDirectory=str(folder),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=name,
            )
        except AttributeError as e:  # ctypes: "<library>: undefined symbol: fmi2DoStep"
            missing = str(e).rpartition("undefined symbol: ")[2] or str(e)
            raise HomeoError(
                f"{where or md.modelName}: its binary does not export {missing}, an FMI {md.fmiVersion} "
                "function every co-simulation unit must have; refused"
            ) from None
        except OSError as e:  # the library cannot be loaded (wrong architecture, missing dependency)
            raise HomeoError(f"{where or md.modelName}: its binary cannot be loaded ({e}); refused") from None
        self._functions = self.fmu._functions
        self._instantiate(logging_on, where or md.modelName)

    def _record(self, status, category, text):
        self.last_message = text
        if self._log is not None:
            self._log(status, category, text)

    def _instantiate(self, logging_on, where):
        """fmi2Instantiate / fmi3InstantiateCoSimulation (FMPy's, which forms the resource path);
        the callbacks stay referenced by FMPy's object while the instance lives."""
        function = "fmi2Instantiate" if self.version == 2 else "fmi3InstantiateCoSimulation"
        try:
            if self.version == 2:
                self.fmu.instantiate(callbacks=fmi2_callbacks(self._record), loggingOn=logging_on)
            else:
                self.fmu.instantiate(logMessage=fmi3_logger(self._record), loggingOn=logging_on)
        except Exception as e:  # FMPy's "Failed to instantiate …": the instance pointer is NULL
            self.refusal = str(e)
            if self.call_log is not None:
                self.call_log(function, 3)
            self.fmu.freeLibrary()
            raise HomeoError(
                f"{where}: instantiate refused: {self.last_message or 'no reason logged'}"
            ) from None
        self.component = self.fmu.component
        self.gate(function, 0)

    def _call(self, function, *args):
        """Call the FMI function `function` (its C name) with `args` after the instance pointer;
        its status through `gate`."""
        status = self._functions[function](self.component, *args)
        self.gate(function, status)
        return status

    def gate(self, function, status):
        """The status gate of every call (`homeo.fmu.access.check_status`)."""
        check_status(function, status, self.call_log)

    # -- initialisation ------------------------------------------------------------------------

    def setup(self, t0):
        """FMI 2.0: setupExperiment(startTime = t0) (no tolerance, no stop time); FMI 3.0 takes t0
        at `enter_initialization`."""
        self.t0 = float(t0)
        if self.version == 2:
            self._call("fmi2SetupExperiment", 0, 0.0, self.t0, 0, 0.0)

    def enter_initialization(self):
        """Enter initialization mode (FMI 3.0: with the start time given to `setup`)."""
        if self.version == 2:
            self._call("fmi2EnterInitializationMode")
        else:
            self._call("fmi3EnterInitializationMode", False, 0.0, self.t0, False, 0.0)
        self.initialized = True

    def exit_initialization(self):
        self._call(f"{self.fmi}ExitInitializationMode")

    def initialize(self, t0=0.0, values=()):
        """`setup(t0)`, the start values (pairs of a modelVariable and its value) set, then enter and
        exit initialization mode."""
        self.setup(t0)
        for variable, value in values:
            self.set_values(variable.type, [variable.valueReference], [value])
        self.enter_initialization()
        self.exit_initialization()

    # -- values by value reference -------------------------------------------------------------

    def set_values(self, type_name, refs, values):
        """Set the variables `refs` of modelVariable type `type_name` ('Real', 'Float64', 'Int32',
        'Boolean', …) to `values` (FMI 3.0: all elements of the arrays, in order)."""
        kind, ctype = self.types[type_name]
        args = [(ctypes.c_uint32 * len(refs))(*refs), len(refs), (ctype * len(values))(*values)]
        if self.version == 3:
            args.append(len(values))
        self._call(f"{self.fmi}Set{kind}", *args)

    def get_values(self, type_name, refs, n=None):
        """The values of the variables `refs` of type `type_name`, as a list (`n` values; FMI 2.0:
        one per reference)."""
        kind, ctype = self.types[type_name]
        n = len(refs) if n is None or self.version == 2 else n
        values = (ctype * n)()
        args = [(ctypes.c_uint32 * len(refs))(*refs), len(refs), values]
        if self.version == 3:
            args.append(n)
        self._call(f"{self.fmi}Get{kind}", *args)
        return list(values)

    def set_real(self, refs, values):
        """Set Real (FMI 2.0) / Float64 (FMI 3.0) variables."""
        self.set_values("Real" if self.version == 2 else "Float64", refs, list(values))

    def get_real(self, refs, n=None):
        """Real (FMI 2.0) / Float64 (FMI 3.0) values of `refs` (`n` elements), as a list."""
        return self.get_values("Real" if self.version == 2 else "Float64", refs, n)

    # -- stepping ------------------------------------------------------------------------------

    def do_step(self, t, h):
        """doStep(t, h); returns FMI 3.0's terminateSimulation (False for FMI 2.0)."""
        if self.version == 2:
            self._call("fmi2DoStep", t, h, 1)
            return False
        event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        ref = ctypes.byref
        self._call("fmi3DoStep", t, h, True, ref(event), ref(terminate), ref(early), ref(last))
        return terminate.value

    def asks_to_stop(self):
        """FMI 2.0: fmi2GetBooleanStatus(fmi2Terminated), the unit asking to end the simulation."""
        value = ctypes.c_int()
        self._call("fmi2GetBooleanStatus", _TERMINATED, ctypes.byref(value))
        return bool(value.value)

    # -- FMU state -----------------------------------------------------------------------------

    def _state_name(self, fmi2, fmi3):
        return fmi2 if self.version == 2 else fmi3

    def get_state(self):
        """A new FMU state of the instance (free it with `free_state`)."""
        state = ctypes.c_void_p()
        self._call(self._state_name("fmi2GetFMUstate", "fmi3GetFMUState"), ctypes.byref(state))
        return state

    def set_state(self, state):
        self._call(self._state_name("fmi2SetFMUstate", "fmi3SetFMUState"), state)

    def free_state(self, state):
        self._call(self._state_name("fmi2FreeFMUstate", "fmi3FreeFMUState"), ctypes.byref(state))

    def serialize_state(self, state):
        """The bytes of `state`."""
        size = ctypes.c_size_t()
        self._call(
            self._state_name("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
            state,
            ctypes.byref(size),
        )
        buffer = ctypes.create_string_buffer(size.value)
        self._call(
            self._state_name("fmi2SerializeFMUstate", "fmi3SerializeFMUState"),
            state,
            self._bytes(buffer),
            size,
        )
        return buffer.raw

    def deserialize_state(self, data):
        """A new FMU state from the bytes `data`."""
        state = ctypes.c_void_p()
        buffer = ctypes.create_string_buffer(data, size=len(data))
        function = self._state_name("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState")
        self._call(function, self._bytes(buffer), len(data), ctypes.byref(state))
        return state

    def saved_state(self):
        """The unit's whole FMU state now as bytes (get, serialize, free: every call gated)."""
        state = self.get_state()
        try:
            return self.serialize_state(state)
        finally:
            self.free_state(state)

    def restore_saved_state(self, data):
        """Set the FMU state to `data`, bytes of `saved_state` (deserialize, set, free)."""
        state = self.deserialize_state(data)
        try:
            self.set_state(state)
        finally:
            self.free_state(state)

    def _bytes(self, buffer):
        """A byte buffer as the argument type of the version's (de)serialize call."""
        return buffer if self.version == 2 else ctypes.cast(buffer, ctypes.POINTER(ctypes.c_uint8))

    # -- the end -------------------------------------------------------------------------------

    def close(self, strict=False):
        """Terminate (when initialised) and free the instance and its binary; once, and also after a
        failure half-way. A refused terminate is raised only when `strict`, after freeing."""
        if self.component is None:
            return
        refused = None
        try:
            if self.initialized:
                self._call(f"{self.fmi}Terminate")
        except Exception as e:
            refused = e
        finally:
            component, self.component = self.component, None
            self._functions[f"{self.fmi}FreeInstance"](component)  # returns nothing: no status
            self.fmu.freeLibrary()
            if self.call_log is not None:
                self.call_log(f"{self.fmi}FreeInstance", 0)
        if strict and refused is not None:
            raise refused
