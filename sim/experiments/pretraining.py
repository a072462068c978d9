"""The pre-training study (`homeo reproduce pretraining`): which switch from homeokinetic
pre-training to RL makes pre-training pay in every seed (seed Fig. 3's low-dimensional task).

Every candidate is one setting of the ActorCritic unit's switch (`homeo.actor_critic`): how the
pre-trained actor is propagated (`propagate_mode`: against V, or mode 3 against the advantage along
the pre-training trajectory; `propagate_opposite`: the flipped commands negated or reflected about
their centres), scaled (`switch_gain`) and how the probe comes in (`switch_ramp`). They change condition H only, so one set of R runs serves them all: the same
seeds, the same sensor noise and the same initial actor per seed as in Fig. 3
(`sim.experiments.low_dim.component_seeds`).

The metrics, per candidate over the seeds:

- Fig. 3's statistics (`sim.experiments.curves.summarise`): the common threshold (90 % of R's final
  mean), how many H seeds reach it, the median time to it from t = 0 (a never counts as the run's
  length), the ratio of the medians H / R, a Mann–Whitney test and Cliff's δ on those times, and the
  final speeds with their test;
- the same counted from the switch (RL's own time);
- the speed after the switch, mean |v5| over the `span` seconds after it, and the drop at the switch:
  that minus the mean over the `span` seconds before it;
- the centres the propagation negated (or reflected), per seed;
- what each run's final actor does on its own (`sim.experiments.curves.frozen_actor`): the actor drives the robot from rest
  for 20 s without probe or learning (the numpy rule); over the last 10 s, the speed, the leg's
  amplitude (standard deviation of the virtual lift and swing) and mean posture, and its sense of
  rotation; amplitude below STUCK (0.1) on both axes counts as "stuck" (a latched posture).

The rule that picks the default from these numbers, and the study's results: docs/results.md,
"The pre-training study".
"""

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from homeo.fast import fast
from sim.experiments.curves import (  # noqa: F401 — frozen_actor, STUCK: the study's probe, shared with fig3
    STUCK,
    Fig3Config,
    Fig3Result,
    frozen_actor,
    plot_fig3,
    run_and_probe,
    summarise,
)
from sim.experiments.low_dim import LowDimConfig, config_dict
from sim.sweep import map_tasks

# name → (what it changes, changes of the task of condition H: under "actor_critic" the ActorCritic
# unit's parameters; "pretrain_scale" multiplies the pre-training time)
CANDIDATES = {
    "printed": (
        "the seed's rule: negate where V < 0, then RL at full probe",
        {"actor_critic": {"propagate_mode": 0}},
    ),
    "mean_V": ("negate where V < its mean over the centres", {"actor_critic": {"propagate_mode": 1}}),
    "visited_V": (
        "negate where V < its mean over the visited states",
        {"actor_critic": {"propagate_mode": 2}},
    ),
    "ramp": ("printed rule, the probe ramped in over 60 s", {"actor_critic": {"switch_ramp": 60.0}}),
    "gain": ("printed rule, the actor's gain × 1.3 at the switch", {"actor_critic": {"switch_gain": 1.3}}),
    # diagnostics (not in the default set): the fitted actor driving without the probe and/or
    # without learning, to see what the switch itself does (run them with duration=720)
    "static": (
        "diagnostic: the fitted actor alone, no probe, no learning",
        {"actor_critic": {"sigma0": 0.0, "eta_A": 0.0}},
    ),
    "static_probe": (
        "diagnostic: the fitted actor with the probe, no learning",
        {"actor_critic": {"eta_A": 0.0}},
    ),
    "static_gain13": (
        "diagnostic: as static, the actor's gain × 1.3",
        {"actor_critic": {"sigma0": 0.0, "eta_A": 0.0, "switch_gain": 1.3}},
    ),
    "static_gain08": (
        "diagnostic: as static, the actor's gain × 0.8",
        {"actor_critic": {"sigma0": 0.0, "eta_A": 0.0, "switch_gain": 0.8}},
    ),
    "early": ("printed rule, the switch after half the pre-training (300 s of 600)", {"pretrain_scale": 0.5}),
    # round 2: the propagation against a baseline, switched at 300 s like `early`; negated (the
    # seed's opposite, −W_A[:, k]) or reflected about the centre (the opposite motion, 2c − u)
    "early_mean_V": (
        "switch at 300 s, negate where V < its mean over the centres",
        {"pretrain_scale": 0.5, "actor_critic": {"propagate_mode": 1}},
    ),
    "early_visited_V": (
        "switch at 300 s, negate where V < its mean over the visited states",
        {"pretrain_scale": 0.5, "actor_critic": {"propagate_mode": 2}},
    ),
    "reflect_mean": (
        "switch at 300 s, reflect (2c − u) where V < its mean over the centres",
        {"pretrain_scale": 0.5, "actor_critic": {"propagate_mode": 1, "propagate_opposite": 1}},
    ),
    "reflect_visited": (
        "switch at 300 s, reflect (2c − u) where V < its mean over the visited states",
        {"pretrain_scale": 0.5, "actor_critic": {"propagate_mode": 2, "propagate_opposite": 1}},
    ),
    # round 3: the advantage along the pre-training trajectory (the mean TD error per centre)
    "early_advantage": (
        "switch at 300 s, negate where the pre-training advantage a < 0",
        {"pretrain_scale": 0.5, "actor_critic": {"propagate_mode": 3}},
    ),
}


@dataclass
class PretrainingConfig:
    """The study: `seeds` seeds of R once and of H for every candidate in `candidates`."""

    seeds: int = 10
    candidates: tuple = ("printed", "mean_V", "visited_V", "ramp", "gain", "early")
    # the study's base is the seed's set-up (600 s of pre-training), whatever Fig. 3's default is
    figure: Fig3Config = field(default_factory=lambda: Fig3Config(task=LowDimConfig(pretrain=600.0)))
    span: float = 60.0

    @classmethod
    def fast(cls, **kw):
        """The pipeline in seconds: 2 seeds, Fig. 3's fast runs switching at 20 s (the base; 'early'
        switches at 10 s, as Fig. 3's fast mode does), two candidates."""
        figure = Fig3Config.fast(pretrain=20.0)
        return cls(**{"seeds": 2, "figure": figure, "span": 10.0, "candidates": ("printed", "early"), **kw})

    def check(self):
        unknown = [c for c in self.candidates if c not in CANDIDATES]
        if unknown:
            raise HomeoError(f"candidates: unknown {unknown}; expected some of {', '.join(CANDIDATES)}")
        if self.seeds < 2:
            raise HomeoError(f"seeds: expected at least 2 seeds, got {self.seeds}")
        return self


def candidate_task(task, name):
    """The low-dimensional task of condition H under candidate `name`."""
    changes = CANDIDATES[name][1]
    return dataclasses.replace(
        task,
        pretrain=task.pretrain * changes.get("pretrain_scale", 1.0),
        actor_critic={**task.actor_critic, **changes.get("actor_critic", {})},
    )


def switch_speeds(run, span):
    """(mean |v5| over the `span` s before the switch, over the `span` s after it), m/s."""
    t, v, s = run.t, np.abs(run.v5), run.switch_time
    before = v[(t > s - span + 1e-9) & (t <= s + 1e-9)]
    after = v[(t > s + 1e-9) & (t <= s + span + 1e-9)]
    return float(np.mean(before)), float(np.mean(after))


def switch_drop(run, span):
    """Mean |v5| over `span` s after the switch minus over `span` s before it (m/s)."""
    before, after = switch_speeds(run, span)
    return after - before


def run(config=None, sweep=None):
    """Run the study, every run and the probe of its final actor one task, where `sweep` (a
    `sim.sweep.Sweep`) says; returns the config and {"R": [RunOutcome], candidate: [RunOutcome], …}."""
    config = (config or (PretrainingConfig.fast() if fast() else PretrainingConfig())).check()
    base = config.figure.task
    tasks = [(config_dict(base), s, "R") for s in range(config.seeds)]
    labels = [f"R seed {s}" for s in range(config.seeds)]
    for name in config.candidates:
        tasks += [(config_dict(candidate_task(base, name)), s, "H") for s in range(config.seeds)]
        labels += [f"H {name} seed {s}" for s in range(config.seeds)]
    out = map_tasks(run_and_probe, tasks, sweep, labels=labels)
    n = config.seeds
    runs = {"R": out[:n], **{c: out[n * (i + 1) : n * (i + 2)] for i, c in enumerate(config.candidates)}}
    return config, runs


def summarise_study(config, runs, folder=None):
    """Per candidate: Fig. 3's summary of R against that candidate's H, plus the drop at the switch;
    with `folder`, each candidate's Fig. 3 (R against that H) is drawn there as fig3_<name>.png."""
    rows = {}
    for name in config.candidates:
        fig = dataclasses.replace(
            config.figure, seeds=config.seeds, task=candidate_task(config.figure.task, name)
        )
        s = summarise(Fig3Result(fig, {"R": runs["R"], "H": runs[name]}))
        after = [r["time_to_threshold_after_switch"] for r in s["per_seed"]["H"]]
        if folder is not None:
            plot_fig3(
                Fig3Result(fig, {"R": runs["R"], "H": runs[name]}), Path(folder) / f"fig3_{name}.png", s
            )
        rows[name] = {
            "what": CANDIDATES[name][0],
            "settings": CANDIDATES[name][1],
            "threshold": s["threshold"],
            "H_reached": s["reached_threshold"]["H"],
            "R_reached": s["reached_threshold"]["R"],
            "time_median": s["time_to_threshold_median"],
            "time_ratio_H_R": s["time_to_threshold_ratio_H_R"],
            "time_p": s["time_mann_whitney_p"],
            "time_cliffs_delta": s["time_cliffs_delta"],
            "H_reached_after_switch": sum(a is not None for a in after),
            "after_switch_median": float(
                np.median([config.figure.task.duration if a is None else a for a in after])
            ),
            "final_mean": s["final_speed_mean"],
            "final_p": s["mann_whitney_p"],
            "final_cliffs_delta": s["cliffs_delta"],
            "speed_after_switch": [switch_speeds(r, config.span)[1] for r in runs[name]],
            "switch_drop": [switch_drop(r, config.span) for r in runs[name]],
            "flipped": s["propagation_flipped_centres"],
            "per_seed": s["per_seed"]["H"],
            "final_actor": [getattr(r, "frozen", None) for r in runs[name]],
            "stuck": sum(bool(getattr(r, "frozen", {}).get("stuck")) for r in runs[name]),
        }
    return {
        "study": "pre-training: how the switch to RL is made",
        "seeds": config.seeds,
        "span": config.span,
        "R_per_seed": [
            r["final_speed"]
            for r in summarise(Fig3Result(config.figure, {"R": runs["R"], "H": runs["R"]}))["per_seed"]["R"]
        ],
        "R_final_actor": [getattr(r, "frozen", None) for r in runs["R"]],
        "R_stuck": sum(bool(getattr(r, "frozen", {}).get("stuck")) for r in runs["R"]),
        "candidates": rows,
    }


def describe(summary):
    """The study's table for the terminal."""
    lines = [
        f"{summary['seeds']} seeds; threshold = 90 % of R's final mean; times from t = 0, never = run length; "
        f"v after = mean |v5| over {summary['span']:g} s after the switch, drop = that − the same before it; "
        f"stuck = final actors whose leg stays in one posture (R: {summary['R_stuck']} of {summary['seeds']})",
        f"{'candidate':16} {'H reached':>9} {'med H':>6} {'med R':>6} {'H/R':>5} {'p(t)':>7} {'δ(t)':>6} "
        f"{'after sw':>8} {'final H':>7} {'final R':>7} {'v after':>7} {'drop':>6} {'stuck':>5}  flipped",
    ]
    for name, c in summary["candidates"].items():
        lines.append(
            f"{name:16} {c['H_reached']:>6}/{summary['seeds']:<2} {c['time_median']['H']:>6.0f} "
            f"{c['time_median']['R']:>6.0f} {c['time_ratio_H_R']:>5.2f} {c['time_p']:>7.2g} "
            f"{c['time_cliffs_delta']:>6.2f} {c['after_switch_median']:>8.0f} {c['final_mean']['H']:>7.3f} "
            f"{c['final_mean']['R']:>7.3f} {np.mean(c['speed_after_switch']):>7.3f} "
            f"{np.mean(c['switch_drop']):>+6.3f} {c['stuck']:>5}  "
            f"{min(c['flipped'])}–{max(c['flipped'])}"
        )
    return "\n".join(lines)
