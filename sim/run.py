"""One co-simulation run from a resolved environment, and its run folder.

`run_environment(config)` builds the hexapod and the units, runs the master for `duration`, and
returns a `RunResult` (rows, summary, learned matrices, frames). With an output folder it also
writes, as described in design.md:

    <output.dir>/<name>/<stamp>_s<seed>/
        config.toml       the resolved environment (every key, defaults filled, absolute FMU paths)
        meta.json         versions, FMU sha256 and FMI version, the root seed and each component's seed
        timeseries.csv    t, x1..x12, q1..q12, y1..y12, r, px, py, pz, roll, pitch, yaw, up —
                          streamed every second of simulated time, so a stopped run keeps its rows
        summary.json      mean_speed, distance, steps, sim_time, wall_time (the loop, with the CSV
                          streaming, without rendering the GIF frames: that is render_time),
                          real_time_factor = sim_time / wall_time,
                          coordination (pc1_share, tripod_index, dominant_frequency), joint std, …
        reward.png, legs.png, C_<unit>.png, hexapod.gif

Seeds: one root `SeedSequence(seed)` is spawned into one child per component, in a fixed order:
[sensor noise, then every unit in the order of the environment file]; a unit with a `seed`
parameter gets the first 32-bit word of its child (unless the file sets it).
"""

import contextlib
import fcntl
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from sim import progress as progress_lines
from sim import results
from sim.backends import make_unit
from sim.checkpoint import CHECKPOINT, load_checkpoint, remove_checkpoint, restore, write_checkpoint
from sim.config import load_config, physics_params, robot_params, source_of, to_toml
from sim.hexapod import Hexapod
from sim.hexapod_fmu import is_hexapod_fmu
from sim.master import COLUMNS
from sim.metrics import coordination
from sim.plant import plot_plant_run, summarise_plant
from sim.results import new_folder, unit_record, world_record
from sim.runner import drive, open_master, open_world
from sim.seeds import spawn


@dataclass
class RunResult:
    """What a run computed: the rows (steps × len(COLUMNS)), the summary, learned matrices per unit
    (e.g. {'controller': {'C': array}}), the GIF frames, and the run folder (or None)."""

    config: dict
    rows: np.ndarray
    summary: dict
    learned: dict = field(default_factory=dict)
    frames: list = field(default_factory=list)
    folder: Path | None = None
    columns: tuple = COLUMNS

    def column(self, name):
        return self.rows[:, self.columns.index(name)]

    def block(self, prefix):
        """All columns `prefix1..prefix12` (e.g. 'q') as a (steps × 12) array."""
        idx = [i for i, c in enumerate(self.columns) if c[0] == prefix and c[1:].isdigit()]
        return self.rows[:, idx]


def component_seeds(config):
    """The root SeedSequence spawned per component: (noise SeedSequence, {unit name: 32-bit seed})."""
    noise, *children = spawn(config["seed"], 1 + len(config["units"]))
    unit_seeds = {
        name: int(child.generate_state(1, dtype=np.uint32)[0] & 0x7FFFFFFF)
        for name, child in zip(config["units"], children)
    }
    return noise, unit_seeds


def new_run_folder(config, root=None):
    """Create and return the run folder `<root or output.dir>/<name>/<UTC stamp>_s<seed>/`
    (sim.results)."""
    return new_folder(root if root is not None else config["output"]["dir"], config["name"], config["seed"])


def load_units(config, unit_seeds, where):
    """FmuUnit per [units.<name>], in file order; closes those already opened if one fails."""
    units = []
    try:
        for name, u in config["units"].items():
            unit = make_unit(
                None,
                None,
                None,
                u["parameters"],
                name=name,
                role=u["role"],
                fmu=u["fmu"],
                seed=unit_seeds[name],
                h=config["control_interval"],
                where=where,
                isolation=u["isolation"],
                timeout=u["timeout"],
            )
            units.append((unit, u["wiring"]))
    except Exception:
        for unit, _ in units:
            unit.close()
        raise
    return units


def summarise(config, rows, final_pose, wall_time, steps_planned):
    """The summary dict of a run's rows (see the module docstring for the keys)."""
    h = config["control_interval"]
    steps = rows.shape[0]
    sim_time = steps * h
    q = rows[:, COLUMNS.index("q1") : COLUMNS.index("q12") + 1]
    px0 = rows[0, COLUMNS.index("px")] if steps else 0.0
    distance = (final_pose[0] - px0) if steps else 0.0
    half = rows[steps // 2 :]
    last = rows[max(0, steps - int(round(20.0 / h))) :]
    q_last = last[:, COLUMNS.index("q1") : COLUMNS.index("q12") + 1]
    up = rows[:, COLUMNS.index("up")]
    summary = {
        "mean_speed": distance / sim_time if sim_time > 0 else 0.0,
        "distance": distance,
        "steps": steps,
        "steps_planned": steps_planned,
        "complete": steps == steps_planned,
        "sim_time": sim_time,
        "wall_time": wall_time,
        "real_time_factor": sim_time / wall_time if wall_time > 0 else math.inf,
        "control_rate": 1.0 / h,
        "lateral_drift": (final_pose[1] - rows[0, COLUMNS.index("py")]) if steps else 0.0,
        "joint_std_last_20s": float(np.mean(np.std(q_last, axis=0))) if steps else 0.0,
        "joint_std_first_1s": float(np.mean(np.std(q[: int(round(1.0 / h))], axis=0))) if steps else 0.0,
        "finite": bool(np.all(np.isfinite(rows))),
        "upside_down_at_end": bool(final_pose[-1] < 0.0),
        "min_up": float(np.min(up)) if steps else 1.0,
        "final_position": [float(v) for v in final_pose[:3]],
        "coordination_window": [float(half[0, 0]), float(rows[-1, 0] + h)] if steps else [0.0, 0.0],
    }
    if steps >= 4:
        summary.update(coordination(half[:, COLUMNS.index("q1") : COLUMNS.index("q12") + 1], h))
    return summary


def _learned(units):
    out = {}
    for unit, _ in units:
        mats = {k: unit.read_local(k) for k in ("C", "c", "D", "d")}
        mats = {k: v for k, v in mats.items() if v is not None}
        if mats:
            out[unit.name] = mats
    return out


def finish_summary(summary, units, k0, error):
    """Complete a run's `summary` in place — the learned matrices' description, the step a resumed
    run started from, the error that stopped it — and return the learned matrices read from `units`
    (empty when a failed unit refuses to be read: the fault is what matters then)."""
    try:
        learned = _learned(units)
    except Exception:
        if error is None:
            raise
        learned = {}
    summary["learned"] = _describe_learned(learned)
    if k0:
        summary["resumed_at_step"] = k0
    if error is not None:
        summary["error"] = str(error) or type(error).__name__
    return learned


def _describe_learned(learned):
    out = {}
    for name, mats in learned.items():
        if "C" in mats and mats["C"].ndim == 2:
            C = mats["C"]
            off = C[~np.eye(*C.shape, dtype=bool)] if C.shape[0] == C.shape[1] else C.ravel()
            out[name] = {
                "C_diag_mean": float(np.mean(np.diag(C))),
                "C_offdiag_abs_mean": float(np.mean(np.abs(off))) if off.size else 0.0,
            }
    return out


def write_meta(folder, config, units, noise_ss, unit_seeds, world=None):
    """meta.json of a run (sim.results.write_meta): the root seed and each component's, every unit's
    FMU (path, sha256, FMI version, role, wiring, parameters), and the plant FMU of a `[world]`."""
    seeds = {
        "sensor_noise": {"entropy": config["seed"], "spawn_key": list(noise_ss.spawn_key)},
        **{
            f"units.{n}.seed": unit.parameters.get("seed", s)
            for (unit, _), (n, s) in zip(units, unit_seeds.items())
        },
    }
    extra = {"world": world_record(world)} if world is not None else {}
    return results.write_meta(
        folder, config["seed"], {u.name: unit_record(u, w) for u, w in units}, seeds=seeds, **extra
    )


class RunFolder:
    """The files of a run folder, written beside the loop through the runner's hooks.

    `lock` takes the folder for this process alone (a second run or resume of it is refused);
    `start` writes config.toml and meta.json and opens timeseries.csv with the header `columns`
    (or, resuming at step k0, reopens it after its first k0 rows); `write_block` is the runner's
    `on_block` (the rows of every simulated second, appended whole); `checkpoint` saves the loop's
    state on a signal; `finish` writes summary.json, error.txt and learned.npz however the loop
    ended; `write_results` the learned matrices, the plots and the GIF of a completed run.
    A file that cannot be written (a full disk, a read-only folder) is one HomeoError naming the
    folder. `RunFolder(None)` writes nothing.
    """

    def __init__(self, folder, columns=COLUMNS):
        self.folder = None if folder is None else Path(folder)
        self.columns = tuple(columns)
        self.csv = None
        self._lock = None

    def lock(self):
        """An exclusive lock on the folder while this run writes it (flock on the folder itself,
        released when the process ends): a second `homeo run --resume` of it is refused."""
        if self.folder is None:
            return
        with self.writing("the run folder"):
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise HomeoError(
                f"{self.folder}: another homeo run is writing this run folder; wait for it to end "
                "(or stop it) before resuming"
            ) from None
        self._lock = fd

    def start(self, config, units, noise_ss, unit_seeds, k0=0, world=None):
        """config.toml, meta.json (with the plant FMU of a `world`) and the time series' header
        (a new run) or its first k0 rows."""
        if self.folder is None:
            return
        with self.writing("timeseries.csv"):
            if k0:
                self.csv = results.TimeSeries(self.folder / "timeseries.csv", self.columns, k0)
                return
            self.folder.mkdir(parents=True, exist_ok=True)
            results.write_config(self.folder, to_toml(config))
            write_meta(self.folder, config, units, noise_ss, unit_seeds, world=world)
            self.csv = results.TimeSeries(self.folder / "timeseries.csv", self.columns)

    @contextlib.contextmanager
    def writing(self, what):
        """An OSError while writing `what` becomes one HomeoError naming the folder and the cause."""
        try:
            yield
        except OSError as e:
            raise HomeoError(
                f"{self.folder}: cannot write {what} ({e.strerror or e}); the rows written before are kept"
            ) from None

    @property
    def on_block(self):
        """The runner's `on_block` hook: `write_block`, or None without a folder."""
        return self.write_block if self.csv is not None else None

    def write_block(self, block):
        """Append the rows of `block` to timeseries.csv (17 significant digits), whole or not at all."""
        with self.writing("timeseries.csv"):
            self.csv.write_block(block)

    def checkpoint(self, master, units):
        """The loop's state after its last step (sim.checkpoint), for `homeo run --resume`; the
        previous checkpoint stays until the new one is whole."""
        if self.csv is not None:
            with self.writing(f"the checkpoint (the previous one, if any, is kept in {CHECKPOINT}/)"):
                self.csv.flush()
                # the settings as a resume reads them back from config.toml (paths resolved)
                write_checkpoint(self.folder, master, units, load_config(self.folder / "config.toml"))

    def finish(self, summary, learned, error):
        """summary.json; error.txt when the loop stopped on `error` (removed when a resumed run
        completes); learned.npz as it was when it stopped. A full disk here loses only these."""
        if self.folder is None:
            return
        try:
            results.write_summary(self.folder, summary)
            if error is None:  # a resumed run that completes: the interruption is history
                (self.folder / "error.txt").unlink(missing_ok=True)
                return
            results.write_atomic(self.folder / "error.txt", summary["error"] + "\n")
            self._save_learned(learned)
        except OSError as e:
            if error is None:
                raise HomeoError(f"{self.folder}: cannot write summary.json ({e.strerror or e})") from None
            # the loop's own error is what the user must see; the folder keeps its rows

    def write_results(self, result, plot=None, frames=(), frame_seconds=0.0, resumed=False):
        """After a completed run: learned.npz, `plot(result, folder)` (unless None), hexapod.gif of
        `frames`; a resume's checkpoint goes."""
        if self.folder is None:
            return
        if resumed:
            remove_checkpoint(self.folder)  # used up: the run is complete
        with self.writing("the results (learned.npz, figures, hexapod.gif)"):
            self._save_learned(result.learned)
            if plot is not None:
                plot(result, self.folder)
            if frames:
                write_gif(frames, self.folder / "hexapod.gif", frame_seconds)

    def _save_learned(self, learned):
        if learned:
            np.savez(
                self.folder / "learned.npz",
                **{f"{u}.{k}": v for u, m in learned.items() for k, v in m.items()},
            )

    def close(self):
        if self.csv is not None:
            self.csv.close()
        if self._lock is not None:
            os.close(self._lock)  # releases the lock
            self._lock = None


def run_folder(folder):
    """The run folder a run writes: `folder` (a Path or None), or what `folder()` makes and returns
    (called once the units and the world accepted the configuration)."""
    if callable(folder):
        folder = folder()
    return None if folder is None else Path(folder)


def run_loop(master, units, steps, files, summarise, k0=0, before=None, on_step=None, progress=None):
    """The loop of a run: control steps k0 … steps − 1 of `master` (the rows `before` restored by a
    resume), the run folder `files` (a `RunFolder`) attached through the master's hooks, a progress
    line in simulated seconds. Returns (rows, summary, learned).

    However the loop ends, `summarise(rows, wall, cpu)` gives the summary (wall and CPU seconds of
    the loop's thread, CSV streaming included), completed by `finish_summary` and written by
    `files.finish`, before an exception propagates. On SIGINT/SIGTERM the loop stops at a step
    boundary, `files` writes a checkpoint and `RunInterrupted` is raised. `progress`: True / False
    force the line on / off, None leaves the choice of sim.progress.configure."""
    h = master.h
    lines = contextlib.ExitStack()
    lines.enter_context(progress_lines.forced(progress))
    name = files.folder.name if files.folder else "run"
    line = lines.enter_context(progress_lines.bar(name, total=steps * h, simulated=True))
    rows = np.zeros((steps, len(files.columns)))
    if k0:
        rows[:k0] = before
        line.advance(k0 * h)
    start, cpu_start = time.perf_counter(), time.thread_time()
    error = None

    def checkpoint(master):
        files.checkpoint(master, units)
        return files.folder

    try:
        drive(
            master,
            steps - k0,
            rows[k0:],
            on_step=on_step,
            on_block=files.on_block,
            block=max(1, int(round(1.0 / h))),
            on_signal=checkpoint,
        )
    except BaseException as e:  # a unit fault, Ctrl-C, …: keep what was computed, record why
        error = e
        raise
    finally:
        wall, cpu = time.perf_counter() - start, time.thread_time() - cpu_start
        lines.close()
        done = rows[: k0 + master.completed]
        summary = summarise(done, wall, cpu)
        learned = finish_summary(summary, units, k0, error)
        files.finish(summary, learned, error)
    return done, summary, learned


def run_environment(config, folder=None, progress=None, where=None, resume=None):
    """Run the resolved `config`; write the run folder `folder` (a Path, a function that makes and
    returns it — called only once the units and the master accepted the configuration, so that a
    refused FMU leaves nothing behind — or None for no files) through a `RunFolder`.

    The world is the hexapod, or the plant FMU of `[world] fmu` (sim.world): the same master, loop
    and run folder, with the world's columns, summary and figures (no GIF for a plant).

    Returns a RunResult. If the run stops early (an exception, Ctrl-C), what was computed is kept:
    the rows streamed so far stay in timeseries.csv and summary.json is written with
    `"complete": false` before the exception propagates. On SIGINT/SIGTERM the loop stops at a
    step boundary, a checkpoint is written into the folder and `RunInterrupted` is raised;
    `resume` ("replay" or "snapshot", see sim.checkpoint) continues such a run in `folder`.
    """
    where = where or source_of(config)
    h = config["control_interval"]
    steps = int(round(config["duration"] / h))
    noise_ss, unit_seeds = component_seeds(config)
    out = config["output"]
    has_world = "world" in config
    hexapod_fmu = has_world and is_hexapod_fmu(config["world"]["fmu"])  # the hexapod's rows and summary
    plant = has_world and not hexapod_fmu
    noise_std = (
        config["world"]["sensor_noise"] if plant else 0.0 if hexapod_fmu else config["robot"]["sensor_noise"]
    )
    coupling = config["world"]["coupling"] if has_world else "gauss-seidel"
    want_gif = (
        not has_world and folder is not None and out["gif"]
    )  # a function counts: it will make the folder
    frame_every = max(1, math.ceil(steps / out["gif_frames"])) if want_gif else 0
    gif_size = (out["gif_width"], out["gif_width"] * 3 // 4)

    world, units, files = None, [], RunFolder(None)
    try:
        if has_world:  # a bad plant FMU is named before the units are opened
            world = open_world(config, None, where)
        units = load_units(config, unit_seeds, where)
        if world is None:
            world = open_world(config, lambda: Hexapod(robot_params(config), physics_params(config)), where)
        master = open_master(
            world, units, h, noise_std=noise_std, noise_rng=np.random.default_rng(noise_ss), coupling=coupling
        )
        folder = run_folder(folder)  # everything is accepted: now the run folder may exist
        files = RunFolder(folder, master.columns)
        files.lock()
        k0, before = 0, None
        frames = []
        if resume is not None:

            def render_replayed(i):  # the frames before the interruption: the replayed world is the same
                if frame_every and i % frame_every == 0:
                    frames.append(world.hexapod.render(*gif_size))

            before = restore(
                folder,
                load_checkpoint(folder),
                master,
                units,
                config,
                physics=resume,
                on_replay=render_replayed,
            )
            k0 = before.shape[0]
        files.start(config, units, noise_ss, unit_seeds, k0, world=world if has_world else None)

        render_time = [0.0, 0.0]  # wall, CPU: the GIF frames' rendering, not counted as the loop's

        def on_step(i):
            i += k0
            if frame_every and i % frame_every == 0:
                t_render, c_render = time.perf_counter(), time.thread_time()
                frames.append(world.hexapod.render(*gif_size))
                render_time[0] += time.perf_counter() - t_render
                render_time[1] += time.thread_time() - c_render

        def summarise_run(done, wall, cpu):
            if plant:
                return summarise_plant(config, done, master.columns, wall, steps)
            final = world.final_pose() if hexapod_fmu else (*world.hexapod.pose(), world.hexapod.up_z())
            summary = summarise(config, done, final, wall - render_time[0], steps)
            summary["render_time"] = render_time[0]
            summary["cpu_time"] = (
                cpu - render_time[1]
            )  # CPU time of the loop's thread: robust on a shared machine
            return summary

        done, summary, learned = run_loop(
            master,
            units,
            steps,
            files,
            summarise_run,
            k0,
            before,
            on_step=on_step if frame_every else None,
            progress=progress,
        )
        result = RunResult(
            config=config,
            rows=done,
            summary=summary,
            learned=learned,
            frames=frames,
            folder=folder,
            columns=master.columns,
        )
        plot = (plot_plant_run if plant else _plot_run) if out["plots"] else None
        files.write_results(result, plot, frames, frame_every * h, resumed=resume is not None)
        return result
    finally:
        files.close()
        for unit, _ in units:
            unit.close()
        if world is not None:
            world.close()


def _plot_run(result, folder):
    from sim.plots import plot_run

    return plot_run(result, folder)


def resume_run(folder, progress=None, physics="replay"):
    """`homeo run --resume DIR`: continue the interrupted run in the run folder DIR."""
    folder = Path(folder)
    if not (folder / "config.toml").is_file():
        raise HomeoError(f"{folder}: no config.toml; expected the run folder of an interrupted `homeo run`")
    load_checkpoint(folder)
    where = str(folder / "config.toml")
    return run_environment(
        load_config(folder / "config.toml"), folder, progress=progress, where=where, resume=physics
    )


def write_gif(frames, path, frame_seconds):
    """An animated GIF of `frames` (arrays H × W × 3), shown at the simulated pace (≥ 20 ms/frame)."""
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=max(20, int(round(1000 * frame_seconds))),
        loop=0,
        optimize=False,
    )
    return path


def run(config, out=None, progress=None, where=None, on_start=None):
    """`homeo run`: make a new run folder under `out` (or output.dir), run, return the RunResult.

    `on_start(folder)` is called once the folder exists (the CLI prints it, so that a user who
    stops the run knows where its rows are). The folder is made only after the units (and a plant
    world) were accepted: a refused FMU or parameter leaves nothing behind."""

    def make_folder():
        folder = new_run_folder(config, out)
        if on_start is not None:
            on_start(folder)
        return folder

    return run_environment(config, make_folder, progress=progress, where=where or source_of(config))


__all__ = [
    "RunResult",
    "run",
    "run_environment",
    "resume_run",
    "component_seeds",
    "summarise",
    "write_gif",
    "new_run_folder",
    "HomeoError",
]
