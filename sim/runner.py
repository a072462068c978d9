"""The one runner: every way of running builds its master here and drives it through one loop.

`open_master(world, units, h, …)` is the one place a `sim.master.Master` is made; `hexapod_loop(…)`
does it on a fresh hexapod (closed on exit); `open_world(config, …)` makes a resolved environment's
world (the hexapod, or its plant FMU, in a child process when it is foreign). `drive(master, steps, …)` is the one loop over control
steps, with its hooks: the rows it fills, `on_step(i)` after every step, `on_block(rows)` with every
block of new rows (the CSV writer), `on_window(i)` after every `window` steps (learning curves; it
may restart the master, `Master.restart`), `should_stop()` before every step, SIGINT/SIGTERM
(`on_signal(master)` writes a checkpoint, then `RunInterrupted`), and the progress line in simulated
seconds (sim.progress). `homeo run`, the experiments, the story, the soak, the benches, the explorer
and the animation all run through it.
"""

from contextlib import contextmanager

import numpy as np

from homeo.errors import HomeoError
from sim import progress
from sim.checkpoint import RunInterrupted, StopSignals
from sim.hexapod import Hexapod, PhysicsParams, RobotParams
from sim.hexapod_fmu import is_hexapod_fmu, world_parameters
from sim.isolation import IsolatedWorld, isolated
from sim.master import Master
from sim.world import HexapodFmuWorld, HexapodWorld, PlantWorld


def open_master(
    world, units, h, noise_std=0.0, noise_rng=None, t0=0.0, coupling="gauss-seidel", compiled=True
):
    """The master of `world` (sim.world) and `units` ((unit, wiring) pairs) every `h` seconds from
    t0, with Gaussian sensor noise of std `noise_std` from the numpy Generator `noise_rng`."""
    return Master(world, units, h, noise_std, noise_rng, t0=t0, coupling=coupling, compiled=compiled)


@contextmanager
def hexapod_loop(
    units,
    h,
    noise_std=0.0,
    seed=None,
    reward="forward_x",
    robot=RobotParams(),
    physics=PhysicsParams(),
    t0=0.0,
    compiled=True,
    contact=False,
):
    """A master on a fresh hexapod of `robot` and `physics`, paying `reward` (sim.world), its sensor
    noise seeded by `seed` (an int or a SeedSequence), with the feet's contact sensors when
    `contact` (`sim.world.HexapodWorld`); the hexapod is closed on exit. The hexapod itself is
    `master.world.hexapod`."""
    with Hexapod(robot, physics) as hexapod:
        world = HexapodWorld(hexapod, reward, contact)
        rng = np.random.default_rng(seed)
        yield open_master(world, units, h, noise_std, rng, t0=t0, compiled=compiled)


def drive(
    master,
    steps,
    rows=None,
    on_step=None,
    on_block=None,
    block=50,
    window=None,
    on_window=None,
    should_stop=None,
    on_signal=None,
):
    """Run `steps` control steps of `master` into `rows` (allocated if None; len(master.columns)
    columns); return rows.

    `master.completed` counts the rows filled (also when the loop stops early). Hooks:
    `on_step(i)` after step i; `on_block(rows_slice)` with every `block` new rows and the remainder
    at the end; `on_window(i)` after every `window` steps (i: steps done; it may `master.restart`);
    `should_stop()` before every step (true: the loop ends there). With `on_signal`, SIGINT and
    SIGTERM stop the loop at a step boundary: `on_signal(master)` is called (it writes a
    checkpoint and returns the run folder, or None) and `RunInterrupted` raised, unless the signal
    came after the last step. The
    simulated time is reported to `sim.progress` once per simulated second when progress is shown.
    """
    if rows is None:
        rows = np.zeros((steps, len(master.columns)))
    master.completed = 0
    if on_signal is None:
        _loop(master, steps, rows, on_step, on_block, block, window, on_window, should_stop)
        return rows
    with StopSignals() as stop:

        def stop_now():
            return stop.requested() or (should_stop is not None and should_stop())

        _loop(master, steps, rows, on_step, on_block, block, window, on_window, stop_now)
    if stop.signum is not None and master.completed < steps:  # a signal after the last step changes nothing
        folder = on_signal(master)
        raise RunInterrupted(stop.signum, master.k, master.t0 + master.k * master.h, folder)
    return rows


def _loop(master, steps, rows, on_step, on_block, block, window, on_window, should_stop):
    """The control steps of `drive`, with its hooks."""
    start = 0
    report = progress.loop(master.label(), master.t0 + master.k * master.h, steps * master.h)
    every = master.check_every  # control steps per simulated second
    try:
        for i in range(steps):
            if should_stop is not None and should_stop():
                break
            master.step(rows[i])
            master.completed = i + 1
            if on_step is not None:
                on_step(i)
            if on_block is not None and master.completed - start >= block:
                on_block(rows[start : master.completed])
                start = master.completed
            if on_window is not None and master.completed % window == 0:
                on_window(master.completed)
            if report is not None and master.completed % every == 0:
                report.at(master.completed * master.h, master.t0 + master.k * master.h)
    finally:
        if on_block is not None and start < master.completed:
            on_block(rows[start : master.completed])
        if report is not None:
            report.close()


def open_world(config, hexapod_factory, where="environment.toml"):
    """The world of a resolved environment: its `[world] fmu` plant (in a child process when its
    `isolation` says so, sim.isolation), or the hexapod that `hexapod_factory()` builds, paying
    `task.reward` (forward_x when the config has no task)."""
    if "world" in config:
        w = config["world"]
        if is_hexapod_fmu(w["fmu"]):
            if w.get("isolation", "auto") == "process":
                raise HomeoError(
                    f"{where}: world.isolation: the hexapod FMU runs in this process ('auto' or 'none')"
                )
            return HexapodFmuWorld(w["fmu"], world_parameters(config, where), where=where)
        if isolated(w["fmu"], w.get("isolation", "auto")):
            return IsolatedWorld(w["fmu"], w["parameters"], where=where, timeout=w.get("timeout", 10.0))
        return PlantWorld(w["fmu"], w["parameters"], where=where)
    reward = config.get("task", {}).get("reward", "forward_x")
    hexapod = hexapod_factory()
    try:
        return HexapodWorld(hexapod, reward)
    except Exception:
        hexapod.close()
        raise
