"""The co-simulation master: a fixed-step loop over a world and its units.

One control step k, with t_k = t0 + k·h from the integer counter k (never accumulated):

    read the world's sensors x_k (+ noise) and its reward r_k (sim.world: the hexapod's
      r_k = forward displacement over the last interval / h, or a plant FMU's output r)
    → set every unit's inputs (x_k; r_k; an observer with y inputs also gets y_{k−1}, the commands
      that produced r_k)
    → doStep(t_k, h) on every unit
    → read the controller's outputs y_k (they belong to t_k + h: the one-step delay of the
      homeokinetic time loop)
    → send y_k to the world and advance it by h → record the row.

Before t0 the hexapod has settled at rest with y = 0.
"""

import math

import numpy as np
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from sim import cstep
from sim.faults import LearnedCheck, call_failed, check_outputs
from sim.hexapod import N_JOINTS
from sim.isolation import UnitCrashed
from sim.world import HEXAPOD_COLUMNS

COLUMNS = HEXAPOD_COLUMNS
_X = slice(1, 13)
_Q = slice(13, 25)
_XQ = slice(1, 25)
_XQY = slice(1, 37)
_Y = slice(25, 37)
_R = 37
_POSE = slice(38, 44)
_UP = 44


COUPLINGS = ("gauss-seidel", "jacobi", "jacobi-from-zero")
NOISE_BLOCK = 500  # sensor noise is drawn 500 control steps at a time (same stream, fewer calls)


def unit_clip(a):
    """clip(a, −1, 1) in place (two ufunc calls: cheaper than np.clip for 12 values); returns a."""
    np.minimum(a, 1.0, out=a)
    return np.maximum(a, -1.0, out=a)


class Master:
    """Steps `world` (sim.world: the hexapod or a plant FMU) and `units` every `h` seconds.

    `units` is a list of (unit, wiring) pairs; the one unit with role 'controller' drives the motors
    (without one the motors stay at 0). `noise_std` and `noise_rng` (a numpy Generator) give the
    Gaussian sensor noise. Each recorded row (columns `self.columns`, the world's) holds t, x (what
    the units saw), the hexapod's q (noise-free normalised angles), y (motor commands sent), r and
    the world's tail (the hexapod's trunk pose and its up-axis z component). `coupling` 'jacobi'
    (libcosim's fixed-step algorithm) or 'jacobi-from-zero' (FMPy's `simulate_ssp`, whose
    connections start at 0: the units' inputs at step 0 are 0, not the world's first outputs)
    advances the world with the commands of the previous communication point ('gauss-seidel': with
    the new ones).

    With the hexapod and one FMU controller wired directly, the work around the unit (noise,
    clipping, the FMI calls, the output screen) is one call into compiled code (`sim.cstep`, the same
    rows bit for bit); `compiled=False` keeps the Python step.
    """

    def __init__(
        self, world, units, h, noise_std=0.0, noise_rng=None, t0=0.0, coupling="gauss-seidel", compiled=True
    ):
        if coupling not in COUPLINGS:
            raise HomeoError(f"coupling {coupling!r}: expected one of {', '.join(map(repr, COUPLINGS))}")
        self.world, self.h = world, float(h)
        world.start(self.h)
        self.jacobi = coupling != "gauss-seidel"
        self.from_zero = coupling == "jacobi-from-zero"
        self.columns = world.columns
        n, m = world.n_sensors, world.n_motors
        self._x = slice(1, 1 + n)
        self._q = slice(1 + n, 1 + 2 * n) if "q1" in self.columns else None
        y0 = 1 + (2 * n if self._q is not None else n)
        self._y, self._r = slice(y0, y0 + m), y0 + m
        self._q_scratch = np.zeros(n)
        self.units, self.controller, self._M = [], None, None
        for unit, wiring in units:
            S, M = world.wiring(wiring, unit, where=f"units.{unit.name}")
            self.units.append((unit, S))
            if unit.role == "controller":
                if self.controller is not None:
                    raise HomeoError("units: expected one unit with role 'controller', got two")
                self.controller, self._M = unit, M
        self.noise_std = float(noise_std)
        self.noise_rng = noise_rng
        if self.noise_std > 0 and noise_rng is None:
            raise HomeoError("sensor noise > 0 needs a random generator")
        if self.noise_std > 0 and world.noise_inside:
            raise HomeoError(
                "sensor noise: this world draws its own (its noise parameter); the master adds none"
            )
        self._noise_block = np.zeros((NOISE_BLOCK, n))
        self._noise_rows = list(self._noise_block)  # row views made once; refills write in place
        # Learned locals are checked for divergence every `check_every` steps (sim.faults).
        self._learned_checks = [LearnedCheck(unit) for unit, _ in self.units]
        self.check_every = max(1, int(round(1.0 / h)))  # once per simulated second
        self._compiled = compiled
        self.completed = 0  # rows filled by the last sim.runner.drive
        self._start(t0)

    def _start(self, t0):
        """k = 0 at t0, y = 0, no noise drawn ahead, and the compiled step when it applies."""
        self.t0, self.k = float(t0), 0
        self._noise_i = NOISE_BLOCK
        self._motors = np.zeros(self.world.n_motors)
        self._cstep = None
        if (
            self._compiled
            and self.world.kind == "hexapod"
            and self.world.n_sensors == N_JOINTS  # not with the contact sensors (sim.world)
            and not self.jacobi
            and type(self).step is Master.step
            and len(self.units) == 1
            and self.units[0][1] is None
        ):
            unit = self.units[0][0]
            noise = self._noise_block if self.noise_std > 0 else None
            if unit is self.controller:
                self._cstep = cstep.control_step(unit, self.world.limits, noise, self.h)
        if self._cstep is not None:
            self._cs_call = self._cstep.call

    def restart(self, t0):
        """Continue at t0 as a new master on the same world, units and noise generator would: k = 0,
        y = 0, the noise drawn ahead discarded, the world's reward memory read anew (after the
        robot was put back at rest, say)."""
        self.world.forget()
        self._start(t0)

    @property
    def step_kind(self):
        """How `step` runs: 'compiled (extension module)', 'compiled (ctypes)' or 'Python'."""
        return f"compiled ({self._cstep.kind})" if self._cstep is not None else "Python"

    def step(self, row):
        """One control step k; fills `row` (length len(self.columns)) and advances k.

        x, q and y are computed in place in `row` (no temporary arrays on the hot path)."""
        if self._cstep is not None:
            return self._step_compiled(row)
        world, h = self.world, self.h
        t = self.t0 + self.k * h
        x, y = row[self._x], row[self._y]
        q = row[self._q] if self._q is not None else self._q_scratch
        try:
            r = world.observe(q)
        except UnitCrashed as e:  # an isolated plant died or hung (sim.isolation)
            raise e.at(self.k, t) from None
        i = self._next_noise_row()
        if world.noise_inside:  # the world's sensors carry their noise (the hexapod FMU)
            x[:] = world.x
        elif i >= 0:
            np.add(q, self._noise_rows[i], out=x)
        else:
            x[:] = q
        if world.bounded:  # x = clip(θ/limit + n), q = clip(θ/limit)
            unit_clip(x)
            unit_clip(q)
        if self.from_zero and self.k == 0:  # the connections' start values: the units see 0 first
            x[:], r = 0.0, 0.0
        y_prev = self._motors
        try:
            for unit, S in self.units:
                if S is None:
                    unit.set_inputs(x, y_prev, r)
                else:
                    unit.set_inputs(S @ x, S @ y_prev, r)
            for unit, _ in self.units:
                unit.do_step(t, h)
                out = unit.outputs
                if out.size and not math.isfinite(out @ out):  # cheap screen; check_outputs names the culprit
                    check_outputs(unit.name, self.k, t, out)
        except FMICallException as e:  # an error status: name the unit, the step and the FMI call
            raise call_failed(unit.name, self.k, t, e, getattr(unit, "log", None)) from None
        except UnitCrashed as e:  # an isolated unit died or hung (sim.isolation)
            raise e.at(self.k, t) from None
        if self.k % self.check_every == 0:
            try:
                for check in self._learned_checks:
                    check(self.k, t)
            except UnitCrashed as e:
                raise e.at(self.k, t) from None
        if self.controller is not None:
            out = self.controller.outputs
            if self._M is None:
                np.maximum(np.minimum(out, 1.0, out=y), -1.0, out=y)  # y = clip(out, −1, 1)
            else:
                unit_clip(np.matmul(self._M, out, out=y))
        else:
            y[:] = 0.0
        if self.jacobi:  # the world steps with the commands of the last communication point
            y_new = y.copy()
            y[:] = self._motors
        try:
            world.act(y, t, h)
        except FMICallException as e:
            raise call_failed("world", self.k, t, e, getattr(world, "log", None)) from None
        except UnitCrashed as e:
            raise e.at(self.k, t) from None
        self._motors = y_new if self.jacobi else y.copy()
        row[0] = t
        row[self._r :] = (r, *world.tail)  # r, then the hexapod's px, py, pz, roll, pitch, yaw, up
        self.k += 1

    def _step_compiled(self, row):
        """`step` with the work around the one FMU controller in one compiled call (sim/cstep.c):
        the same operations on the same values as `step`, so the same row bit for bit. The compiled
        call also writes the row (before the physics steps: the values are those `step` writes
        after them), except on the steps that check the learned locals, where the row is written
        here after the check (a failing check leaves the row as `step` does)."""
        world, h, cs = self.world, self.h, self._cstep
        k = self.k
        t = self.t0 + k * h
        angles, pose, up = world.hexapod.state()
        i = self._next_noise_row()
        r = world.reward_at(pose)
        check = k % self.check_every == 0
        code = self._cs_call(row, angles, pose, up, t, r, i, not check)
        if code > 0:
            row[_XQ] = cs.xqy[: 2 * cs.q.size]  # as `step` leaves the row when the unit fails
            self._compiled_failed(code, k, t)
        if check:
            try:
                for c in self._learned_checks:
                    c(k, t)
            except Exception:
                row[_XQ] = cs.xqy[: 2 * cs.q.size]
                raise
        if check or code:  # code -1: the compiled call left the row to this method
            row[_XQY] = cs.xqy
            row[0] = t
            row[_R:] = (r, *pose, up)  # r, px, py, pz, roll, pitch, yaw, up
        y = cs.y
        world.act(y, t, h)
        self._motors = y
        self.k = k + 1

    def _compiled_failed(self, code, k, t):
        """Raise what `step` raises for the compiled step's failure `code` (sim/cstep.c)."""
        unit = self.controller
        if code in (1, 2, 3):  # set, doStep, get: FMPy's exception, as the status gate raises it
            e = FMICallException(function=unit._names[(0, 2, 1)[code - 1]], status=self._cstep.status)
            raise call_failed(unit.name, k, t, e, getattr(unit, "log", None))
        if code == 4:
            raise HomeoError(
                f"{unit.path}: unit {unit.name!r} asked to end the simulation at t = {t + self.h:.17g} "
                "(fmi3DoStep returned terminateSimulation = true)"
            )
        check_outputs(unit.name, k, t, unit.outputs)
        raise HomeoError(f"sim/cstep.c: unexpected code {code}")

    def _next_noise_row(self):
        """The row of the noise block for this step (refilled when used up), or −1 without noise."""
        if self.noise_std <= 0:
            return -1
        i = self._noise_i
        if i == NOISE_BLOCK:
            self._refill_noise()
            i = 0
        self._noise_i = i + 1
        return i

    def _refill_noise(self):
        """Draw the next NOISE_BLOCK × 12 sensor-noise values, N(0, noise_std²), in one call."""
        self.noise_rng.standard_normal(out=self._noise_block)
        self._noise_block *= self.noise_std

    def get_state(self):
        """The loop's state after step k, as JSON values (repr floats: every value round-trips
        exactly): k, the last command y_{k−1}, the sensor-noise generator and the noise it has drawn
        ahead, and the world's memory outside its physics (`world.get_state()`)."""
        return {
            "k": self.k,
            "motors": [float(v) for v in self._motors],
            "noise_rng": self.noise_rng.bit_generator.state if self.noise_rng is not None else None,
            "noise_block": self._noise_block.tolist(),
            "noise_i": int(self._noise_i),
            **self.world.get_state(),
        }

    def set_state(self, d):
        """Inverse of `get_state` (the world's physics is restored by the world itself)."""
        self.k = int(d["k"])
        self._motors = np.asarray(d["motors"], dtype=float)
        if d["noise_rng"] is not None:
            self.noise_rng.bit_generator.state = d["noise_rng"]
        self._noise_block[...] = np.asarray(d["noise_block"], dtype=float)
        self._noise_i = int(d["noise_i"])
        self.world.set_state(d)

    def label(self):
        """The units in the loop, for progress lines: their model identifiers ('Homeokinetic')."""
        names = []
        for unit, _ in self.units:
            info = getattr(unit, "info", None)
            names.append(info.model_identifier if info is not None else unit.name)
        return " + ".join(names) or "physics"


def world_commands(outputs, coupling):
    """The commands the world steps with in control steps 0 … K−1, given the controller's outputs
    y_0 … y_{K−1} (K × m, y_k read after doStep(t_k, h)): y_k under 'gauss-seidel'; y_{k−1}, with
    y_{−1} = 0, under 'jacobi' and 'jacobi-from-zero' (the world gets the values of the last
    communication point)."""
    if coupling not in COUPLINGS:
        raise HomeoError(f"coupling {coupling!r}: expected one of {', '.join(map(repr, COUPLINGS))}")
    y = np.asarray(outputs, dtype=float)
    if coupling == "gauss-seidel":
        return y.copy()
    return np.vstack([np.zeros((1, y.shape[1])), y[:-1]])


def bare_loop(hexapod, motors, h):
    """The physics loop alone at the same control rate: read the sensors and trunk pose, send the
    precomputed commands `motors` (steps × 12), advance h — no units, no noise, no recording.
    """
    substeps = int(round(h / hexapod.physics.dt))
    limits = np.array([hexapod.robot.lift_limit, hexapod.robot.swing_limit] * (N_JOINTS // 2))
    for y in motors:
        angles, pose, up = hexapod.state()
        unit_clip(np.divide(angles, limits, out=angles))
        hexapod.set_motors(y)
        for _ in range(substeps):
            hexapod.step()
