"""A plant FMU as the world: its outputs are the sensors x, its inputs the motors y.

Any co-simulation FMU (FMI 2.0 or 3.0) can be the world a controller acts in, e.g. a Modelica plant
built by `homeo fmu build --modelica`. The port convention of a world: its Float64 outputs, in the
order of its modelDescription, are the sensors x[1..n]; its Float64 inputs, in order, are the motors
y[1..m]; an output named `r` (Float64, scalar), if there is one, is the reward and not a sensor.
`environment.toml` chooses it with `[world] fmu = "…"` (sim.config).

The master loop is the hexapod's (sim.master), one control step k with t_k = t0 + k·h:

    read the plant's outputs x_k (+ sensor noise) and its reward r_k
    → set every unit's inputs → doStep(t_k, h) on every unit → read the controller's y_k
    → clip y_k to [−1, 1] and set it as the plant's inputs → doStep(t_k, h) on the plant
    → record t, x1..xn, y1..ym, r.
"""

import shutil
import tempfile
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from homeo.fmu.access import read_description
from homeo.fmu.archive import safe_extract
from homeo.fmu.instance import Instance
from sim.faults import UnitLog, call_failed
from sim.master import NOISE_BLOCK, Master, unit_clip

_FLOATS = ("Real", "Float64")
REWARD = "r"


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


class PlantWorld:
    """A plant FMU stepped by the master: `sense()`, `reward()`, `set_motors(y)`, `do_step(t, h)`.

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
            self.sensors, self.motors, self.reward_var = world_ports(self.md, self.path)
            self.sensor_names = [n for v in self.sensors for n in _element_names(v)]
            self.motor_names = [n for v in self.motors for n in _element_names(v)]
            self.n_sensors, self.n_motors = len(self.sensor_names), len(self.motor_names)
            self.parameters = self._check_parameters(dict(parameters or {}))
            self._open(t0)
        except Exception:
            self.close()
            raise

    def _check_parameters(self, given):
        params = {v.name: v for v in self.md.modelVariables if v.causality == "parameter"}
        out = {}
        for key, value in given.items():
            full = f"world.parameters.{key}"
            v = params.get(key)
            if v is None:
                raise HomeoError(
                    f"{self.where}: {full}: {self.path.name} has no such parameter; "
                    f"expected one of {', '.join(sorted(params)) or '(none)'}"
                )
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise HomeoError(f"{self.where}: {full}: expected a number, got {value!r}")
            lo = float(v.min) if v.min is not None else -np.inf
            hi = float(v.max) if v.max is not None else np.inf
            if not (np.isfinite(value) and lo <= value <= hi):
                raise HomeoError(f"{self.where}: {full}: expected a value in [{lo:g}, {hi:g}], got {value!r}")
            if v.type not in _FLOATS and value != int(value):
                raise HomeoError(f"{self.where}: {full}: expected an integer, got {value!r}")
            out[key] = float(value) if v.type in _FLOATS else int(value)
        return out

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

    def sense(self):
        """The sensors x: every Float64 output but the reward, in order."""
        return np.asarray(self.instance.get_real(self._x_refs, self.n_sensors), dtype=float)

    def reward(self):
        """The reward output `r`, or 0 when the plant has none."""
        return (
            float(self.instance.get_real([self.reward_var.valueReference], 1)[0]) if self.reward_var else 0.0
        )

    def set_motors(self, y):
        self.instance.set_real(self._y_refs, y)

    def do_step(self, t, h):
        self.instance.do_step(t, h)

    def close(self):
        """Terminate and free the plant (a refused terminate ignored), remove the extracted FMU."""
        if self.instance is not None:
            self.instance.close()
        self.fmu = self.instance = None
        shutil.rmtree(self._dir, ignore_errors=True)


def plant_columns(world):
    """The time-series columns of a plant world: t, x1..xn, y1..ym, r."""
    return (
        ("t",)
        + tuple(f"x{i}" for i in range(1, world.n_sensors + 1))
        + tuple(f"y{i}" for i in range(1, world.n_motors + 1))
        + ("r",)
    )


class PlantMaster(Master):
    """The master loop of sim.master with a plant FMU as the world (see the module docstring).

    `units` are (unit, wiring) pairs; wiring must be 'direct' and the controller's ports must match
    the plant's: n inputs = the plant's sensors, m outputs = its motors.
    """

    def __init__(self, world, units, h, noise_std=0.0, noise_rng=None, t0=0.0, coupling="gauss-seidel"):
        from sim.faults import LearnedCheck

        self.jacobi = coupling == "jacobi"

        self.world, self.hexapod, self.h, self.t0 = world, None, float(h), float(t0)
        self.units, self.controller = [], None
        n, m = world.n_sensors, world.n_motors
        for unit, wiring in units:
            where = f"units.{unit.name}"
            if wiring != "direct":
                raise HomeoError(f"{where}: wiring {wiring!r}; a plant world takes wiring 'direct'")
            if unit.n_inputs != n or (unit.role == "controller" and unit.n_outputs != m):
                raise HomeoError(
                    f"{where}: the world {world.path.name} has {n} sensors and {m} motors; the unit has "
                    f"{unit.n_inputs} inputs x and {unit.n_outputs} outputs y (expected {n} and {m})"
                )
            self.units.append((unit, None))
            if unit.role == "controller":
                self.controller = unit
        self.noise_std, self.noise_rng = float(noise_std), noise_rng
        if self.noise_std > 0 and noise_rng is None:
            raise HomeoError("sensor noise > 0 needs a random generator")
        self._noise_block = np.zeros((NOISE_BLOCK, n))
        self._noise_i = NOISE_BLOCK
        self._learned_checks = [LearnedCheck(unit) for unit, _ in self.units]
        self.check_every = max(1, int(round(1.0 / h)))
        self.k = 0
        self._motors = np.zeros(m)
        self._prev_x, self._prev_pose = 0.0, (0.0,)  # the hexapod's reward memory: unused here
        self.columns = plant_columns(world)
        self._x = slice(1, 1 + n)
        self._y = slice(1 + n, 1 + n + m)

    def step(self, row):
        """One control step k; fills `row` (length len(self.columns)) and advances k."""
        from sim.faults import check_outputs

        world, h = self.world, self.h
        t = self.t0 + self.k * h
        x, y = row[self._x], row[self._y]
        x[:] = world.sense()
        if self.noise_std > 0:
            if self._noise_i == NOISE_BLOCK:
                self._refill_noise()
                self._noise_i = 0
            x += self._noise_block[self._noise_i]
            self._noise_i += 1
        r = world.reward()
        try:
            for unit, _ in self.units:
                unit.set_inputs(x, self._motors, r)
            for unit, _ in self.units:
                unit.do_step(t, h)
                if unit.outputs.size and not np.all(np.isfinite(unit.outputs)):
                    check_outputs(unit.name, self.k, t, unit.outputs)
        except FMICallException as e:
            raise call_failed(unit.name, self.k, t, e, getattr(unit, "log", None)) from None
        if self.k % self.check_every == 0:
            for check in self._learned_checks:
                check(self.k, t)
        if self.controller is not None:
            unit_clip(np.copyto(y, self.controller.outputs) or y)
        else:
            y[:] = 0.0
        if self.jacobi:  # the plant steps with the commands of the last communication point
            y_new = y.copy()
            y[:] = self._motors
        try:
            world.set_motors(y)
            world.do_step(t, h)
        except FMICallException as e:
            raise call_failed("world", self.k, t, e, world.log) from None
        self._motors = y_new if self.jacobi else y.copy()
        row[0] = t
        row[-1] = r
        self.k += 1

    def _refill_noise(self):
        self.noise_rng.standard_normal(out=self._noise_block)
        self._noise_block *= self.noise_std


# ---------------------------------------------------------------------------------------------
# A run with a plant world: the run folder of sim.run, with the plant's columns
# ---------------------------------------------------------------------------------------------


def summarise_plant(config, rows, columns, wall_time, steps_planned):
    """The summary of a plant run: how much and how the sensors move (sustained motion, mode sharing).

    - `sensor_std_first_1s`, `sensor_std_last_20s`: mean over sensors of the std of x in that window
      (sustained motion: the last 20 s still move as much as the start, or more);
    - `pc1_share`, `dominant_frequency`: of the sensors over the second half of the run
      (`sim.metrics`: λ₁/Σλ of their covariance — 1/n for independent sensors, 1 for one shared mode);
    - `mean_reward`, `steps`, `complete`, `sim_time`, `wall_time`, `real_time_factor`, `finite`.
    """
    from sim.metrics import dominant_frequency, pc1_share

    h = config["control_interval"]
    steps = rows.shape[0]
    x = rows[:, [i for i, c in enumerate(columns) if c[0] == "x"]]
    half = x[steps // 2 :]
    last = x[max(0, steps - int(round(20.0 / h))) :]
    sim_time = steps * h
    summary = {
        "world": config["world"]["fmu"],
        "steps": steps,
        "steps_planned": steps_planned,
        "complete": steps == steps_planned,
        "sim_time": sim_time,
        "wall_time": wall_time,
        "real_time_factor": sim_time / wall_time if wall_time > 0 else float("inf"),
        "control_rate": 1.0 / h,
        "finite": bool(np.all(np.isfinite(rows))),
        "sensor_std_first_1s": float(np.mean(np.std(x[: int(round(1.0 / h))], axis=0))) if steps else 0.0,
        "sensor_std_last_20s": float(np.mean(np.std(last, axis=0))) if steps else 0.0,
        "mean_reward": float(np.mean(rows[:, -1])) if steps else 0.0,
        "coordination_window": [float(rows[steps // 2, 0]), float(rows[-1, 0] + h)] if steps else [0.0, 0.0],
    }
    if steps >= 4:
        summary["pc1_share"] = pc1_share(half)
        summary["dominant_frequency"] = dominant_frequency(half, h)
    return summary


def plot_plant_run(result, folder):
    """sensors.png (every sensor and motor over the last 10 s, and x1 against x2) and C_<unit>.png."""
    import matplotlib.pyplot as plt

    from sim.plots import plot_learned

    folder = Path(folder)
    h = result.config["control_interval"]
    t = result.column("t")
    sel = slice(max(0, len(t) - int(round(10.0 / h))), None)
    x, y = result.block("x"), result.block("y")
    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    ax[0].plot(t[sel], x[sel], lw=0.8)
    ax[0].set(xlabel="time (s)", ylabel="sensor x", title="sensors (plant outputs), last 10 s")
    ax[1].plot(t[sel], y[sel], lw=0.8)
    ax[1].set(xlabel="time (s)", ylabel="motor y", title="motor commands (plant inputs)")
    if x.shape[1] >= 2:
        ax[2].plot(x[sel, 0], x[sel, 1], lw=0.5)
        ax[2].set(xlabel="x1", ylabel="x2", title="x2 against x1")
    s = result.summary
    fig.suptitle(
        f"{Path(s['world']).name}: PC1 share {s.get('pc1_share', 0):.2f}, dominant "
        f"{s.get('dominant_frequency', 0):.2f} Hz, sensor std last 20 s {s['sensor_std_last_20s']:.3f}",
        fontsize=10,
    )
    fig.tight_layout()
    paths = [folder / "sensors.png"]
    fig.savefig(paths[0], dpi=100)
    plt.close(fig)
    return paths + plot_learned(result, folder)


def run_world(config, folder=None, progress=None, where="environment.toml", resume=None):
    """sim.run.run_environment for a config with `[world] fmu`: the same loop (`sim.run.run_loop`)
    and run folder (`sim.run.RunFolder`: config.toml, meta.json, timeseries.csv streamed,
    summary.json, learned.npz, figures; error.txt on a fault; a checkpoint on SIGINT/SIGTERM,
    resumed exactly from the plant's FMU state), with the plant's columns and summary, no GIF."""
    from sim.checkpoint import load_checkpoint, restore
    from sim.run import RunFolder, RunResult, component_seeds, load_units, run_folder, run_loop

    h = config["control_interval"]
    steps = int(round(config["duration"] / h))
    noise_ss, unit_seeds = component_seeds(config)
    w = config["world"]
    world = PlantWorld(w["fmu"], w["parameters"], where=where)
    units, files = [], RunFolder(None)
    try:
        units = load_units(config, unit_seeds, where)
        master = PlantMaster(
            world,
            units,
            h,
            noise_std=w["sensor_noise"],
            noise_rng=np.random.default_rng(noise_ss),
            coupling=w["coupling"],
        )
        folder = run_folder(folder)  # everything is accepted: now the run folder may exist
        files = RunFolder(folder, master.columns)
        k0, before = 0, None
        if resume is not None:
            before = restore(folder, load_checkpoint(folder), master, units)
            k0 = before.shape[0]
        files.start(config, units, noise_ss, unit_seeds, k0, world=world)

        def summarise(done, wall, cpu):
            return summarise_plant(config, done, master.columns, wall, steps)

        done, summary, learned = run_loop(
            master, units, steps, files, summarise, k0, before, progress=progress
        )
        result = RunResult(
            config=config, rows=done, summary=summary, learned=learned, folder=folder, columns=master.columns
        )
        plot = plot_plant_run if config["output"]["plots"] else None
        files.write_results(result, plot, resumed=resume is not None)
        return result
    finally:
        files.close()
        for unit, _ in units:
            unit.close()
        world.close()


def describe_plant(result):
    """The lines `homeo run` prints after a run with a plant world (computed from the summary)."""
    s = result.summary
    n = sum(1 for c in result.columns if c[0] == "x")
    lines = [
        f"run folder: {Path(result.folder).resolve()}" if result.folder else "no run folder",
        f"  world {Path(s['world']).name}: {s['steps']} control steps, {s['sim_time']:g} s simulated in "
        f"{s['wall_time']:.1f} s{'' if s['complete'] else ' — INCOMPLETE'}",
        f"  sensor std over the last 20 s {s['sensor_std_last_20s']:.3f} (first second "
        f"{s['sensor_std_first_1s']:.3f}); PC1 share {s.get('pc1_share', 0):.3f} over "
        f"{s['coordination_window'][0]:g}-{s['coordination_window'][1]:g} s (independent sensors "
        f"{1 / n:.3f}, one shared mode 1), dominant frequency {s.get('dominant_frequency', 0):.2f} Hz",
        f"  all values finite: {'yes' if s['finite'] else 'NO'}",
    ]
    for name, d in s.get("learned", {}).items():
        lines.append(
            f"  unit {name}: mean diagonal of C {d['C_diag_mean']:.3f}, mean |off-diagonal| "
            f"{d['C_offdiag_abs_mean']:.3f}"
        )
    if result.folder:
        lines.append(f"  files: {', '.join(sorted(p.name for p in Path(result.folder).iterdir()))}")
    return "\n".join(lines)
