"""The whole story in one run: exploration → reward-weighted gait matrix → walking in closed loop.

1. The 2 × 2 homeokinetic controller explores on the virtual leg (no reward) for
   `explore_seconds`; the 12-D sensors, motors and forward reward are recorded.
2. The reward-weighted correlation (Eqs. 14–15, uncentred r⁺ of the forward displacement along
   the trunk's heading, the sensors lagged behind the motors by the lag chosen from the data)
   turns the record into W̄ and H = g·W̄ᵀ/ρ(W̄).
3. The hexapod runs in closed loop y = tanh(Hx) for `walk_seconds`, from rest.

The folder gets story.png (W̄, and the trunk's forward position during exploration and walking),
hexapod.gif (the closed-loop walk), summary.json, and as every result folder config.toml (resolved)
and meta.json (versions, the sha256 of every FMU it ran).
"""

import dataclasses
from pathlib import Path

import numpy as np

from homeo.fast import fast as fast_env
from homeo.linear_controller import closed_loop_matrix
from sim.experiment_file import CORRELATION_KEYS
from sim.experiments.correlation import (
    KEYS,
    config_changes,
    experiment_file,
    learn_variant,
    make_config,
    matrix_report,
    measure,
    run_unit,
    run_virtual_leg,
    streams,
    unit_backend,
    unit_fmu,
    walk_verdict,
)
from sim.experiments.reproduce import write_config_and_meta
from sim.results import write_summary

# the units the story runs (sim.backends), recorded in meta.json
UNITS = (("homeokinetic", 2), ("correlation", 12), ("linear_controller", 12))
# The story's experiment file and its keys: correlation.Config's, and walk_seconds
STORY_FILE = Path(__file__).with_name("story.toml")
STORY_KEYS = dataclasses.replace(
    KEYS, experiment={**KEYS.experiment, "walk_seconds": CORRELATION_KEYS["walk_seconds"]}
)


def story_config(fast, seed=None, config=None, settings=()):
    """(`Config`, walk seconds) of the story: story.toml, the experiment file `config`, `seed`,
    then the `--set` strings `settings` (sim.config.read_settings)."""
    from sim.config import read_settings

    found = read_settings((STORY_FILE, config), STORY_KEYS, fast, (("--seed", "seed", seed),), settings)
    walk = found.pop("experiment.walk_seconds", 30.0)
    return make_config(fast, **config_changes(found)), walk


def learn_gait(cfg, st):
    """Steps 1 and 2: the virtual-leg exploration, then W̄ (Eq. 14), the lag chosen and its table,
    and H = g·W̄ᵀ/ρ(W̄) — (explore, W̄, lag, table, H); `st` the seed's streams."""
    explore = run_virtual_leg(cfg, st["virtual_leg"], cfg.explore_seconds)
    W_bar, lag, table = learn_variant(explore, cfg)
    return explore, W_bar, lag, table, closed_loop_matrix(W_bar, cfg.gain)


def gait(seed=0, fast=False, config=None, settings=()):
    """The story's learned gait: (H, its `Config`, walk seconds), settings as `story`'s."""
    cfg, walk = story_config(fast or fast_env(), seed, config, settings)
    return learn_gait(cfg, streams(cfg.seed))[-1], cfg, walk


def story(out, seed=0, fast=False, walk_seconds=None, config=None, settings=()):
    """Run the three steps for `seed`; write the folder `out`; return the summary dict. The
    settings are story.toml's, then those of the experiment file `config`, `seed`, `walk_seconds`
    and the `--set` strings `settings` (`story_config`).

    `fast` (or HOMEO_FAST=1) runs the short version of the same code (seconds, for the tests)."""
    from sim.animation import frames_from_rows, gif_bytes

    cfg, walk = story_config(fast or fast_env(), seed, config, settings)
    seed, walk_seconds = cfg.seed, walk if walk_seconds is None else walk_seconds
    st = streams(seed)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    explore, W_bar, lag, table, H = learn_gait(cfg, st)
    walk = run_unit(
        cfg,
        "linear_controller",
        12,
        {"H": H},
        st["closed_learned"],
        walk_seconds,
        noise=cfg.eval_noise,
        keep_rows=True,
    )
    summary = {
        "seed": seed,
        "explore_seconds": cfg.explore_seconds,
        "walk_seconds": walk_seconds,
        "exploration": measure(explore, cfg, skip=0.0),
        "lag": lag,
        "lag_angles": {k: v["leading_angle"] for k, v in table.items()},
        "H": matrix_report(H, cfg),
        "walk": measure(walk, cfg, skip=min(cfg.eval_skip, walk_seconds / 3)),
    }
    frames, _ = frames_from_rows(walk.rows, count=60)
    (folder / "hexapod.gif").write_bytes(gif_bytes(frames, walk_seconds / len(frames)))
    _plot(explore, walk, W_bar, summary, folder / "story.png")
    write_summary(folder, summary)
    resolved = experiment_file(cfg, UNITS)
    resolved["experiment"]["walk_seconds"] = walk_seconds
    fmus = {(rule, size): unit_fmu(cfg, rule, size) for rule, size in UNITS}
    write_config_and_meta(
        folder,
        "story",
        resolved,
        seed,
        UNITS,
        {(rule, size): unit_backend(cfg, rule, size) for rule, size in UNITS},
        fmus,
    )
    return summary


def _plot(explore, walk, W_bar, s, path):
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    fig, ax = plt.subplots(1, 3, figsize=(15, 4), gridspec_kw={"width_ratios": [2, 1, 1.2]})
    ax[0].plot(explore.t / 60, explore.trunk[:, 0], lw=0.8)
    ax[0].set(
        xlabel="time (min)",
        ylabel="trunk x (m)",
        title=f"1. exploration (virtual leg, no reward): net {s['exploration']['mean_speed']:+.2f} m/s",
    )
    M = np.asarray(W_bar)
    ax[1].imshow(M / np.max(np.abs(M)), cmap="RdBu_r", vmin=-1, vmax=1)
    ax[1].set(
        title=f"2. W̄ (Eq. 14, lag {s['lag']}), ∠λ₁ {s['H']['leading_angle']:.2f} rad",
        xlabel="motor",
        ylabel="sensor",
    )
    ax[2].plot(walk.t, walk.trunk[:, 0], lw=1.0, color="C3")
    ax[2].set(
        xlabel="time (s)",
        ylabel="trunk x (m)",
        title=f"3. closed loop y = tanh(Hx)\n{walk_verdict(s['walk']['mean_speed'])}: "
        f"{s['walk']['mean_speed']:+.2f} m/s",
    )
    save_figure(fig, path, 100)


def describe_story(summary, folder):
    """The lines `make demo` prints about the story."""
    w = summary["walk"]
    return "\n".join(
        [
            f"story: {summary['explore_seconds']:g} s of virtual-leg homeokinesis (net "
            f"{summary['exploration']['mean_speed']:+.2f} m/s) → reward-weighted W̄ (lag {summary['lag']}, "
            f"∠λ₁ {summary['H']['leading_angle']:.2f} rad, tripod signs {summary['H']['tripod_agreement']:.0%}) "
            f"→ closed loop {walk_verdict(w['mean_speed'])} at {w['mean_speed']:+.2f} m/s "
            f"[{w['ci95'][0]:+.2f}, {w['ci95'][1]:+.2f}] (rotation sense of H {summary['H']['rotation_sense']:+.2f}), "
            f"FR–FL foot correlation {w['corr_FR_FL']:+.2f}",
            f"  folder {Path(folder).resolve()}: {', '.join(sorted(p.name for p in Path(folder).iterdir()))}",
        ]
    )


def story_beside(run_folder, seed=0):
    """Run the story into `<runs>/story/<stamp>` next to the run folder `<runs>/<name>/<stamp>`
    (what `make demo` does after the homeokinetic run); return the lines to print."""
    folder = Path(run_folder).parent.parent / "story" / Path(run_folder).name
    return describe_story(story(folder, seed=seed), folder)
