"""The PyBullet hexapod as an FMI 2.0 co-simulation slave (pythonfmu), shipped in Hexapod.fmu.

Ports (the mirror of a controller's): inputs y[1..12], the motor commands; outputs x[1..12], the
sensors clip(θ/limit + n, −1, 1) with Gaussian noise n of std `sensor_noise`; q[1..12], the same
without noise; the trunk pose px, py, pz, roll, pitch, yaw and its up-axis z component `up`; the
rewards of the interval just ended, `forward_x` and `heading` (homeo_hexapod_physics.forward_reward),
and `r`, the one `reward` selects. Parameters: the environment file's robot.* and physics.* keys,
`sensor_noise`, `seed` (the root seed of `homeo run`: the noise stream is its first spawned child)
and `reward`. The variables, in value-reference order, are the table variables.json beside this file.

doStep(t, h) sends y to the servos, takes h / physics.dt physics steps, then computes the outputs at
t + h (one noise draw per doStep). The FMU state is the whole world: the PyBullet world (saveBullet),
the servo set-points, the noise generator, the reward's memory and the outputs.
"""

import base64
import json
import os
import shutil
import tempfile
from pathlib import Path

import homeo_hexapod_physics as physics
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

N = physics.N_JOINTS
POSE = ("px", "py", "pz", "roll", "pitch", "yaw")
X = [f"x[{i}]" for i in range(1, N + 1)]
Q = [f"q[{i}]" for i in range(1, N + 1)]
Y = [f"y[{i}]" for i in range(1, N + 1)]
_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {c.name: c for c in Fmi2Causality}
_VARIABILITY = {v.name: v for v in Fmi2Variability}


def variables(resources):
    """The variable table (list of dicts: name, type, causality, variability, start, …)."""
    return json.loads((Path(resources) / "variables.json").read_text())


class Hexapod(Fmi2Slave):
    """The world of homeo's hexapod: motors in, sensors, pose and rewards out."""

    author = "homeo"
    description = "The PyBullet hexapod world: motor commands y in; sensors x, pose and rewards out"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.table = variables(self.resources)
        self.values = {v["name"]: v.get("start", 0.0) for v in self.table}
        for v in self.table:
            self._register(v)
        self.hexapod = self.rng = None
        self._dir = None

    def _register(self, v):
        name = v["name"]
        var = _TYPES[v["type"]](
            name,
            causality=_CAUSALITY[v["causality"]],
            variability=_VARIABILITY[v["variability"]],
            description=v.get("description"),
            getter=lambda: self.values[name],
            setter=lambda value: self.values.__setitem__(name, value),
        )
        self.register_variable(var, nested=False)

    # -- the world ---------------------------------------------------------------------------

    def _params(self):
        """RobotParams and PhysicsParams from the parameters robot.* and physics.*."""
        robot, phys = {}, {}
        for v in self.table:
            group, _, key = v["name"].partition(".")
            if v["causality"] != "parameter" or group not in ("robot", "physics"):
                continue
            value = self.values[v["name"]]
            if "choices" in v:
                value = v["choices"][int(value)]
            elif v["type"] == "Integer":
                value = int(value)
            elif v["type"] == "Boolean":
                value = bool(value)
            (robot if group == "robot" else phys)[key] = value
        return physics.RobotParams(**robot), physics.PhysicsParams(**phys)

    def exit_initialization_mode(self):
        """Build and settle the hexapod, seed the noise, compute the outputs at the start time."""
        robot, phys = self._params()
        self.hexapod = physics.Hexapod(robot, phys)
        self.limits = np.array([robot.lift_limit, robot.swing_limit] * (N // 2))
        seed = np.random.SeedSequence(int(self.values["seed"]), spawn_key=(0,))
        self.rng = np.random.default_rng(seed)
        self._dir = tempfile.mkdtemp(prefix="homeo_hexapod_fmu_")
        self.prev_pose = None
        self._observe(None)

    def _observe(self, h):
        """The outputs after an interval of h (None: at the start, rewards 0), one noise draw."""
        angles, pose, up = self.hexapod.state()
        q = angles / self.limits
        noise = self.rng.standard_normal(N) * self.values["sensor_noise"]
        x = np.clip(q + noise, -1.0, 1.0)
        q = np.clip(q, -1.0, 1.0)
        prev = pose if self.prev_pose is None else self.prev_pose
        rewards = {
            "forward_x": 0.0 if h is None else (pose[0] - prev[0]) / h,
            "heading": 0.0 if h is None else physics.forward_reward(prev, pose, h, "heading"),
        }
        self.prev_pose = pose
        out = self.values
        out.update(zip(X, x.tolist()))
        out.update(zip(Q, q.tolist()))
        out.update(zip(POSE, map(float, pose)))
        out["up"] = float(up)
        out.update(rewards)
        out["r"] = rewards[("forward_x", "heading")[int(out["reward"])]]

    def do_step(self, current_time, step_size):
        """Motors from y, step_size / dt physics steps, the outputs at current_time + step_size."""
        try:
            substeps = physics.check_interval("Hexapod.fmu doStep", step_size, self.hexapod.physics.dt)
        except physics.HomeoError as e:
            self.log(str(e), Fmi2Status.error)
            return False
        self.hexapod.set_motors(np.array([self.values[name] for name in Y]))
        for _ in range(substeps):
            self.hexapod.step()
        self._observe(step_size)
        return True

    def terminate(self):
        if self.hexapod is not None:
            self.hexapod.close()
            self.hexapod = None
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    # -- the FMU state: the whole world ------------------------------------------------------

    def _get_fmu_state(self):
        path = os.path.join(self._dir, "state.bullet")
        self.hexapod.client.saveBullet(path)
        with open(path, "rb") as f:
            bullet = base64.b64encode(f.read()).decode()
        return {
            "bullet": bullet,
            "targets": self.hexapod._targets.tolist(),
            "rng": self.rng.bit_generator.state,
            "prev_pose": list(self.prev_pose),
            "values": dict(self.values),
        }

    def _set_fmu_state(self, state):
        path = os.path.join(self._dir, "restore.bullet")
        with open(path, "wb") as f:
            f.write(base64.b64decode(state["bullet"]))
        self.hexapod.client.restoreState(fileName=path)
        self.hexapod._targets[:] = state["targets"]
        self.rng.bit_generator.state = state["rng"]
        self.prev_pose = tuple(state["prev_pose"])
        self.values.update(state["values"])
