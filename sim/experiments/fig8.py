"""Seed Fig. 8: forward reward over 20 simulated minutes of closed loop, per controller.

Per seed, four conditions of `closed_loop_seconds` each:

- designed: y = tanh(g·P/ρ(P)·x);
- homeokinetic: the 12-DoF homeokinetic controller (the exploration, expected ≈ 0);
- learned: H from the variant (virtual-leg exploration of `explore_seconds`, lag chosen from the
  data, uncentred r⁺; the prototype's fixed lag 10 is also evaluated, for `eval_seconds`);
- printed: H from Eq. 14 as printed, learned on the homeokinetic condition's own record.

The summary gives per condition and seed the mean forward speed with a 95 % interval, the tripod
phase metrics and H's diagnostics; over seeds the medians and the ratio learned / designed (the
goal beyond the paper: ≥ 1 over ≥ 6 exploration seeds at the same gain).
"""

from dataclasses import replace
from pathlib import Path

import numpy as np

from homeo.linear_controller import closed_loop_matrix
from sim.experiments.correlation import (
    PRINTED,
    designed,
    evaluated,
    learn,
    learn_variant,
    matrix_report,
    measure,
    run_homeokinetic,
    run_matrix,
    run_virtual_leg,
    streams,
    variant,
)
from sim.sweep import map_tasks

CONDITIONS = ("designed", "homeokinetic", "learned", "printed")


def _per_second(rec):
    """Forward reward averaged over each simulated second (the plotted curve)."""
    per = int(round(1.0 / rec.h))
    n = len(rec.r) // per
    return rec.r[: n * per].reshape(n, per).mean(axis=1)


def one_seed(cfg):
    """The four conditions for `cfg.seed`: {"curves": {cond: r per second}, "summary": {...}}."""
    st = streams(cfg.seed)
    T = cfg.closed_loop_seconds
    explore = run_virtual_leg(cfg, st["virtual_leg"], cfg.explore_seconds)
    W_learned, lag, table = learn_variant(explore, cfg)
    H_learned = closed_loop_matrix(W_learned, cfg.gain)
    hk = run_homeokinetic(cfg, st["homeokinetic"], T)
    H_printed = closed_loop_matrix(learn(hk, cfg, PRINTED).W_bar, cfg.gain)
    recs = {
        "designed": run_matrix(cfg, designed(cfg), st["closed_designed"], T),
        "homeokinetic": hk,
        "learned": run_matrix(cfg, H_learned, st["closed_learned"], T),
        "printed": run_matrix(cfg, H_printed, st["closed_printed"], T),
    }
    summary = {name: measure(rec, cfg) for name, rec in recs.items()}
    summary["homeokinetic"] = measure(hk, cfg, skip=0.0)
    for name, H in (("designed", designed(cfg)), ("learned", H_learned), ("printed", H_printed)):
        summary[name].update(matrix_report(H, cfg))
    summary["learned"].update(lag=lag, lag_angles={k: v["leading_angle"] for k, v in table.items()})
    if 10 in table:  # the prototype's fixed lag, for comparison (a shorter closed loop)
        summary["fixed_lag_10"] = evaluated(table[10]["W_bar"], cfg, variant(10), st["eval_variant"])[2]
    summary["virtual_leg_exploration"] = measure(explore, cfg, skip=0.0)
    return {"curves": {name: _per_second(rec) for name, rec in recs.items()}, "summary": summary}


def run(cfg, sweep=None):
    """`cfg.seeds` seeds (cfg.seed, cfg.seed + 1, …), one task each, where `sweep` says."""
    cfgs = [replace(cfg, seed=cfg.seed + i) for i in range(cfg.seeds)]
    per_seed = map_tasks(one_seed, cfgs, sweep, labels=[f"seed {c.seed}" for c in cfgs])
    seeds = [c.seed for c in cfgs]
    speeds = {name: [r["summary"][name]["mean_speed"] for r in per_seed] for name in CONDITIONS}
    if all("fixed_lag_10" in r["summary"] for r in per_seed):
        speeds["fixed_lag_10"] = [r["summary"]["fixed_lag_10"]["mean_speed"] for r in per_seed]
    median = {name: float(np.median(v)) for name, v in speeds.items()}
    ratio = median["learned"] / median["designed"] if median["designed"] != 0 else float("nan")
    summary = {
        "seeds": seeds,
        "per_seed": {str(s): r["summary"] for s, r in zip(seeds, per_seed)},
        "speeds": speeds,
        "median_speed": median,
        "learned_over_designed_median": ratio,
        "learned_walks_forward": int(sum(v > 0.1 for v in speeds["learned"])),
        "printed_walks": int(sum(abs(v) > 0.1 for v in speeds["printed"])),
        "seed_ordering_designed_gt_learned_gt_homeokinetic": bool(
            median["designed"] > median["learned"] > abs(median["homeokinetic"])
        ),
    }
    return {"curves": {str(s): r["curves"] for s, r in zip(seeds, per_seed)}, "summary": summary}


def describe(s):
    """The lines `homeo reproduce fig8` prints: medians over seeds and the learned/designed ratio."""
    med = s["median_speed"]
    return "\n".join(
        [
            "  median speed over seeds " + ", ".join(f"{k} {v:+.3f}" for k, v in med.items()),
            f"  learned / designed (median) = {s['learned_over_designed_median']:.2f}; learned walks "
            f"forward in {s['learned_walks_forward']} of {len(s['seeds'])} seeds",
        ]
    )


def plot(result, out_dir):
    """Forward reward (1-s means, smoothed over 10 s) against time, per condition; seeds overlaid."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    fig, ax = plt.subplots(figsize=(10, 4.2))
    colours = {"designed": "C0", "homeokinetic": "C7", "learned": "C3", "printed": "C2"}
    for i, (_seed, curves) in enumerate(result["curves"].items()):
        for name, r in curves.items():
            r = np.asarray(r)
            smooth = np.convolve(r, np.ones(10) / 10, mode="valid") if len(r) >= 10 else r
            ax.plot(
                np.arange(len(smooth)) / 60.0,
                smooth,
                color=colours[name],
                lw=0.8,
                alpha=0.8,
                label=name if i == 0 else None,
            )
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(
        xlabel="time (min)",
        ylabel="forward reward (m/s, 10-s mean)",
        title=f"closed loop, {len(result['curves'])} seed(s)",
    )
    ax.legend()
    return save_figure(fig, Path(out_dir) / "fig8_forward_reward.png", 110)
