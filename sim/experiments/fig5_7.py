"""Seed Figs. 5–7: how the three controllers move a leg and the tripods.

The three controllers, each run for `eval_seconds` on the same robot:

- the designed matrix P (closed loop y = tanh(g·P/ρ(P)·x));
- the 12-DoF homeokinetic controller (the seed's exploration);
- the learned matrix H of the variant (virtual-leg exploration, lag, uncentred r⁺; see fig4).

Fig. 5: one leg's (front right) lift and swing sensors over time. Fig. 6: the same as a trajectory in
the leg's configuration space (swing, lift). Fig. 7: front-right vs middle-left foot horizontal
position (same tripod: in phase in a tripod gait), with front-left (other tripod: anti-phase).
The three figures share one run: `homeo reproduce fig5` writes all three, fig6 and fig7 their own.
"""

from pathlib import Path

import numpy as np

from homeo.linear_controller import closed_loop_matrix
from sim.experiments.correlation import (
    describe_condition,
    designed,
    learn_variant,
    measure,
    run_homeokinetic,
    run_matrix,
    run_virtual_leg,
    streams,
)
from sim.rollout import FEET

LEG = 4  # front right
SHOW = 5.0  # seconds shown in the time plots


def run(cfg):
    """The three runs; returns {"traces": {name: arrays}, "summary": {name: metrics}}."""
    st = streams(cfg.seed)
    explore = run_virtual_leg(cfg, st["virtual_leg"], cfg.explore_seconds)
    H = closed_loop_matrix(learn_variant(explore, cfg)[0], cfg.gain)
    runs = {
        "designed": run_matrix(cfg, designed(cfg), st["closed_designed"], cfg.eval_seconds),
        "homeokinetic": run_homeokinetic(cfg, st["homeokinetic"], cfg.eval_seconds),
        "learned": run_matrix(cfg, H, st["closed_learned"], cfg.eval_seconds),
    }
    traces, summary = {}, {}
    for name, rec in runs.items():
        k0 = int(np.searchsorted(rec.t, rec.t[-1] - SHOW))
        traces[name] = {
            "t": rec.t[k0:],
            "lift": rec.x[k0:, 2 * LEG],
            "swing": rec.x[k0:, 2 * LEG + 1],
            "FR": rec.feet[k0:, FEET.index(4)],
            "ML": rec.feet[k0:, FEET.index(3)],
            "FL": rec.feet[k0:, FEET.index(5)],
        }
        summary[name] = measure(rec, cfg)
    return {"traces": traces, "summary": summary}


def _figure(ncols=3):
    import matplotlib.pyplot as plt

    return plt.subplots(1, ncols, figsize=(14, 3.8))


def plot_fig5(result, out_dir):
    """Front-right lift and swing over the last seconds, one panel per controller."""
    from sim.plots import save_figure

    fig, axes = _figure()
    for ax, (name, tr) in zip(axes, result["traces"].items()):
        ax.plot(tr["t"], tr["lift"], label="lift")
        ax.plot(tr["t"], tr["swing"], label="swing")
        ax.set(
            title=f"{name}: v = {result['summary'][name]['mean_speed']:.2f} m/s",
            xlabel="time (s)",
            ylabel="front-right sensor",
            ylim=(-1.05, 1.05),
        )
        ax.legend(loc="upper right", fontsize=8)
    return save_figure(fig, Path(out_dir) / "fig5_leg_over_time.png", 110)


def plot_fig6(result, out_dir):
    """Front-right (swing, lift) trajectories."""
    from sim.plots import save_figure

    fig, axes = _figure()
    for ax, (name, tr) in zip(axes, result["traces"].items()):
        ax.plot(tr["swing"], tr["lift"], lw=0.8)
        ax.set(title=name, xlabel="swing", ylabel="lift", xlim=(-1.05, 1.05), ylim=(-1.05, 1.05))
        ax.set_aspect("equal")
    return save_figure(fig, Path(out_dir) / "fig6_configuration_space.png", 110)


def plot_fig7(result, out_dir):
    """Front-right vs middle-left (and front-left) foot horizontal positions."""
    from sim.plots import save_figure

    fig, axes = _figure()
    for ax, (name, tr) in zip(axes, result["traces"].items()):
        s = result["summary"][name]
        ax.plot(tr["FR"], tr["ML"], lw=0.8, label=f"ML (corr {s['corr_FR_ML']:+.2f})")
        ax.plot(tr["FR"], tr["FL"], lw=0.8, label=f"FL (corr {s['corr_FR_FL']:+.2f})")
        ax.set(title=name, xlabel="front-right foot x (m, trunk frame)", ylabel="foot x (m, trunk frame)")
        ax.legend(fontsize=8)
    return save_figure(fig, Path(out_dir) / "fig7_tripod_phase.png", 110)


def describe(s):
    """The lines `homeo reproduce fig5` (fig6, fig7) prints: one per closed loop."""
    return "\n".join(
        describe_condition(key, d) + f", corr FR–ML {d['corr_FR_ML']:+.2f}, FR–FL {d['corr_FR_FL']:+.2f}"
        for key, d in s.items()
    )


def plot(result, out_dir):
    """All three figures of the shared run (fig5, fig6, fig7); returns the path of fig5's."""
    path = plot_fig5(result, out_dir)
    plot_fig6(result, out_dir)
    plot_fig7(result, out_dir)
    return path
