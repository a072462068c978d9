"""`homeo bench cosim`: the real-time factor of the full co-simulation loop beside the bare physics loop.

Full loop: `sim.run.run_environment` as `homeo run` runs it (hexapod + the environment's units through
FMPy's low-level calls, sensor noise, timeseries.csv streamed to a temporary folder; no plots, no GIF).
Bare loop: a fresh hexapod with the same physics and control rate that reads its sensors and pose and
replays the motor commands the full loop sent — the same trajectory, without units, noise or
recording. Both are timed in one process, alternately, `repeats` times; medians and their ratio are
reported (target: full ≥ 90 % of bare).
"""

import copy
import statistics
import tempfile
import time

import numpy as np

from sim.config import load_config, physics_params, robot_params
from sim.hexapod import Hexapod
from sim.master import bare_loop
from sim.run import run_environment


def bench_cosim(config_path="environment.toml", duration=60.0, repeats=3, overrides=()):
    """Time the loops `repeats` times on `duration` simulated seconds; return a dict of figures.

    full: the master with the units, rows recorded in memory (what `run_environment` does without
    a folder); full_csv: the same streaming timeseries.csv into a run folder; bare: the physics loop
    replaying the full loop's commands. Each repeat runs all three, one after the other.
    """
    config = load_config(config_path, overrides=overrides, duration=duration)
    config = copy.deepcopy(config)
    config["output"].update(plots=False, gif=False)
    h = config["control_interval"]
    full, full_csv, bare, same = [], [], [], True
    for _ in range(repeats):
        result = run_environment(config, folder=None, progress=False)
        sim_time = result.summary["sim_time"]
        full.append(sim_time / result.summary["wall_time"])
        with tempfile.TemporaryDirectory(prefix="homeo_bench_") as tmp:
            with_csv = run_environment(config, folder=tmp, progress=False)
        full_csv.append(sim_time / with_csv.summary["wall_time"])
        same = same and np.array_equal(result.rows, with_csv.rows)
        motors = result.block("y").copy()
        hexapod = Hexapod(robot_params(config), physics_params(config))
        try:
            start = time.perf_counter()
            bare_loop(hexapod, motors, h)
            bare.append(sim_time / (time.perf_counter() - start))
            same = same and np.array_equal(np.asarray(hexapod.trunk_position()),
                                           np.asarray(result.summary["final_position"]))
        finally:
            hexapod.close()
    units = {name: u["fmu"] for name, u in config["units"].items()}
    f, fc, b = statistics.median(full), statistics.median(full_csv), statistics.median(bare)
    return {"duration": duration, "repeats": repeats, "dt": config["physics"]["dt"],
            "solver_iterations": config["physics"]["solver_iterations"], "control_rate": 1.0 / h,
            "units": units, "full_rtf": full, "full_csv_rtf": full_csv, "bare_rtf": bare,
            "full_median": f, "full_csv_median": fc, "bare_median": b,
            "ratio": f / b, "ratio_csv": fc / b, "same_trajectory": same}


def format_cosim(r):
    """The benchmark's figures as a few printed lines."""
    units = ", ".join(f"{k} = {v}" for k, v in r["units"].items())

    def runs(key):
        return ", ".join(f"{v:.1f}" for v in r[key])

    return "\n".join([
        f"co-simulation loop, {r['duration']:g} s simulated, dt {r['dt']:g} s, {r['solver_iterations']} solver "
        f"iterations, {r['control_rate']:g} Hz control, {r['repeats']} repeats, loops interleaved",
        f"units: {units}",
        f"bare physics loop (sensors, pose, servos, physics; the same commands replayed): "
        f"real-time factor {r['bare_median']:.1f}x (runs: {runs('bare_rtf')})",
        f"full loop (hexapod + units + sensor noise + rows in memory): real-time factor "
        f"{r['full_median']:.1f}x (runs: {runs('full_rtf')})",
        f"full loop streaming timeseries.csv as `homeo run` does: real-time factor "
        f"{r['full_csv_median']:.1f}x (runs: {runs('full_csv_rtf')})",
        f"ratio full / bare = {r['ratio']:.3f} ({'meets' if r['ratio'] >= 0.9 else 'misses'} the 0.90 target); "
        f"with the CSV {r['ratio_csv']:.3f}; same trajectory in all loops: {'yes' if r['same_trajectory'] else 'NO'}",
    ])
