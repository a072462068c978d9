"""Figures of a run, drawn from a `RunResult` alone (a notebook can re-plot without re-running)."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from sim.hexapod import LEG_NAMES, N_LEGS, lift_index, swing_index


def save_figure(fig, path, dpi):
    """Lay `fig` out tightly, write it to `path` at `dpi` and close it; returns `path`."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_reward(result, ax):
    """Reward r (forward trunk speed over each control interval) and its 1 s running mean."""
    t, r = result.column("t"), result.column("r")
    h = result.config["control_interval"]
    w = max(1, int(round(1.0 / h)))
    ax.plot(t, r, lw=0.3, color="0.7", label="r per control step")
    if len(r) >= w:
        ax.plot(t[w - 1 :], np.convolve(r, np.ones(w) / w, mode="valid"), lw=1.2, label="1 s mean")
    ax.axhline(
        result.summary["mean_speed"],
        color="k",
        ls="--",
        lw=0.8,
        label=f"mean speed {result.summary['mean_speed']:.3f} m/s",
    )
    ax.set(xlabel="time (s)", ylabel="forward speed (m/s)", title="reward")
    ax.legend(loc="upper right", fontsize=8)


def plot_legs(result, fig, seconds=10.0):
    """Lift and swing of every leg over the last `seconds`, and lift against swing (the cycle)."""
    q, t = result.block("q"), result.column("t")
    h = result.config["control_interval"]
    sel = slice(max(0, len(t) - int(round(seconds / h))), None)
    axes = fig.subplots(2, N_LEGS, sharex="row", sharey="row")
    for leg in range(N_LEGS):
        a, b = axes[0, leg], axes[1, leg]
        a.plot(t[sel], q[sel, lift_index(leg)], lw=0.8, label="lift")
        a.plot(t[sel], q[sel, swing_index(leg)], lw=0.8, label="swing")
        a.set_title(f"leg {leg} {LEG_NAMES[leg]}", fontsize=9)
        a.set_xlabel("time (s)", fontsize=8)
        b.plot(q[sel, swing_index(leg)], q[sel, lift_index(leg)], lw=0.5)
        b.set(xlim=(-1.05, 1.05), ylim=(-1.05, 1.05))
        b.set_xlabel("swing", fontsize=8)
    axes[0, 0].set_ylabel("normalised angle")
    axes[1, 0].set_ylabel("lift")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    s = result.summary
    fig.suptitle(
        f"joint angles, last {seconds:g} s — PC1 share {s.get('pc1_share', 0):.2f}, "
        f"tripod index {s.get('tripod_index', 0):.2f}, dominant {s.get('dominant_frequency', 0):.2f} Hz",
        fontsize=10,
    )


def plot_matrix(C, ax, title):
    """A learned matrix as a colour image (motor i down, sensor j across)."""
    lim = max(1e-9, float(np.max(np.abs(C))))
    im = ax.imshow(np.atleast_2d(C), cmap="RdBu_r", vmin=-lim, vmax=lim)
    ax.set(title=title, xlabel="sensor j", ylabel="motor i")
    ax.figure.colorbar(im, ax=ax)


def plot_learned(result, folder):
    """C_<unit>.png for every unit whose learned C the run read at its end; returns the paths."""
    paths = []
    for name, mats in result.learned.items():
        if "C" in mats:
            fig, ax = plt.subplots(figsize=(5.2, 4.4))
            plot_matrix(mats["C"], ax, f"learned C of unit {name!r} at the end")
            paths.append(save_figure(fig, folder / f"C_{name}.png", 100))
    return paths


def plot_run(result, folder):
    """Write reward.png, legs.png and C_<unit>.png (for units that expose C) into `folder`."""
    folder = Path(folder)
    paths = []
    fig, ax = plt.subplots(figsize=(9, 3.5))
    plot_reward(result, ax)
    paths.append(save_figure(fig, folder / "reward.png", 100))

    fig = plt.figure(figsize=(15, 5.5))
    plot_legs(result, fig)
    paths.append(folder / "legs.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    return paths + plot_learned(result, folder)
