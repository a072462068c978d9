"""Seed Fig. 2: what homeokinetic pre-training leaves in the actor and critic of the virtual leg.

One pre-training run: the 2 × 2 Homeokinetic unit drives the virtual leg; two ActorCritic units
observe the same exploration, one learning the value of the toy reward (the virtual leg's lift
sensor, "related to the vertical position of one leg"), one of the walking reward |forward speed|.
Both start from the same random actor (same seed). Four maps over the leg's (swing, lift) plane per
reward: (a) the random initial actor, (b) the homeokinetically learned actor, (c) the value
function V, (d) the propagated actor (kept where V > 0, negated where V < 0; with the actor-critic's
propagate_mode 1 or 2, above or below the mean of V over the centres or over the visited states;
with propagate_mode 3 where the advantage of pre-training (the mean TD error per centre) is negative;
with propagate_opposite 1 reflected about the centre, 2c − u, instead of negated;
`homeo.actor_critic.propagate`).

`fig2(config)` returns a `Fig2Result`; `plot_fig2(result, path)` draws it; `write_fig2` writes
summary.json and fig2.png.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.actor_critic import NGnet, output_function, propagate
from homeo.fast import fast
from sim.experiments.low_dim import (
    LowDimConfig,
    actor_critic_params,
    actor_net,
    as_unit,
    component_seeds,
    config_dict,
    critic_reward,
    homeokinetic_driver,
    learner,
)
from sim.master import COLUMNS
from sim.results import write_summary
from sim.runner import drive, hexapod_loop
from sim.wiring import wiring_matrices

REWARD_TITLES = {"lift": "toy reward r = lift sensor", "speed": "walking reward r = |forward speed|"}


@dataclass
class Fig2Config:
    """Pre-training of `task.pretrain` seconds with seed `seed`; maps on a `grid` × `grid` raster."""

    task: LowDimConfig = field(default_factory=LowDimConfig)
    seed: int = 0
    grid: int = 15
    trail: float = 10.0

    @classmethod
    def fast(cls, **kw):
        return cls(**{"task": LowDimConfig(duration=40.0, pretrain=20.0), **kw})


@dataclass
class Fig2Result:
    config: Fig2Config
    net: NGnet
    maps: dict  # reward → dict(W_init, W_learned, w_V, W_propagated, flipped, flipped_mask, fit_error)
    trail: np.ndarray  # the virtual sensors (lift, swing) over the last `trail` seconds
    C: np.ndarray  # the homeokinetic controller at the end


def fig2(config=None):
    """Run the pre-training once with two observers (toy and walking reward); returns a Fig2Result."""
    if config is None:
        config = Fig2Config.fast() if fast() else Fig2Config()
    task = config.task.check()
    noise_ss, homeo_seed, ac_seed = component_seeds(task.root_seed, config.seed)
    h = task.control_interval
    steps = int(round(task.pretrain / h))
    noise = task.joint_noise
    driver = homeokinetic_driver(task, homeo_seed)
    rewards = {r: critic_reward(r) for r in ("lift", "speed")}
    critics = {
        r: learner(task, ac_seed, 0, reward, "observer", name=f"actor_critic_{r}")
        for r, reward in rewards.items()
    }
    W_init = critics["lift"].W_A.copy()
    units = [(driver, "virtual_leg")]
    units += [
        (as_unit(task, ac, rewards[r], "observer", f"actor_critic_{r}"), "virtual_leg")
        for r, ac in critics.items()
    ]
    net, params = actor_net(task), actor_critic_params(task)
    try:
        loop = hexapod_loop(
            units, h, noise, noise_ss, robot=task.robot_params(), physics=task.physics_params()
        )
        with loop as master:
            rows = drive(master, steps)
        C = driver.read_local("C")
        maps = {r: _critic_map(ac, W_init, net, params) for r, ac in critics.items()}
    finally:
        for unit, _ in units:
            unit.close()
    S, _ = wiring_matrices("virtual_leg", 2, 2)  # the sign-corrected mean over the six legs
    q = rows[-int(round(config.trail / h)) :, COLUMNS.index("q1") : COLUMNS.index("q12") + 1]
    trail = q @ S.T  # noise-free virtual sensors (lift, swing)
    return Fig2Result(config, net, maps, trail, C)


def _critic_map(ac, W_init, net, p):
    """What one observer learned: its actor, critic, the propagated actor (with the ActorCritic
    parameters `p`: propagate_mode, propagate_opposite, u_max, output) and the fit error."""
    W_A, w_V = ac.W_A.copy(), ac.w_V.copy()
    W_prop, flipped = propagate(
        W_A,
        w_V,
        net,
        p["propagate_mode"],
        np.array(ac.visits),
        p["propagate_opposite"],
        p["u_max"],
        p["output"],
        np.array(ac.advantage),
    )
    return {
        "W_init": W_init,
        "W_learned": W_A,
        "w_V": w_V,
        "W_propagated": W_prop,
        "flipped": int(flipped.sum()),
        "flipped_mask": flipped,
        "opposite": "reflected" if p["propagate_opposite"] else "negated",
        "fit_error": float(ac.fit_error),
    }


def summarise(result):
    cfg = result.config
    return {
        "figure": "seed Fig. 2: random, homeokinetically learned, value, propagated actor",
        "config": {"seed": cfg.seed, "grid": cfg.grid, "task": config_dict(cfg.task)},
        "homeokinetic_C": result.C.tolist(),
        "rewards": {
            r: {
                "flipped_centres": m["flipped"],
                "opposite": m["opposite"],
                "of_centres": result.net.K,
                "fit_error": m["fit_error"],
                "V_range": [float(np.min(m["w_V"])), float(np.max(m["w_V"]))],
            }
            for r, m in result.maps.items()
        },
    }


def plot_fig2(result, path):
    """2 rows (toy, walking reward) × 4 maps over the (swing, lift) plane."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    net, g = result.net, result.config.grid
    lo, hi = net.centres.min(), net.centres.max()
    axis = np.linspace(lo, hi, g)
    lift, swing = np.meshgrid(axis, axis, indexing="ij")
    X = np.stack([lift.ravel(), swing.ravel()], axis=1)  # sensor order (lift, swing)
    B = net.basis(X)
    fine = np.linspace(lo, hi, 61)
    fl, fs = np.meshgrid(fine, fine, indexing="ij")
    Bf = net.basis(np.stack([fl.ravel(), fs.ravel()], axis=1))
    fig, axes = plt.subplots(2, 4, figsize=(15, 7.6))
    for row, (r, m) in enumerate(result.maps.items()):
        for col, (key, title) in enumerate(
            (
                ("W_init", "(a) random initial actor"),
                ("W_learned", "(b) homeokinetically learned actor"),
                ("w_V", "(c) value function V"),
                ("W_propagated", "(d) propagated actor"),
            )
        ):
            ax = axes[row, col]
            if key == "w_V":
                V = (Bf @ m["w_V"]).reshape(fl.shape)
                lim = max(abs(V.min()), abs(V.max()), 1e-12)
                im = ax.pcolormesh(fs, fl, V, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
                ax.contour(fs, fl, V, levels=[0.0], colors="k", linewidths=0.8)
                fig.colorbar(im, ax=ax, fraction=0.046)
            else:
                u = output_function(B @ m[key].T, 0)
                ax.quiver(
                    swing,
                    lift,
                    u[:, 1].reshape(swing.shape),
                    u[:, 0].reshape(swing.shape),
                    angles="xy",
                    scale_units="xy",
                    scale=g / (hi - lo) * 0.9,
                    width=0.004,
                )
                if key == "W_learned":
                    ax.plot(result.trail[:, 1], result.trail[:, 0], color="tab:orange", lw=0.6, alpha=0.8)
                if key == "W_propagated":  # the centres `propagate` negated or reflected, in the run's mode
                    neg = np.asarray(m["flipped_mask"], dtype=bool)
                    ax.scatter(
                        net.centres[neg, 1],
                        net.centres[neg, 0],
                        s=12,
                        color="tab:red",
                        label=f"{m['opposite']} ({int(neg.sum())}/{net.K})",
                    )
                    ax.legend(loc="lower right", fontsize=7)
            ax.set(xlim=(lo - 0.15, hi + 0.15), ylim=(lo - 0.15, hi + 0.15), aspect="equal")
            if row == 0:
                ax.set_title(title, fontsize=9)
            if col == 0:
                ax.set_ylabel(f"{REWARD_TITLES[r]}\nlift sensor")
            if row == 1:
                ax.set_xlabel("swing sensor")
    fig.suptitle(
        f"Fig. 2: the virtual leg after {result.config.task.pretrain:g} s of homeokinetic "
        "pre-training (arrows: the actor's command (swing, lift); orange: the last "
        f"{result.config.trail:g} s of the leg's path)",
        fontsize=10,
    )
    return save_figure(fig, path, 100)


def write_fig2(result, folder):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    summary = summarise(result)
    write_summary(folder, summary)
    return summary, plot_fig2(result, folder / "fig2.png")


def describe(summary):
    lines = [f"homeokinetic C at the end: {np.round(summary['homeokinetic_C'], 2).tolist()}"]
    for r, s in summary["rewards"].items():
        lines.append(
            f"  {REWARD_TITLES[r]}: V in [{s['V_range'][0]:.3f}, {s['V_range'][1]:.3f}], "
            f"propagation {s['opposite']} {s['flipped_centres']} of {s['of_centres']} centres, "
            f"fit error {s['fit_error']:.4f}"
        )
    return "\n".join(lines)
