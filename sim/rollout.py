"""Run a controller on the hexapod through the co-simulation master and record what happened.

The master (`sim.master.Master`, driven by `sim.runner.drive`) runs the loop: at control step k it reads x_k (+ noise), steps
the controller, sends y_k to the servos and advances physics by h; its row k holds x_k, y_k and
r_k, the reward of the *previous* command. Here the record is re-indexed so that row k of a
`Record` pairs the command y_k with the reward it earned: r_k = forward trunk displacement during
[t_k, t_k + h] / h, and `trunk[k]` is the trunk position at t_k + h.

`observers(k, x_k, y_k, r_k)` are called once that reward is known (one step later, so the last
step is observed after the loop); `hooks(k)` run before step k (e.g. a γ schedule).
"""

from dataclasses import dataclass

import numpy as np

from sim.hexapod import N_JOINTS, PhysicsParams, RobotParams, check_interval
from sim.master import COLUMNS
from sim.runner import drive, hexapod_loop
from sim.units import NumpyUnit
from sim.world import forward_reward

FEET = (4, 3, 5)  # front right, middle left (same tripod), front left (other tripod); seed Fig. 7


@dataclass
class Record:
    """Per control step: time t, sensors x (the 12 joint angles), motors y, reward r earned by y,
    trunk (x, y, z) at the end of the step, up-axis z, and the horizontal (x, trunk frame) positions
    of the feet in `FEET`; with the contact sensors, `contact` holds the six noise-free contact
    signals (q13..q18) and x stays the joint angles."""

    h: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    trunk: np.ndarray
    up: np.ndarray
    feet: np.ndarray
    rows: np.ndarray = None  # the master's rows (columns sim.master.COLUMNS), for replays and GIFs
    pose: np.ndarray = None  # trunk pose (x, y, z, roll, pitch, yaw) at t_k, and after the last step
    contact: np.ndarray = None  # the feet's contact signals (steps × 6), with the contact sensors
    columns: tuple = COLUMNS  # the columns of `rows`

    def mean_speed(self, start=0.0):
        """Net forward speed (m/s) from time `start` to the end: trunk displacement / time."""
        k = int(np.searchsorted(self.t, start))
        if k >= len(self.t) - 1:
            return 0.0
        return float((self.trunk[-1, 0] - self.trunk[k, 0]) / (self.t[-1] - self.t[k]))


def rewards(record, kind):
    """The reward r_k earned by y_k measured as `kind` ('forward_x' or 'heading',
    `sim.world.forward_reward`), recomputed from the record's poses: the same numbers the master
    gives when it runs with that reward, so one exploration serves both."""
    p, h = record.pose, record.h
    return np.array([forward_reward(p[k], p[k + 1], h, kind) for k in range(len(p) - 1)])


def rollout(
    controller,
    seconds,
    seed,
    *,
    control_interval=0.02,
    noise=0.05,
    observers=(),
    hooks=(),
    wiring="direct",
    keep_rows=False,
    reward="forward_x",
    robot=RobotParams(),
    physics=PhysicsParams(),
    contact=False,
):
    """Run `controller` for `seconds` of simulated time; return a `Record`.

    `controller` is a unit (FMU or Python, anything the master steps, e.g. from
    `sim.backends.make_unit`) or a numpy rule (the step contract `step(x, y, r) -> y`, `n`, `m`),
    which is wrapped in a `NumpyUnit`; `wiring` is how its ports meet
    the robot's 12 signals (`sim.wiring`: 'direct', or 'virtual_leg' for a 2 × 2 controller). The
    record always holds the robot's 12 sensors and 12 motor commands; the controller steps every
    `control_interval` seconds (a whole multiple of `physics.dt`). `seed` (an int or a numpy
    `SeedSequence`) seeds the sensor noise of std `noise` on each joint. `keep_rows` keeps the
    master's rows in the record (for `sim.animation`). `reward` is how r is measured
    (`sim.world.forward_reward`: 'forward_x' along the world's +x, 'heading' along the trunk's own
    heading). `contact` adds the feet's contact signals to the sensors (`sim.world.HexapodWorld`:
    the controller then has 18 inputs, the noise is drawn on all 18).
    """
    unit = controller if hasattr(controller, "do_step") else NumpyUnit(controller)
    h = check_interval("rollout", control_interval, physics.dt) * physics.dt  # a whole number of dt
    steps = int(round(seconds / h))
    feet = np.zeros((steps, len(FEET)))
    with hexapod_loop([(unit, wiring)], h, noise, seed, reward, robot, physics, contact=contact) as master:
        bot = master.world.hexapod
        columns = master.columns  # the row's layout, by name (sim.world.columns)
        at = columns.index
        X, Y = slice(at("x1"), at("x1") + N_JOINTS), slice(at("y1"), at("y1") + N_JOINTS)
        R, POSE, UP = at("r"), slice(at("px"), at("px") + 6), at("up")
        rows = np.zeros((steps + 1, len(columns)))

        def before(k):
            for hook in hooks:
                hook(k)

        def after(k):
            feet[k] = [bot.foot_position(leg)[0] for leg in FEET]
            if k >= 1:
                for obs in observers:
                    obs(k - 1, rows[k - 1, X], rows[k - 1, Y], rows[k, R])
            if k + 1 < steps:
                before(k + 1)

        if steps:
            before(0)
        _run(master, rows, steps, after)
        # The reward of the last command: one more sensor read's worth of trunk displacement.
        last_pose = np.array(bot.state()[1])
    last = last_pose[:3]
    r_last = forward_reward(rows[steps - 1, POSE], last_pose, h, reward) if steps else 0.0
    r = np.append(rows[1:steps, R], r_last) if steps else np.zeros(0)
    trunk = np.vstack([rows[1:steps, POSE][:, :3], last]) if steps else np.zeros((0, 3))
    contact_q = [columns.index(f"q{i}") for i in range(13, 19)] if contact else None
    rec = Record(
        h,
        np.arange(steps) * h,
        rows[:steps, X].copy(),
        rows[:steps, Y].copy(),
        r,
        trunk,
        rows[:steps, UP].copy(),
        feet,
        rows[:steps] if keep_rows else None,
        np.vstack([rows[:steps, POSE], last_pose]) if steps else np.zeros((0, 6)),
        rows[:steps, contact_q].copy() if contact else None,
        columns,
    )
    for obs in observers:
        if steps:
            obs(steps - 1, rec.x[-1], rec.y[-1], rec.r[-1])
    return rec


def _run(master, rows, steps, after):
    """`sim.runner.drive` over the first `steps` rows, calling `after(k)` once row k is filled."""
    drive(master, steps, rows[:steps], on_step=after)
