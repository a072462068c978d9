"""Foreign units run out of process: an FMU homeo did not build steps in a child process.

An FMU is native code: a segfault, an abort, an `exit()` or a `doStep` that never returns would take
the whole run with it. `IsolatedUnit` offers the master the interface of `sim.units.FmuUnit`
(set_inputs, do_step, outputs, read_local, set_parameter, the checkpoint's saved state) and runs the
FMU itself in a spawned child process (an `FmuUnit` there), one round trip per control step;
`IsolatedWorld` does the same for a plant FMU as the world (`sim.world.PlantWorld`). When the child dies or a call takes longer than `timeout` seconds, the child is killed
and `UnitCrashed` names the unit, the call and, through the master, the step: the run ends in one
line, its rows kept. SIGINT or SIGTERM while the unit hangs end the wait too.

`isolation` ('auto', 'process' or 'none') decides: 'auto' isolates an FMU whose sha256 is not one of
the units built in fmus/dist (homeo's own run in process, where the benchmarks are measured).
"""

import hashlib
import multiprocessing
import pickle
import signal
import struct
import sys
import time
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from homeo.fmu.access import find_port
from homeo.fmu.archive import inspect_fmu
from sim.world import Plant, columns

ISOLATIONS = ("auto", "process", "none")
TIMEOUT = 10.0  # seconds a unit's call may take before the unit is taken as hung
START_TIMEOUT = 60.0  # seconds to start the child, load and initialise the unit


def own_units():
    """The sha256 of every unit homeo built (fmus/dist/fmi2 and fmi3)."""
    from homeo.fmu.build import DIST

    return {hashlib.sha256(p.read_bytes()).hexdigest() for p in Path(DIST).glob("fmi*/*.fmu")}


def isolated(path, isolation):
    """Whether the FMU at `path` runs in a child process under `isolation`."""
    if isolation not in ISOLATIONS:
        raise HomeoError(f"isolation {isolation!r}: expected one of {', '.join(ISOLATIONS)}")
    if isolation != "auto":
        return isolation == "process"
    return hashlib.sha256(Path(path).read_bytes()).hexdigest() not in own_units()


class UnitCrashed(HomeoError):
    """A unit's child process died or hung in `call`; the master adds the step (`at`)."""

    def __init__(self, path, unit, call, why, where=""):
        self.path, self.unit, self.call, self.why = path, unit, call, why
        super().__init__(f"{path}: unit {unit!r} {why} in {call}{where}; the rows before it are kept")

    def at(self, step, t):
        """The same fault with the control step and time it happened at."""
        e = UnitCrashed(self.path, self.unit, self.call, self.why, f" at step {step} (t = {t:.6g} s)")
        e.exit_status = getattr(self, "exit_status", 2)
        return e


def _why(code):
    """What an exit code of the child says: 'crashed (SIGSEGV)', 'exited with status 0', …"""
    if code is None:
        return "stopped answering"
    if code < 0:
        try:
            return f"crashed ({signal.Signals(-code).name})"
        except ValueError:
            return f"crashed (signal {-code})"
    return f"exited with status {code}"


class _Port:
    """What the master's learned-locals check keeps of a port: its references and a buffer."""

    def __init__(self, refs, size):
        self.refs, self.values = [int(r) for r in refs], np.zeros(size)


class _Instance:
    """The checkpoint's view of an isolated unit's FMU state: bytes out, bytes in."""

    def __init__(self, unit):
        self._unit = unit

    def saved_state(self):
        return self._unit._call("saved_state")

    def restore_saved_state(self, data):
        self._unit._call("restore_saved_state", data)


class _Child:
    """An FMU in a child process: `_call(op, …)` sends one call and waits for its answer, at most
    `timeout` seconds, watching the child; `close` ends it. `name`, `path` and `fmi3` name it in
    messages."""

    isolated = True
    fmi3 = False

    def _start(self, what, timeout):
        """Start the child process and open the FMU there (`what`: the 'open' call's arguments)."""
        self.timeout, self.log = float(timeout), None
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child,), daemon=True, name=f"homeo {self.name}")
        self._proc.start()
        child.close()
        try:
            return self._call("open", what, timeout=START_TIMEOUT)
        except BaseException:
            self.close()
            raise

    def _call(self, op, *args, timeout=None):
        """Send `op` with `args` to the child and return its answer; raise what the call raised
        there, or `UnitCrashed` when the child died or did not answer within the timeout."""
        timeout = self.timeout if timeout is None else timeout
        try:
            self._conn.send_bytes(_encode(op, args))
        except (BrokenPipeError, OSError):
            raise self._crashed(op) from None
        deadline = time.monotonic() + timeout
        while not self._conn.poll(0.05):
            if not self._proc.is_alive():
                raise self._crashed(op)
            if time.monotonic() > deadline:
                self._kill()
                raise UnitCrashed(
                    self.path,
                    self.name,
                    self._fmi(op),
                    f"did not answer within {timeout:g} s (the `timeout` key)",
                )
            signum = _interrupted()
            if signum:
                self._kill()
                e = UnitCrashed(
                    self.path,
                    self.name,
                    self._fmi(op),
                    f"was stopped by {signal.Signals(signum).name} while it ran",
                )
                e.exit_status = 128 + signum
                raise e
        try:
            kind, value = _decode_answer(self._conn.recv_bytes())
        except (EOFError, OSError):
            raise self._crashed(op) from None
        if kind == "ok":
            return value
        if kind == "fmi":  # an error status: as FmuUnit raises it, with the unit's log messages
            function, status, self.log = value
            raise FMICallException(function=function, status=status)
        raise HomeoError(value)

    def _crashed(self, op):
        self._proc.join(1.0)
        code = self._proc.exitcode
        self._kill()
        return UnitCrashed(self.path, self.name, self._fmi(op), _why(code))

    def _fmi(self, op):
        """The FMI calls behind the child's call `op`, as the message names them."""
        v = "fmi3" if self.fmi3 else "fmi2"
        get = f"{v}GetFloat64" if self.fmi3 else f"{v}GetReal"
        return {
            "open": f"{v}Instantiate or its initialisation",
            "step": f"{v}DoStep (or the setting and getting of its ports)",
            "read": f"{get} (its learned locals)",
            "read_local": f"{get} (its learned locals)",
            "set_parameter": f"{v}Set{'Float64' if self.fmi3 else 'Real'} (a parameter)",
            "saved_state": f"{v}GetFMUState or {v}SerializeFMUState",
            "restore_saved_state": f"{v}DeserializeFMUState or {v}SetFMUState",
            "observe": f"{get} (its sensor outputs)",
            "act": f"{v}DoStep (or the setting of its motor inputs)",
        }.get(op, op)

    def _kill(self):
        if self._proc.is_alive():
            self._proc.kill()
        self._proc.join(5.0)

    def close(self):
        """Terminate the unit in the child (briefly), then end the child."""
        proc = getattr(self, "_proc", None)
        if proc is None:
            return
        if proc.is_alive():
            try:
                self._conn.send_bytes(_encode("close", ()))
                if self._conn.poll(2.0):
                    self._conn.recv_bytes()
            except (OSError, EOFError):
                pass
        self._kill()
        self._conn.close()
        self._proc = None


class IsolatedUnit(_Child):
    """An FMU unit in a child process, with `sim.units.FmuUnit`'s interface (its arguments too),
    every call answered within `timeout` seconds or the unit is taken as hung."""

    def __init__(
        self, name, path, parameters=None, role="controller", seed=None, where=None, h=None, timeout=TIMEOUT
    ):
        self.name, self.path, self.role = name, Path(path), role
        self.info = inspect_fmu(path, require_ports=(role == "controller"))
        self.fmi3 = self.info.fmi_version == "3.0"
        self.fmu = None
        self.instance = _Instance(self)
        what = dict(name=name, path=str(path), parameters=parameters, role=role, seed=seed, where=where, h=h)
        answer = self._start(("unit", what), timeout)
        self.md = answer["md"]
        self.parameters = answer["parameters"]
        self.n_inputs, self.n_outputs = answer["n_inputs"], answer["n_outputs"]
        self.outputs = np.zeros(self.n_outputs)
        self.y_in = find_port(self.md, "y", "input")
        self.fmu = True  # checkpointable: its state is serialized in the child
        self._x = np.zeros(self.n_inputs)
        self._y, self._r = None, 0.0

    # -- the master's interface -------------------------------------------------------------------

    def set_inputs(self, x, y=None, r=0.0):
        """Keep x, y and r for the next `do_step` (one round trip per step)."""
        self._x[:] = x
        self._y = None if y is None or self.y_in is None else np.array(y, dtype=float)
        self._r = float(r)

    def do_step(self, t, h):
        """Set the inputs, doStep(t, h) and read the outputs, in the child."""
        out = self._call("step", self._x, self._y, self._r, float(t), float(h))
        if out is not None:
            self.outputs[:] = out

    def port(self, refs, size):
        return _Port(refs, size)

    def read(self, p):
        p.values[:] = self._call("read", p.refs, p.values.size)
        return p.values

    def read_local(self, name):
        return self._call("read_local", name)

    def set_parameter(self, name, value):
        self._call("set_parameter", name, np.asarray(value, dtype=float) if np.ndim(value) else value)

    def tunable_parameters(self):
        return {
            v.name: v
            for v in self.md.modelVariables
            if v.causality == "parameter" and v.variability in ("fixed", "tunable")
        }


class IsolatedWorld(_Child, Plant):
    """A plant FMU world (`sim.world.PlantWorld`) in a child process, with its interface: one round
    trip to observe, one to act, every call answered within `timeout` seconds."""

    def __init__(self, path, parameters=None, t0=0.0, where="environment.toml", timeout=TIMEOUT):
        self.name, self.path, self.where = "world", Path(path), where
        self.info = inspect_fmu(path, require_ports=False)
        self.fmi3 = self.info.fmi_version == "3.0"
        answer = self._start(
            ("world", dict(path=str(path), parameters=parameters, t0=t0, where=where)), timeout
        )
        self.sensor_names, self.motor_names = answer["sensor_names"], answer["motor_names"]
        self.reward_name, self.parameters = answer["reward_name"], answer["parameters"]
        self.n_sensors, self.n_motors = len(self.sensor_names), len(self.motor_names)
        self.columns = columns(self.n_sensors, self.n_motors)

    def observe(self, q):
        """The plant's sensors into q; returns its reward (one round trip: n sensors and r)."""
        values = self._call("observe")
        q[:] = values[:-1]
        return float(values[-1])

    def act(self, y, t, h):
        self._call("act", np.array(y, dtype=float), float(t), float(h))

    def save(self, folder):
        """The plant's serialized FMU state (from the child) into `folder`/world.state."""
        (Path(folder) / "world.state").write_bytes(self._call("saved_state"))
        return "world.state"

    def restore(self, folder, name, motors, mode="replay", on_replay=None):
        self._call("restore_saved_state", (Path(folder) / name).read_bytes())


_stop = []  # the active sim.checkpoint.StopSignals, set through `interrupted_by`


def _interrupted():
    """The signal number that asked the run to stop (0: none)."""
    return (_stop[0].signum or 0) if _stop else 0


def interrupted_by(stop):
    """Let a wait for an isolated unit end when `stop` (a StopSignals, or None) has caught a signal."""
    _stop[:] = [stop] if stop is not None else []


def _serve(conn):
    """The child: open the FmuUnit, then answer calls until 'close' or the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    from sim.units import FmuUnit

    unit = None
    while True:
        try:
            op, args = _decode(conn.recv_bytes())
        except (EOFError, OSError):
            break
        try:
            if op == "open" and args[0][0] == "unit":
                unit = FmuUnit(**args[0][1])
                answer = {
                    "md": unit.md,
                    "parameters": unit.parameters,
                    "n_inputs": unit.n_inputs,
                    "n_outputs": unit.n_outputs,
                }
            elif op == "open":  # a plant world
                from sim.world import PlantWorld

                unit = PlantWorld(**args[0][1])
                answer = {
                    "sensor_names": unit.sensor_names,
                    "motor_names": unit.motor_names,
                    "reward_name": unit.reward_name,
                    "parameters": unit.parameters,
                }
            elif op == "observe":
                q = np.zeros(unit.n_sensors + 1)
                q[-1] = unit.observe(q[:-1])
                answer = q
            elif op == "act":
                answer = unit.act(*args)
            elif op == "step":
                x, y, r, t, h = args
                unit.set_inputs(x, y, r)
                unit.do_step(t, h)
                answer = unit.outputs if unit.y is not None else None
            elif op == "read":
                answer = np.array(unit.read(unit.port(*args)))
            elif op == "read_local":
                answer = unit.read_local(args[0])
            elif op == "set_parameter":
                answer = unit.set_parameter(*args)
            elif op == "saved_state":
                answer = unit.instance.saved_state()
            elif op == "restore_saved_state":
                answer = unit.instance.restore_saved_state(args[0])
            elif op == "close":
                unit.close()
                conn.send_bytes(_answer("ok", None))
                break
            else:
                raise HomeoError(f"isolated unit: unknown call {op!r}")
            conn.send_bytes(_answer("ok", answer))
        except FMICallException as e:
            log = getattr(unit, "log", None)
            conn.send_bytes(_answer("fmi", (getattr(e, "function", "?"), getattr(e, "status", 3), log)))
        except Exception as e:  # a HomeoError (a refused parameter, a fault) or anything else
            conn.send_bytes(_answer("error", str(e) or type(e).__name__))
    sys.exit(0)


# -- messages: the hot calls as raw float64 bytes, everything else pickled ---------------------------

_HEAD = struct.Struct("<3dI")  # t, h, r and the number of x values (the y values follow them)


def _encode(op, args):
    """A call as bytes: 'S' (step: t, h, r, x, y) and 'A' (act: t, h, y) as raw float64 values,
    'O' (observe) alone, anything else 'P' + its pickle."""
    if op == "step":
        x, y, r, t, h = args
        return b"S" + _HEAD.pack(t, h, r, x.size) + x.tobytes() + (y.tobytes() if y is not None else b"")
    if op == "act":
        y, t, h = args
        return b"A" + _HEAD.pack(t, h, 0.0, 0) + y.tobytes()
    if op == "observe":
        return b"O"
    return b"P" + pickle.dumps((op, args))


def _decode(data):
    """The (op, args) of `_encode`'s bytes (in the child)."""
    tag, body = data[:1], data[1:]
    if tag == b"P":
        return pickle.loads(body)
    if tag == b"O":
        return "observe", ()
    t, h, r, nx = _HEAD.unpack_from(body)
    values = np.frombuffer(body, dtype=float, offset=_HEAD.size)
    if tag == b"A":
        return "act", (values, t, h)
    return "step", (values[:nx], values[nx:] if values.size > nx else None, r, t, h)


def _answer(kind, value):
    """An answer as bytes: 'F' + raw float64 values for an array answered 'ok', 'N' for None, else
    'P' + the pickle of (kind, value)."""
    if kind == "ok" and isinstance(value, np.ndarray) and value.dtype == float and value.ndim == 1:
        return b"F" + value.tobytes()
    if kind == "ok" and value is None:
        return b"N"
    return b"P" + pickle.dumps((kind, value))


def _decode_answer(data):
    """(kind, value) of `_answer`'s bytes (in the parent)."""
    tag = data[:1]
    if tag == b"F":
        return "ok", np.frombuffer(data, dtype=float, offset=1)
    if tag == b"N":
        return "ok", None
    return pickle.loads(data[1:])
