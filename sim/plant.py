"""What a run with a plant FMU as the world reports: its summary, figures and printed lines.

The plant world itself (its port convention: outputs are the sensors, inputs the motors, an output
`r` the reward) is `sim.world.PlantWorld`; the run is `sim.run.run_environment`, the same master,
loop and run folder as the hexapod's, with the plant's columns t, x1..xn, y1..ym, r.

`swing_period` measures an oscillating signal's period and `driven_amplitude` a plant FMU's
response to a sinusoidal input: the checks of a plant against its equations (lesson 12).
"""

from pathlib import Path

import numpy as np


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

    from sim.plots import plot_learned, save_figure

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
    return [save_figure(fig, folder / "sensors.png", 100)] + plot_learned(result, folder)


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


def swing_period(t, x):
    """The mean time between the upward zero crossings of `x` sampled at times `t` (each crossing
    interpolated linearly between its two samples); NaN with fewer than two crossings."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    k = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    if len(k) < 2:
        return float("nan")
    crossings = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    return float(np.mean(np.diff(crossings)))


def driven_amplitude(fmu, omega, seconds, h=0.02, input="u", output="phi1"):
    """Step the plant FMU `fmu` from rest for `seconds` with `input` = sin(ω t_k) (ω in rad/s, held
    over each step of `h`, t_k = k·h) and return the largest |`output`| over the second half."""
    from homeo.fmu.session import Session

    steps = int(round(seconds / h))
    session = Session(fmu, h=h)
    values = np.zeros(steps)
    try:
        for k in range(steps):
            session.set(input, np.sin(omega * k * h))
            session.do_step(k * h, h)
            values[k] = session.get(output)
    finally:
        session.close()
    return float(np.max(np.abs(values[steps // 2 :])))
