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
    run_and_probe,
    summarise,
    time_to_threshold,
)
from sim.experiments.low_dim import config_dict
from sim.results import write_summary
from sim.sweep import map_tasks


def fig3(config=None, sweep=None):
    """Run `config.seeds` seeds of conditions R and H where `sweep` (a `sim.sweep.Sweep`) says, each
    run's final actor then probed on its own (`sim.experiments.curves.frozen_actor`); returns a
    Fig3Result."""
    if config is None:
        config = Fig3Config.fast() if fast() else Fig3Config()
    config.task.check()
    task = config_dict(config.task)
    tasks = [(task, s, c) for c in ("R", "H") for s in range(config.seeds)]
    labels = [f"{c} seed {s}" for _, s, c in tasks]
    out = map_tasks(run_and_probe, tasks, sweep, labels=labels)  # each final actor probed: stuck or not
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


def _interval(d, fmt="{:.3f}"):
    """'value [low, high]' of an interval dict."""
    return f"{fmt.format(d['value'])} [{fmt.format(d['low'])}, {fmt.format(d['high'])}]"


def _comparison(name, d, fmt="{:.3f}"):
    """One line of `curves.compared`: both conditions, H − R, p and δ."""
    return (
        f"{name}: R {_interval(d['R'], fmt)}, H {_interval(d['H'], fmt)}; H − R {_interval(d['H_minus_R'], fmt)}; "
        f"Mann–Whitney p = {d['mann_whitney_p']:.3g}, Cliff's δ = {d['cliffs_delta']:+.2f}"
    )


def describe_intervals(iv):
    """The lines of the intervals (bootstrap 95 %, Wilson 95 % for counts)."""
    lines = [
        "with 95 % intervals (bootstrap; counts: Wilson):",
        "  " + _comparison("final speed, mean (m/s)", iv["final_speed"]),
        "  " + _comparison("area under the curve, whole run (m)", iv["area"], "{:.0f}"),
        "  " + _comparison("area under the curve after the switch (m)", iv["area_after_switch"], "{:.0f}"),
    ]
    if "threshold" in iv:
        t = iv["threshold"]
        reached = ", ".join(
            f"{c} {t['reached'][c]['count']} [{t['reached'][c]['low']:.1f}, {t['reached'][c]['high']:.1f}]"
            for c in ("R", "H")
        )
        lines += [
            f"  fixed threshold {t['speed']:g} m/s reached within {t['horizon_after_switch']:g} s of the switch "
            f"by {reached} runs",
            "  " + _comparison("  time to it from t = 0, median (s)", t["time_from_start"], "{:.0f}"),
            "  " + _comparison("  time to it from the switch, median (s)", t["time_from_switch"], "{:.0f}"),
        ]
    if "stuck" in iv:
        st = iv["stuck"]
        lines.append(
            "  runs ending stuck: "
            + ", ".join(f"{c} {st[c]['count']} [{st[c]['low']:.1f}, {st[c]['high']:.1f}]" for c in ("R", "H"))
        )
    return lines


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
    lines += describe_intervals(summary["intervals"])
    for c in ("R", "H"):
        for r in ps[c]:
            t0, ts = r["time_to_threshold"], r["time_to_threshold_after_switch"]
            lines.append(
                f"  {c} seed {r['seed']}: final {r['final_speed']:.3f} m/s (dir {r['direction']:+d}), "
                f"threshold at {'never' if t0 is None else f'{t0:.0f} s'}"
                + ("" if c == "R" else f", {'never' if ts is None else f'{ts:.0f} s'} after the switch")
            )
    return "\n".join(lines)
