"""Seed Fig. 3: learning curves of actor-critic RL from a random actor (R) and after homeokinetic
pre-training (H), on the same time axis, over several seeds.

`fig3(config, sweep)` runs the sweep (`sim.sweep.map_tasks`: here, on local processes or on Dask)
and returns a `Fig3Result`; `write_fig3(result, folder)` writes the
statistics (summary.json) and the figure; `describe(summary)` gives the lines to print. The
statistics and the figure are `sim.experiments.curves` (their definitions are there).
"""

from pathlib import Path

import numpy as np

from homeo.fast import fast
from sim.experiments.curves import (  # noqa: F401 — re-exported: the figure's API in one place
    Fig3Config,
    Fig3Result,
    band,
    final_speed,
    plot_fig3,
    summarise,
    time_to_threshold,
)
from sim.experiments.low_dim import config_dict, run_task
from sim.results import write_summary
from sim.sweep import map_tasks


def fig3(config=None, sweep=None):
    """Run `config.seeds` seeds of conditions R and H where `sweep` (a `sim.sweep.Sweep`) says;
    returns a Fig3Result."""
    if config is None:
        config = Fig3Config.fast() if fast() else Fig3Config()
    config.task.check()
    task = config_dict(config.task)
    tasks = [(task, s, c) for c in ("R", "H") for s in range(config.seeds)]
    labels = [f"{c} seed {s}" for _, s, c in tasks]
    out = map_tasks(run_task, tasks, sweep, labels=labels)
    n = config.seeds
    return Fig3Result(config, {"R": out[:n], "H": out[n:]})


def write_fig3(result, folder):
    """summary.json and fig3.png into `folder`; returns (summary, figure path)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    summary = summarise(result)
    write_summary(folder, summary)
    np.savez_compressed(
        folder / "curves.npz",
        t=result.runs["R"][0].t,
        **{f"v5_{c}": np.array([r.v5 for r in runs]) for c, runs in result.runs.items()},
    )
    return summary, plot_fig3(result, folder / "fig3.png", summary)


def describe(summary):
    """A few lines for the terminal."""
    fm, ps = summary["final_speed_mean"], summary["per_seed"]
    lines = [
        f"final speed (mean |v5|, m/s): R {fm['R']:.3f}, H {fm['H']:.3f}; "
        f"Mann–Whitney U = {summary['mann_whitney_U_H_vs_R']:g}, p = {summary['mann_whitney_p']:.3g}; "
        f"Cliff's δ = {summary['cliffs_delta']:.2f}",
        f"threshold {summary['threshold']:.3f} m/s reached by R {summary['reached_threshold']['R']}/{len(ps['R'])}, "
        f"H {summary['reached_threshold']['H']}/{len(ps['H'])}",
        f"time to threshold from t = 0 (never = {summary['config']['task']['duration']:g} s): median "
        f"R {summary['time_to_threshold_median']['R']:.0f} s, H {summary['time_to_threshold_median']['H']:.0f} s "
        f"(H / R {summary['time_to_threshold_ratio_H_R']:.2f}); Mann–Whitney p = {summary['time_mann_whitney_p']:.3g}, "
        f"Cliff's δ = {summary['time_cliffs_delta']:.2f}",
        f"propagation flipped centres per H seed: {summary['propagation_flipped_centres']}",
        f"robot put back after tipping (per seed): R {summary['resets_after_tipping']['R']}, "
        f"H {summary['resets_after_tipping']['H']}",
    ]
    for c in ("R", "H"):
        for r in ps[c]:
            t0, ts = r["time_to_threshold"], r["time_to_threshold_after_switch"]
            lines.append(
                f"  {c} seed {r['seed']}: final {r['final_speed']:.3f} m/s (dir {r['direction']:+d}), "
                f"threshold at {'never' if t0 is None else f'{t0:.0f} s'}"
                + ("" if c == "R" else f", {'never' if ts is None else f'{ts:.0f} s'} after the switch")
            )
    return "\n".join(lines)
