"""The worlds the units act in: the PyBullet hexapod, or a plant FMU.

The master (sim.master) steps any world through one small interface:

    n_sensors, n_motors    the sizes of x and y
    columns                the recorded row: t, x1..xn, [q1..qn,] y1..ym, r, then `tail_columns`
    bounded                whether the sensors are clipped to [−1, 1] (the hexapod's normalised angles)
    start(h)               check the control interval h against the world's own time step
    wiring(kind, unit, where)  the (S, M) matrices of a unit's ports (None, None: the identity)
    observe(q) -> r        the noise-free sensors into q, the reward of the interval just ended;
                           `tail` then holds the values of `tail_columns` (the hexapod's trunk pose)
    act(y, t, h)           send the motor commands y and advance from t to t + h
    get_state() / set_state(d)   the world's memory outside its physics (JSON values)
    forget()               read that memory anew from the world as it is (a restarted master)
    save(folder) -> name / restore(folder, name, motors, mode, on_replay)   its physics, for a checkpoint
    close()

The port convention of a plant FMU: its Float64 outputs, in modelDescription order, are the sensors
x[1..n]; its Float64 inputs, in order, the motors y[1..m]; a scalar Float64 output named `r`, if there
is one, is the reward and not a sensor. `environment.toml` chooses a plant with `[world] fmu = "…"`.
"""

import ctypes
import shutil
import tempfile
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from homeo.fmu.access import read_description
from homeo.fmu.archive import safe_extract
from homeo.fmu.instance import Instance
from sim.faults import UnitLog
from sim.hexapod import N_JOINTS, N_LEGS, check_interval, forward_reward
from sim.units import check_parameters
from sim.wiring import wiring_matrices

REWARDS = ("forward_x", "heading")
POSE = ("px", "py", "pz", "roll", "pitch", "yaw")
_FLOATS = ("Real", "Float64")
REWARD = "r"


def columns(n_sensors, n_motors, q=False, tail=()):
    """The recorded columns: t, x1..xn, (q1..qn,) y1..ym, r, then `tail`."""
    return (
        ("t",)
        + tuple(f"x{i}" for i in range(1, n_sensors + 1))
        + (tuple(f"q{i}" for i in range(1, n_sensors + 1)) if q else ())
        + tuple(f"y{i}" for i in range(1, n_motors + 1))
        + ("r",)
        + tuple(tail)
    )


HEXAPOD_COLUMNS = columns(N_JOINTS, N_JOINTS, q=True, tail=POSE + ("up",))
# With the feet's contact signals: x13..x18 (and q13..q18) after the 12 joint angles.
CONTACT_COLUMNS = columns(N_JOINTS + N_LEGS, N_JOINTS, q=True, tail=POSE + ("up",))


class HexapodWorld:
    """The PyBullet hexapod (sim.hexapod.Hexapod) as a world.

    Sensors are the joint angles over their limits (q, recorded noise-free beside x); the reward is
    the forward displacement / h along world x or the trunk's heading (`reward`, `forward_reward`);
    the row's tail is the trunk pose (x, y, z, roll, pitch, yaw) at t_k and its up-axis z component.
    With `contact`, six more sensors follow the twelve angles: x[13..18] = 1 while foot (tibia) l
    of legs 0–5 touches the floor, else 0 (`Hexapod.foot_contacts`); a unit wired to this world
    then has 18 inputs and 12 outputs.
    """

    kind = "hexapod"
    n_sensors = n_motors = N_JOINTS
    columns = HEXAPOD_COLUMNS
    tail_columns = POSE + ("up",)
    bounded = True
    noise_inside = False  # the master adds the sensor noise
    contact = False

    def __init__(self, hexapod, reward="forward_x", contact=False):
        if reward not in REWARDS:
            raise HomeoError(f"reward {reward!r}: expected one of {', '.join(REWARDS)}")
        self.hexapod, self.reward = hexapod, reward
        self.contact = bool(contact)
        if self.contact:  # instance attributes over the class's 12-sensor ones
            self.n_sensors = N_JOINTS + N_LEGS
            self.columns = CONTACT_COLUMNS
        self.limits = np.array([hexapod.robot.lift_limit, hexapod.robot.swing_limit] * (N_JOINTS // 2))
        self.substeps = 1
        self.h = None
        self.tail = ()
        self.forget()

    def forget(self):
        """Read the reward's memory anew from the trunk as it is now (x and pose)."""
        self._prev_x = self.hexapod.trunk_position()[0]
        self._prev_pose = self.hexapod.state()[1]

    def start(self, h):
        """Check that h is a whole multiple of physics.dt; remember the physics steps per interval."""
        self.substeps = check_interval("HexapodWorld", h, self.hexapod.physics.dt)
        self.h = float(h)

    def wiring(self, kind, unit, where):
        """(S, M) of `sim.wiring` for `unit`'s ports ('direct': None, None, the identity); with
        contact sensors only 'direct', a unit of 18 inputs and 12 (or no) outputs."""
        if self.contact:
            if kind != "direct" or unit.n_inputs != self.n_sensors or unit.n_outputs not in (0, N_JOINTS):
                raise HomeoError(
                    f"{where}: the hexapod with contact sensors takes wiring 'direct' and a unit with "
                    f"{self.n_sensors} inputs x and {N_JOINTS} outputs y, got wiring {kind!r}, "
                    f"{unit.n_inputs} inputs, {unit.n_outputs} outputs"
                )
            return None, None
        S, M = wiring_matrices(kind, unit.n_inputs, unit.n_outputs, where=where)
        return (None, None) if kind == "direct" else (S, M)

    def observe(self, q):
        """θ/limit into q (not clipped: the master clips x = q + noise and q together), the trunk's
        pose and up axis into `tail`; returns the reward of the interval that ended now."""
        angles, pose, up = self.hexapod.state()
        if self.contact:
            np.divide(angles, self.limits, out=q[:N_JOINTS])
            q[N_JOINTS:] = self.hexapod.foot_contacts()
        else:
            np.divide(angles, self.limits, out=q)
        self.tail = (*pose, up)
        return self.reward_at(pose)

    def reward_at(self, pose):
        """r for the interval that ended in `pose` (forward_reward); remembers the pose."""
        if self.reward == "forward_x":
            r = (pose[0] - self._prev_x) / self.h
        else:
            r = forward_reward(self._prev_pose, pose, self.h, self.reward)
            self._prev_pose = pose
        self._prev_x = pose[0]
        return r

    def act(self, y, t, h):
        """Servo set-points from y, then `substeps` physics steps."""
        hx = self.hexapod
        hx.set_motors(y)
        for _ in range(self.substeps):
            hx.step()

    def get_state(self):
        """The reward's memory: the trunk x and pose at the last observation."""
        return {"prev_x": float(self._prev_x), "prev_pose": [float(v) for v in self._prev_pose]}

    def set_state(self, d):
        self._prev_x = float(d["prev_x"])
        self._prev_pose = tuple(d["prev_pose"])

    def save(self, folder):
        """The PyBullet world into `folder`/physics.bullet (saveBullet); returns the file's name."""
        self.hexapod.client.saveBullet(str(Path(folder) / "physics.bullet"))
        return "physics.bullet"

    def restore(self, folder, name, motors, mode="replay", on_replay=None):
        """Bring a freshly settled hexapod to the checkpointed step.

        'replay': drive it with the recorded commands `motors` (K × 12), exactly as the live run did
        (Bullet is deterministic for identical commands); `on_replay(i)` after step i. 'snapshot':
        restoreState from `folder/name` (instant, but not bit-identical: see sim.checkpoint)."""
        if mode == "replay":
            for i, y in enumerate(motors):
                self.act(y, None, self.h)
                if on_replay is not None:
                    on_replay(i)
        elif mode == "snapshot":
            self.hexapod.client.restoreState(fileName=str(Path(folder) / name))
        else:
            raise HomeoError(f"resume physics {mode!r}: expected 'replay' or 'snapshot'")

    def close(self):
        self.hexapod.close()


def _size(v):
    return int(np.prod([int(d.start) for d in v.dimensions])) if getattr(v, "dimensions", None) else 1


def _element_names(v):
    """FMI 2.0 names are already per element; an FMI 3.0 array `phi` of 2 gives phi[1], phi[2]."""
    n = _size(v)
    return [v.name] if not getattr(v, "dimensions", None) else [f"{v.name}[{i + 1}]" for i in range(n)]


def world_ports(md, path):
    """(sensor variables, motor variables, reward variable or None) of a plant's modelDescription."""
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type in _FLOATS]
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type in _FLOATS]
    reward = next((v for v in outs if v.name == REWARD and _size(v) == 1), None)
    sensors = [v for v in outs if v is not reward]
    if not sensors:
        raise HomeoError(f"{path}: a world needs Float64 outputs (the sensors x); {md.modelName} has none")
    if not ins:
        raise HomeoError(f"{path}: a world needs Float64 inputs (the motors y); {md.modelName} has none")
    return sensors, ins, reward


class Plant:
    """What every plant world shares, in this process or in a child one (`sim.isolation`): its row
    has no q and no tail, its sensors are not clipped, its reward is its own output (no memory), its
    units are wired directly; `path`, `n_sensors` and `n_motors` are set by the world."""

    kind = "plant"
    columns = None  # (t, x1..xn, y1..ym, r), set from the plant's ports
    tail_columns = ()
    tail = ()
    bounded = False
    noise_inside = False  # the master adds the sensor noise

    def start(self, h):
        """Any control interval > 0 suits a plant: it integrates over whatever h doStep asks for."""
        self.h = float(h)

    def wiring(self, kind, unit, where):
        """Only 'direct', and the unit's ports must match the plant's: n inputs = its sensors, and a
        controller's m outputs = its motors."""
        if kind != "direct":
            raise HomeoError(f"{where}: wiring {kind!r}; a plant world takes wiring 'direct'")
        n, m = self.n_sensors, self.n_motors
        if unit.n_inputs != n or (unit.role == "controller" and unit.n_outputs != m):
            raise HomeoError(
                f"{where}: the world {self.path.name} has {n} sensors and {m} motors; the unit has "
                f"{unit.n_inputs} inputs x and {unit.n_outputs} outputs y (expected {n} and {m})"
            )
        return None, None

    def forget(self):
        """A plant's reward is its own output: nothing to forget."""

    def get_state(self):
        return {}

    def set_state(self, d):
        pass


class PlantWorld(Plant):
    """A plant FMU as the world: its outputs are the sensors x, its inputs the motors y, its output
    `r` (if any) the reward; the row is t, x1..xn, y1..ym, r.

    `parameters` (name → number) are set before initialisation; unknown names and values outside
    the declared range are refused, naming `where: world.parameters.<name>`.
    """

    def __init__(self, path, parameters=None, t0=0.0, where="environment.toml"):
        self.path, self.where = Path(path), where
        self._dir = Path(tempfile.mkdtemp(prefix="homeo_world_"))
        self.fmu = self.instance = None
        try:
            self.info = safe_extract(path, self._dir, require_ports=False)
            self.md = read_description(self._dir, self.path)
            self.fmi3 = self.info.fmi_version == "3.0"
            self.sensors, self.motors, self.reward_var = self._ports()
            self.sensor_names = [n for v in self.sensors for n in _element_names(v)]
            self.motor_names = [n for v in self.motors for n in _element_names(v)]
            self.n_sensors, self.n_motors = len(self.sensor_names), len(self.motor_names)
            if self.columns is None:
                self.columns = columns(self.n_sensors, self.n_motors)
            self.parameters = self._check_parameters(dict(parameters or {}))
            self._open(t0)
        except Exception:
            self.close()
            raise

    def _ports(self):
        """(sensor variables, motor variables, reward variable or None): `world_ports`."""
        return world_ports(self.md, self.path)

    def _check_parameters(self, given):
        params = {v.name: v for v in self.md.modelVariables if v.causality == "parameter"}
        return check_parameters(
            params, given, f"{self.where}: world.parameters", self.path.name, fmi3=self.fmi3
        )

    def _open(self, t0):
        """Instantiate and initialise the plant (`homeo.fmu.instance.Instance`), its parameters set
        before initialization mode."""
        self.log = UnitLog()
        self.instance = Instance(
            self._dir, self.md, "world", log=self.log.record, where=f"{self.path}: world"
        )
        self.fmu = self.instance.fmu
        by_name = {v.name: v for v in self.md.modelVariables}
        self.instance.initialize(t0, [(by_name[key], value) for key, value in self.parameters.items()])
        self._x_refs = [v.valueReference for v in self.sensors]
        self._y_refs = [v.valueReference for v in self.motors]

    @property
    def reward_name(self):
        """The name of the reward output, or None."""
        return self.reward_var.name if self.reward_var is not None else None

    def sense(self):
        """The sensors x: every Float64 output but the reward, in order."""
        return np.asarray(self.instance.get_real(self._x_refs, self.n_sensors), dtype=float)

    def observe(self, q):
        """The plant's sensor outputs into q; returns its reward output `r` (0 without one)."""
        q[:] = self.sense()
        if self.reward_var is None:
            return 0.0
        return float(self.instance.get_real([self.reward_var.valueReference], 1)[0])

    def act(self, y, t, h):
        """The motors y as the plant's inputs, then doStep(t, h) on the plant (an error status raises
        FMPy's FMICallException: the master names the world, the step and the call)."""
        self.instance.set_real(self._y_refs, y)
        self.instance.do_step(t, h)

    def save(self, folder):
        """The plant's serialized FMU state into `folder`/world.state (exact, as the units')."""
        (Path(folder) / "world.state").write_bytes(self.instance.saved_state())
        return "world.state"

    def restore(self, folder, name, motors, mode="replay", on_replay=None):
        """The plant's FMU state from `folder/name`: exact, whichever `mode`."""
        self.instance.restore_saved_state((Path(folder) / name).read_bytes())

    def close(self):
        """Terminate and free the plant (a refused terminate ignored), remove the extracted FMU."""
        if self.instance is not None:
            self.instance.close()
        self.fmu = self.instance = None
        shutil.rmtree(self._dir, ignore_errors=True)


class HexapodFmuWorld(PlantWorld):
    """The hexapod world FMU (sim.hexapod_fmu, Hexapod.fmu) as a world, with the native hexapod's
    row: t, x1..x12, q1..q12, y1..y12, r, then the trunk pose and `up`.

    Its sensors x carry their noise already (drawn in the FMU from the root seed,
    `noise_inside`): the master adds none. Its reward is its output r (the parameter `reward`
    chooses forward_x or heading), its wirings those of the native hexapod.
    """

    kind = "hexapod-fmu"
    columns = HEXAPOD_COLUMNS
    tail_columns = POSE + ("up",)
    bounded = True
    noise_inside = True
    contact = False  # its sensors are the 12 joint angles
    wiring = HexapodWorld.wiring

    def _ports(self):
        by_name = {v.name: v for v in self.md.modelVariables}
        self._read = [by_name[c if c in POSE + ("up", "r") else f"{c[0]}[{c[1:]}]"].valueReference
                      for c in HEXAPOD_COLUMNS[1:25] + ("r",) + POSE + ("up",)]  # fmt: skip
        self._refs_c = (ctypes.c_uint32 * len(self._read))(*self._read)
        self._buffer = (ctypes.c_double * len(self._read))()
        self._values = np.frombuffer(self._buffer, dtype=float)
        sensors = [by_name[f"x[{i}]"] for i in range(1, N_JOINTS + 1)]
        motors = [by_name[f"y[{i}]"] for i in range(1, N_JOINTS + 1)]
        return sensors, motors, by_name["r"]

    def observe(self, q):
        """x (with noise) into `self.x`, q into q, the pose and up into `tail`; returns r (one
        fmi2GetReal into a buffer made once)."""
        self.instance._call("fmi2GetReal", self._refs_c, len(self._read), self._buffer)
        values, n = self._values, N_JOINTS
        self.x = values[:n].copy()
        q[:] = values[n : 2 * n]
        self.tail = tuple(values[2 * n + 1 :].tolist())
        return float(values[2 * n])

    def final_pose(self):
        """(x, y, z, roll, pitch, yaw, up) of the trunk now (what `tail` holds after `observe`)."""
        q = np.zeros(N_JOINTS)
        self.observe(q)
        return self.tail
