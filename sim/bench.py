"""`homeo bench cosim`: the real-time factor of the full co-simulation loop beside the bare physics loop.

Full loop: the master stepping the hexapod and the environment's units (FMPy low-level calls with
preallocated buffers, sensor noise, rows kept in memory). Bare loop: the same physics and control
rate, reading the sensors and the trunk pose and replaying the commands the full loop sent — the same
trajectory, without units, noise or recording. The two alternate every simulated second inside
one process, `repeats` times; medians and their ratio are printed (target: full ≥ 95 % of bare), by
wall clock and by the loop thread's CPU time. `homeo run`'s loop, which also streams
timeseries.csv, is timed beside them.
"""

import copy
import os
import statistics
import tempfile
import time

import numpy as np

from sim import progress
from sim.config import load_config, physics_params, robot_params
from sim.hexapod import Hexapod
from sim.master import COLUMNS, bare_loop
from sim.run import component_seeds, load_units, run_environment
from sim.runner import drive, hexapod_loop

CHUNK = 50  # control steps (1 simulated second) per turn of each loop
TARGET = 0.95  # full / bare by CPU time, paired chunks


def _interleaved(config, chunk_steps=CHUNK, line=None):
    """One full loop and one bare loop over `duration`, alternating every `chunk_steps` control
    steps (the bare loop replays the chunk the full loop just computed), so both see the same
    machine load. Returns (wall, cpu, rows, same, kind): wall and cpu map 'full' and 'bare' to the
    list of seconds spent in each chunk; `same` tells whether both loops ended at the same pose;
    `kind` is how the master's step ran (Master.step_kind).
    `line` (a sim.progress bar in simulated seconds) advances after every pair of chunks, outside
    the timed sections."""
    h = config["control_interval"]
    steps = int(round(config["duration"] / h))
    noise_ss, unit_seeds = component_seeds(config)
    units = load_units(config, unit_seeds, "bench")
    loop = hexapod_loop(
        units,
        h,
        noise_std=config["robot"]["sensor_noise"],
        seed=noise_ss,
        robot=robot_params(config),
        physics=physics_params(config),
    )
    bare_hx = Hexapod(robot_params(config), physics_params(config))
    wall, cpu = {"full": [], "bare": []}, {"full": [], "bare": []}
    rows = np.zeros((steps, len(COLUMNS)))
    try:
        with loop as master:
            full_hx = master.world.hexapod
            kind = master.step_kind
            for a in range(0, steps, chunk_steps):
                b = min(steps, a + chunk_steps)
                with progress.forced(False):  # the bench's own line advances outside the timed parts
                    w, c = time.perf_counter(), time.thread_time()
                    drive(master, b - a, rows[a:b])
                    wall["full"].append(time.perf_counter() - w)
                    cpu["full"].append(time.thread_time() - c)
                motors = rows[a:b, COLUMNS.index("y1") : COLUMNS.index("y12") + 1]
                w, c = time.perf_counter(), time.thread_time()
                bare_loop(bare_hx, motors, h)
                wall["bare"].append(time.perf_counter() - w)
                cpu["bare"].append(time.thread_time() - c)
                if line is not None:
                    line.advance((b - a) * h)
            same = np.array_equal(np.asarray(full_hx.trunk_position()), np.asarray(bare_hx.trunk_position()))
    finally:
        bare_hx.close()
        for unit, _ in units:
            unit.close()
    return wall, cpu, rows, same, kind


def _one_repeat(config, line, wall, cpu, pairs):
    """One repeat of bench_cosim: the interleaved loops, then `homeo run`'s loop with the CSV;
    appends the real-time factors to `wall` and `cpu`, the paired ratios to `pairs`; returns
    whether all loops followed the same trajectory and how the master's step ran."""
    w, c, rows, same_pose, kind = _interleaved(config, line=line)
    sim_time = rows.shape[0] * config["control_interval"]
    for k in ("full", "bare"):
        wall[k].append(sim_time / sum(w[k]))
        cpu[k].append(sim_time / sum(c[k]))
    for clock, d in (("wall", w), ("cpu", c)):
        pairs[clock] += [b / f for f, b in zip(d["full"], d["bare"]) if f > 0]
    line.say("homeo run's loop with the CSV")
    with tempfile.TemporaryDirectory(prefix="homeo_bench_") as tmp:
        with_csv = run_environment(config, folder=tmp, progress=False)
    wall["full_csv"].append(sim_time / with_csv.summary["wall_time"])
    cpu["full_csv"].append(sim_time / with_csv.summary["cpu_time"])
    line.say("the same loop with every unit in a child process")
    isolated = copy.deepcopy(config)
    for u in isolated["units"].values():
        u["isolation"] = "process"
    with tempfile.TemporaryDirectory(prefix="homeo_bench_") as tmp:
        in_child = run_environment(isolated, folder=tmp, progress=False)
    wall["isolated_csv"].append(sim_time / in_child.summary["wall_time"])
    cpu["isolated_csv"].append(sim_time / in_child.summary["cpu_time"])
    same = np.array_equal(rows, with_csv.rows) and np.array_equal(rows, in_child.rows)
    return same_pose and same, kind


def bench_cosim(config_path="environment.toml", duration=60.0, repeats=3, overrides=()):
    """Real-time factors of the full loop and of the bare physics loop, `repeats` times over
    `duration` simulated seconds; return a dict of figures.

    full: the master stepping the hexapod and the environment's units (sensor noise, rows kept in
    memory); bare: the same physics at the same control rate that reads the sensors and pose and
    replays the full loop's commands — the same trajectory, without units, noise or recording. The
    two alternate every simulated second so both see the same machine load. Factors are given by
    wall clock and by the loop thread's CPU time; the headline ratio is the median, over all pairs
    of adjacent one-second chunks, of bare time / full time (robust to load that changes over
    seconds), beside the ratio of the median real-time factors. Also timed: `homeo run`'s loop
    streaming timeseries.csv into a run folder (wall clock and CPU, from its summary), and the same
    with every unit in a child process (sim.isolation, as a foreign FMU runs): by wall clock, the
    cost of one round trip per step; its CPU figure counts this process's thread only.
    """
    config = copy.deepcopy(load_config(config_path, overrides=overrides, duration=duration))
    config["output"].update(plots=False, gif=False)
    keys = ("full", "bare", "full_csv", "isolated_csv")
    wall, cpu = {k: [] for k in keys}, {k: [] for k in keys}
    pairs = {"wall": [], "cpu": []}
    same, kinds = True, set()
    with progress.bar("full and bare loops", total=repeats * duration, simulated=True) as line:
        for _ in range(repeats):
            same_here, kind = _one_repeat(config, line, wall, cpu, pairs)
            same, kinds = same and same_here, kinds | {kind}
    med = {
        clock: {k: statistics.median(v) for k, v in d.items()} for clock, d in (("wall", wall), ("cpu", cpu))
    }
    return {
        "duration": duration,
        "repeats": repeats,
        "dt": config["physics"]["dt"],
        "solver_iterations": config["physics"]["solver_iterations"],
        "control_rate": 1.0 / config["control_interval"],
        "units": {name: u["fmu"] for name, u in config["units"].items()},
        "wall": wall,
        "cpu": cpu,
        "median": med,
        "ratio": {c: med[c]["full"] / med[c]["bare"] for c in med},
        "paired": {
            c: (float(np.median(p)), float(np.percentile(p, 25)), float(np.percentile(p, 75)), len(p))
            for c, p in pairs.items()
        },
        "ratio_csv": {c: med[c]["full_csv"] / med[c]["bare"] for c in med},
        "ratio_isolated": med["wall"]["isolated_csv"] / med["wall"]["full_csv"],
        "load_average": os.getloadavg()[0],
        "cores": os.cpu_count(),
        "same_trajectory": same,
        "master_step": ", ".join(sorted(kinds)),
    }


def format_cosim(r):
    """The benchmark's figures as a few printed lines."""
    units = ", ".join(f"{k} = {v}" for k, v in r["units"].items())
    lines = [
        f"co-simulation loop, {r['duration']:g} s simulated, dt {r['dt']:g} s, {r['solver_iterations']} "
        f"solver iterations, {r['control_rate']:g} Hz control, {r['repeats']} repeats, alternating every 1 s; "
        f"load average {r['load_average']:.1f} on {r['cores']} cores",
        f"units: {units}; the master's step: {r['master_step']}",
    ]
    for clock, label in (("cpu", "by CPU time"), ("wall", "by wall clock")):
        m, runs = r["median"][clock], r[clock]
        lines.append(
            f"real-time factor {label}: bare physics loop {m['bare']:.1f}x, full loop {m['full']:.1f}x, "
            f"homeo run's loop streaming timeseries.csv {m['full_csv']:.1f}x "
            f"(runs: bare {', '.join(f'{v:.0f}' for v in runs['bare'])}; "
            f"full {', '.join(f'{v:.0f}' for v in runs['full'])})"
        )
        lines.append(
            f"  ratio full / bare = {r['ratio'][clock]:.3f} "
            f"({'meets' if r['ratio'][clock] >= TARGET else 'misses'} the {TARGET:.2f} target); "
            f"with the CSV {r['ratio_csv'][clock]:.3f}"
        )
    for clock, label in (("cpu", "CPU time"), ("wall", "wall clock")):
        med, q1, q3, n = r["paired"][clock]
        lines.append(
            f"paired 1-s chunks, {label}: ratio full / bare median {med:.3f} (quartiles {q1:.3f}–{q3:.3f}, "
            f"{n} pairs; {'meets' if med >= TARGET else 'misses'} the {TARGET:.2f} target)"
        )
    h = 1.0 / r["control_rate"]
    bare_us = 1e6 * h / r["median"]["cpu"]["bare"]
    extra_us = bare_us * (1.0 / r["paired"]["cpu"][0] - 1.0)
    lines.append(
        f"per control step (CPU): bare loop {bare_us:.0f} µs, the units and the master add {extra_us:.0f} µs "
        f"(from the paired median)"
    )
    iso = r["median"]["wall"]["isolated_csv"]
    lines.append(
        f"units in a child process (isolation = 'process', as a foreign FMU runs): homeo run's loop "
        f"{iso:.1f}x by wall clock, {r['ratio_isolated']:.3f} of the in-process loop's real-time factor "
        f"(runs: {', '.join(f'{v:.0f}' for v in r['wall']['isolated_csv'])})"
    )
    lines.append(f"same trajectory in all loops: {'yes' if r['same_trajectory'] else 'NO'}")
    return "\n".join(lines)


def _timed_run(name, cfg):
    """(wall seconds, CPU seconds of this process, summary) of one run of experiment `name`."""
    from sim.experiments.registry import experiment

    run = experiment(name).run
    wall, cpu = time.perf_counter(), time.process_time()
    summary = run(cfg)["summary"]
    return time.perf_counter() - wall, time.process_time() - cpu, summary


def bench_experiment(name="fig4", fast=True, seed=0):
    """`homeo bench experiment`: one run of the experiment `name` (a figure of the high-dimensional
    family, fast mode by default) on the FMU backend and one on the numpy backend, in this
    process, one after the other; wall and CPU seconds and the ratios numpy / FMU (> 1: the units
    are faster). Both runs do the same work: the same control steps, physics and recording."""
    from sim.experiments.correlation import make_config

    times = {}
    with progress.bar(f"{name} on the FMUs and on numpy", total=2) as line:
        for backend in ("fmu", "numpy"):
            wall, cpu, _ = _timed_run(name, make_config(fast, seed=seed, backend=backend))
            times[backend] = {"wall": wall, "cpu": cpu}
            line.advance(1)
    return {
        "experiment": name,
        "fast": fast,
        "seed": seed,
        "times": times,
        "ratio": {c: times["numpy"][c] / times["fmu"][c] for c in ("wall", "cpu")},
        "load_average": os.getloadavg()[0],
        "cores": os.cpu_count(),
    }


def format_experiment(r):
    """The experiment benchmark as printed lines."""
    t = r["times"]
    mode = "fast mode" if r["fast"] else "full"
    return "\n".join(
        [
            f"experiment loop: homeo reproduce {r['experiment']} ({mode}, seed {r['seed']}), one run per "
            f"backend; load average {r['load_average']:.1f} on {r['cores']} cores",
            f"  FMU backend {t['fmu']['wall']:.1f} s wall, {t['fmu']['cpu']:.1f} s CPU; numpy backend "
            f"{t['numpy']['wall']:.1f} s wall, {t['numpy']['cpu']:.1f} s CPU",
            f"  ratio numpy / FMU: {r['ratio']['cpu']:.2f} by CPU time, {r['ratio']['wall']:.2f} by wall clock "
            f"({'the FMUs are faster' if r['ratio']['cpu'] > 1 else 'numpy is faster'})",
        ]
    )


# ---------------------------------------------------------------------------------------------
# `homeo bench sweep` (here, not in sim.sweep: the sweep machinery imports no experiment)
# ---------------------------------------------------------------------------------------------


def timed_run_task(task):
    """(CPU seconds of this process, result) of `sim.experiments.low_dim.run_task(task)`."""
    from sim.experiments.low_dim import run_task

    start = time.process_time()
    result = run_task(task)
    return time.process_time() - start, result


def bench_sweep(tasks=8, seconds=40.0, repeats=2):
    """`homeo bench sweep`: throughput of 1 and 2 local workers on the same low-dimensional runs.

    Each task is one run of condition H (`seconds` of simulated time, half of it pre-training).
    The two pool sizes run the same tasks alternately (1, 2, 1, 2, …) `repeats` times in this
    process, so a change of the machine's load hits both; the results must be equal every time.
    Returns the median rates (runs/s), their ratio, the CPU seconds per run in each mode (equal
    when the workers do not slow each other down; on a shared machine the wall-clock ratio also
    depends on how much of the 2 cores other processes take), whether all results matched, and the
    load average.
    """
    from sim.experiments.low_dim import LowDimConfig, config_dict, run_task
    from sim.sweep import LocalPool, warm_up

    task = config_dict(LowDimConfig(duration=seconds, pretrain=seconds / 2))
    work = [(task, seed, "H") for seed in range(int(tasks))]
    load_before = os.getloadavg()
    rates, cpu = {1: [], 2: []}, {1: [], 2: []}
    reference, same = None, True
    for _ in range(int(repeats)):
        for workers in (1, 2):
            with LocalPool(workers) as pool:
                pool.map(warm_up, [run_task.__module__] * (2 * workers))
                start = time.perf_counter()
                timed = pool.map(timed_run_task, work)
                rates[workers].append(len(work) / (time.perf_counter() - start))
            cpu[workers] += [c for c, _ in timed]
            results = [r for _, r in timed]
            if reference is None:
                reference = results
            same = same and all(
                np.array_equal(a.v5, b.v5) and np.array_equal(a.W_A_final, b.W_A_final)
                for a, b in zip(reference, results)
            )
    r1, r2 = statistics.median(rates[1]), statistics.median(rates[2])
    return {
        "tasks": len(work),
        "sim_seconds_per_task": seconds,
        "repeats": int(repeats),
        "rate_1": r1,
        "rate_2": r2,
        "speedup": r2 / r1,
        "identical_results": same,
        "cpu_per_run_1": statistics.median(cpu[1]),
        "cpu_per_run_2": statistics.median(cpu[2]),
        "cpus": os.cpu_count(),
        "load_before": load_before,
        "load_after": os.getloadavg(),
    }


def format_bench_sweep(b):
    return (
        f"sweep: {b['tasks']} runs of {b['sim_seconds_per_task']:g} s simulated (condition H), "
        f"1 and 2 workers alternately, median of {b['repeats']}\n"
        f"  1 worker  {b['rate_1']:.3f} runs/s ({b['cpu_per_run_1']:.2f} CPU s per run)\n"
        f"  2 workers {b['rate_2']:.3f} runs/s ({b['cpu_per_run_2']:.2f} CPU s per run)\n"
        f"  speed-up {b['speedup']:.2f}× (target ≥ 1.7×); results identical: {b['identical_results']}\n"
        f"  {b['cpus']} CPUs; load average before {b['load_before'][0]:.2f}, after {b['load_after'][0]:.2f}"
    )
