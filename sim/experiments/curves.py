"""Learning curves of the low-dimensional task — R (RL from a random actor) against H (after
homeokinetic pre-training) over seeds — their statistics and their figure, shared by seed Fig. 3
(`sim.experiments.fig3`) and the pre-training study (`sim.experiments.pretraining`).

`Fig3Config` and `Fig3Result` hold a sweep; `summarise(result)` computes the statistics (a dict,
written as summary.json); `plot_fig3(result, path)` draws the figure. Definitions (also in
docs/theory/actor_critic.md):

- speed curve: net forward speed over 5 s windows, |Δx| / 5 s, per seed (`v5`);
- final speed: mean |v5| over the last `final` seconds;
- threshold: `threshold_frac` × the mean final speed of R;
- time to threshold: the end t of the first `smooth`-second span [t − smooth, t] whose mean |v5|
  reaches the threshold — counted from t = 0, and counted from the switch to RL (only spans that
  start at or after the switch; for R the switch is t = 0); None if never reached;
- statistics on the final speeds: Mann–Whitney U (two-sided), Cliff's δ = 2U_H/(n_H n_R) − 1 and
  Cohen's d with the pooled standard deviation;
- statistics on the times to threshold from t = 0 (a run that never reaches it counts as the run's
  length): medians, their ratio H / R, Mann–Whitney U (two-sided) and Cliff's δ (negative: H sooner);
- flipped: basis centres the propagation negated, per H seed;
- fixed threshold (`threshold_speed` m/s, when > 0): a speed fixed before the run, independent of the
  seeds compared; the time to it counted from t = 0 (never: the run's length) and from the switch
  (for R the switch is t = 0), on the RL time every run has (duration − the latest switch; never, or
  later: that horizon), and how many runs reach it within that horizon;
- area under the learning curve: ∫|v5| dt over the whole run and over the part after the switch (m);
- stuck: runs whose final actor, driving on its own, moves the leg less than
  `STUCK` on both axes (only when the runs were probed);
- intervals: a bootstrap 95 % percentile interval (BOOTSTRAP resamples, a fixed generator) of each
  condition's mean or median and of the difference H − R; for a count, the Wilson 95 % interval.
"""

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import stats

from sim.experiments.low_dim import LowDimConfig, config_dict, run_task

# Fig. 3's switch: after 300 s of pre-training, half of the seed's 600 s — the pre-training study's
# winner (`homeo reproduce pretraining`, docs/results.md); `--set pretrain=600` is the seed's.
FIG3_PRETRAIN = 300.0


def fig3_task():
    """The low-dimensional task of Fig. 3: LowDimConfig's defaults, the switch at FIG3_PRETRAIN."""
    return LowDimConfig(pretrain=FIG3_PRETRAIN)


@dataclass
class Fig3Config:
    """The sweep: `seeds` seeds × both conditions of the low-dimensional task `task`."""

    seeds: int = 10
    task: LowDimConfig = field(default_factory=fig3_task)
    final: float = 300.0
    smooth: float = 60.0
    threshold_frac: float = 0.9
    threshold_speed: float = 0.0  # a fixed threshold (m/s) for the intervals' time metrics; 0: none

    @classmethod
    def fast(cls, **kw):
        """The whole pipeline in seconds: 2 seeds, 60 s runs with 10 s of pre-training (`pretrain`
        to override; the pre-training study's fast mode switches at 20 s and at 10 s)."""
        task = LowDimConfig(duration=60.0, pretrain=kw.pop("pretrain", 10.0))
        return cls(**{"seeds": 2, "task": task, "final": 20.0, "smooth": 10.0, **kw})


@dataclass
class Fig3Result:
    config: Fig3Config
    runs: dict  # condition → list of RunOutcome, in seed order


# ---------------------------------------------------------------------------------------------
# What a final actor does on its own
# ---------------------------------------------------------------------------------------------

# Leg amplitude (std of the virtual lift and swing) below which the leg is stuck. Set after the first
# 20 final actors were seen (run E's R and H): each moved either ≤ 0.054 on both axes or ≥ 0.21 on
# both; 0.1 lies between.
STUCK = 0.1


def frozen_actor(task_W):
    """What an actor does on its own: task_W = (LowDimConfig as dict, W_A). The numpy rule with
    that actor, no probe, no learning, drives the robot from rest for 20 s; returns speed (m/s, net
    over the last 10 s), amplitude [lift, swing], mean posture [lift, swing], the signed area rate of
    the (swing, lift) path (its sense of rotation) and `stuck` (both amplitudes below STUCK)."""
    from homeo.actor_critic import ActorCritic
    from sim.experiments.low_dim import ACTOR_CRITIC, LowDimConfig, critic_reward
    from sim.master import COLUMNS
    from sim.runner import drive, hexapod_loop
    from sim.units import NumpyUnit
    from sim.wiring import wiring_matrices

    task, W = task_W
    task = LowDimConfig(**task)
    h = task.control_interval
    params = {**ACTOR_CRITIC, **task.actor_critic, "sigma0": 0.0, "eta_A": 0.0, "eta_V": 0.0, "dt": h}
    ac = ActorCritic(2, 2, **params)
    ac.W_A = np.array(W, dtype=float)
    noise = task.joint_noise
    S, _ = wiring_matrices("virtual_leg", 2, 2)
    half = int(round(10.0 / h))
    units = [(NumpyUnit(ac, "actor", reward=critic_reward("speed")), "virtual_leg")]
    loop = hexapod_loop(units, h, noise, 0, robot=task.robot_params(), physics=task.physics_params())
    with loop as master:
        hexapod = master.world.hexapod
        drive(master, half)
        x0 = hexapod.trunk_position()[0]
        rows = drive(master, half)
        x1 = hexapod.trunk_position()[0]
    q = rows[:, COLUMNS.index("q1") : COLUMNS.index("q12") + 1] @ S.T  # (lift, swing), noise-free
    lift, swing = q[:, 0] - q[:, 0].mean(), q[:, 1] - q[:, 1].mean()
    amplitude = q.std(axis=0)
    return {
        "speed": float((x1 - x0) / (half * h)),
        "amplitude": [float(a) for a in amplitude],
        "posture": [float(m) for m in q.mean(axis=0)],
        "sense": float(0.5 * np.mean(swing[:-1] * lift[1:] - swing[1:] * lift[:-1]) / h),
        "stuck": bool(np.all(amplitude < STUCK)),
    }


def run_and_probe(task):
    """`run_task(task)`, its final actor probed on its own (`frozen_actor`, kept as `.frozen`):
    one task of the sweeps of Fig. 3 and of the pre-training study."""
    run = run_task(task)
    run.frozen = frozen_actor((task[0], run.W_A_final))
    return run


# ---------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------


def final_speed(run, seconds):
    """Mean |v5| over the last `seconds` of a run."""
    return float(np.mean(np.abs(run.v5[run.t > run.t[-1] - seconds + 1e-9])))


def time_to_threshold(run, threshold, smooth, window, after=0.0):
    """End time of the first `smooth`-second span starting at or after `after` whose mean |v5| ≥
    threshold, or None."""
    k = int(round(smooth / window))
    speed = np.abs(run.v5)
    mean = np.convolve(speed, np.ones(k) / k, mode="valid")  # span ending at window i + k − 1
    ends = run.t[k - 1 :]
    ok = (mean >= threshold) & (ends - smooth >= after - 1e-9)
    return float(ends[np.argmax(ok)]) if ok.any() else None


def band(matrix, level=0.95):
    """(mean, lower, upper) over seeds (rows): mean ± t_{(1+level)/2, n−1}·sd/√n."""
    matrix = np.asarray(matrix)
    n = matrix.shape[0]
    mean = matrix.mean(axis=0)
    if n < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + level / 2, n - 1) * matrix.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


BOOTSTRAP = 10000  # resamples of every bootstrap interval
BOOTSTRAP_SEED = 0  # their generator's seed: the intervals are as reproducible as the runs


def bootstrap(values, statistic=np.mean, other=None, level=0.95):
    """(statistic, lower, upper): the statistic of `values` (or of `values` minus that of `other`,
    each group resampled on its own) with its bootstrap percentile interval."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    a = np.asarray(values, dtype=float)
    draws = statistic(rng.choice(a, (BOOTSTRAP, a.size)), axis=1)
    point = statistic(a)
    if other is not None:
        b = np.asarray(other, dtype=float)
        draws = draws - statistic(rng.choice(b, (BOOTSTRAP, b.size)), axis=1)
        point = point - statistic(b)
    lo, hi = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    return float(point), float(lo), float(hi)


def wilson(k, n, z=1.959963984540054):
    """(k, lower, upper): the Wilson 95 % score interval of the proportion k / n, as counts of n."""
    if n == 0:
        return k, 0.0, 0.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return k, float(n * (centre - half)), float(n * (centre + half))


def compared(values, statistic=np.mean):
    """Each condition's statistic with its interval, H − R with its interval, Mann–Whitney p and
    Cliff's δ (positive: H larger) of `values` = {"R": [...], "H": [...]}."""
    u = stats.mannwhitneyu(values["H"], values["R"], alternative="two-sided")
    out = {c: dict(zip(("value", "low", "high"), bootstrap(values[c], statistic))) for c in ("R", "H")}
    out["H_minus_R"] = dict(zip(("value", "low", "high"), bootstrap(values["H"], statistic, values["R"])))
    out["mann_whitney_p"] = float(u.pvalue)
    out["cliffs_delta"] = float(2 * u.statistic / (len(values["H"]) * len(values["R"])) - 1)
    return out


def area(run, after=0.0):
    """∫|v5| dt over the windows that end after `after` (m): the area under the learning curve."""
    return float(np.sum(np.abs(run.v5[run.t > after + 1e-9])) * (run.t[1] - run.t[0]))


def intervals(result, fin):
    """The intervals of the comparison (see the module docstring): final speed, area under the
    curve, the fixed threshold's times and how many runs end stuck."""
    cfg = result.config
    runs = result.runs
    out = {
        "final_speed": compared(fin),
        "area": compared({c: [area(r) for r in rs] for c, rs in runs.items()}),
        "area_after_switch": compared({c: [area(r, r.switch_time) for r in rs] for c, rs in runs.items()}),
    }
    if cfg.threshold_speed > 0:
        v, win = cfg.threshold_speed, cfg.task.window
        end = float(cfg.task.duration)
        start = {c: [time_to_threshold(r, v, cfg.smooth, win) for r in rs] for c, rs in runs.items()}
        # from the switch, on the RL time every run has: a time past it counts as never
        horizon = end - max(r.switch_time for rs in runs.values() for r in rs)
        after = {}
        for c, rs in runs.items():
            ts = [time_to_threshold(r, v, cfg.smooth, win, after=r.switch_time) for r in rs]
            after[c] = [horizon if t is None else min(t - r.switch_time, horizon) for r, t in zip(rs, ts)]
        out["threshold"] = {
            "speed": v,
            "horizon_after_switch": horizon,
            "reached": {
                c: dict(zip(("count", "low", "high"), wilson(sum(t < horizon for t in ts), len(ts))))
                for c, ts in after.items()
            },
            "time_from_start": compared(
                {c: [end if t is None else t for t in ts] for c, ts in start.items()}, np.median
            ),
            "time_from_switch": compared(after, np.median),
        }
    probed = [getattr(r, "frozen", None) for rs in runs.values() for r in rs]
    if all(p is not None for p in probed):
        out["stuck"] = {
            c: dict(zip(("count", "low", "high"), wilson(sum(r.frozen["stuck"] for r in rs), len(rs))))
            for c, rs in runs.items()
        }
    return out


def summarise(result):
    """The numbers of the figure as a plain dict (summary.json)."""
    cfg = result.config
    win = cfg.task.window
    fin = {c: [final_speed(r, cfg.final) for r in runs] for c, runs in result.runs.items()}
    threshold = cfg.threshold_frac * float(np.mean(fin["R"]))
    per_seed = {}
    for c, runs in result.runs.items():
        rows = []
        for run, f in zip(runs, fin[c]):
            t0 = time_to_threshold(run, threshold, cfg.smooth, win)
            ts = time_to_threshold(run, threshold, cfg.smooth, win, after=run.switch_time)
            rows.append(
                {
                    "seed": run.seed,
                    "final_speed": f,
                    "direction": int(np.sign(np.sum(run.v5))),
                    "switch_time": run.switch_time,
                    "time_to_threshold": t0,
                    "time_to_threshold_after_switch": None if ts is None else ts - run.switch_time,
                    "flipped_centres": run.flipped if c == "H" else None,
                    "fit_error_at_switch": None if c == "R" else run.fit_error,
                    "tipped_over": bool(np.min(run.up_min) < 0),
                    "resets": list(getattr(run, "resets", ())),
                }
            )
        per_seed[c] = rows
    u = stats.mannwhitneyu(fin["H"], fin["R"], alternative="two-sided")
    nH, nR = len(fin["H"]), len(fin["R"])
    pooled = (
        math.sqrt(((nH - 1) * np.var(fin["H"], ddof=1) + (nR - 1) * np.var(fin["R"], ddof=1)) / (nH + nR - 2))
        if nH + nR > 2
        else math.nan
    )
    never = float(cfg.task.duration)
    times = {
        c: [never if r["time_to_threshold"] is None else r["time_to_threshold"] for r in rows]
        for c, rows in per_seed.items()
    }
    ut = stats.mannwhitneyu(times["H"], times["R"], alternative="two-sided")
    bands = {}
    edges = np.arange(
        0.0, cfg.task.duration + 1e-9, 600.0 if cfg.task.duration >= 1200 else cfg.task.duration / 2
    )
    for c, runs in result.runs.items():
        S = np.abs(np.array([r.v5 for r in runs]))
        t = runs[0].t
        bands[c] = [
            {"from": float(a), "to": float(b), "mean_speed": float(S[:, (t > a) & (t <= b + 1e-9)].mean())}
            for a, b in zip(edges[:-1], edges[1:])
        ]
    return {
        "figure": "seed Fig. 3: actor-critic RL from a random actor (R) vs after homeokinetic pre-training (H)",
        "config": {**{k: v for k, v in asdict(cfg).items() if k != "task"}, "task": config_dict(cfg.task)},
        "threshold": threshold,
        "final_speed_mean": {c: float(np.mean(v)) for c, v in fin.items()},
        "final_speed_median": {c: float(np.median(v)) for c, v in fin.items()},
        "mann_whitney_U_H_vs_R": float(u.statistic),
        "mann_whitney_p": float(u.pvalue),
        "cliffs_delta": float(2 * u.statistic / (nH * nR) - 1),
        "cohens_d": float((np.mean(fin["H"]) - np.mean(fin["R"])) / pooled) if pooled > 0 else None,
        "time_to_threshold_median": {c: float(np.median(v)) for c, v in times.items()},
        "time_to_threshold_ratio_H_R": float(np.median(times["H"]) / np.median(times["R"])),
        "time_mann_whitney_U_H_vs_R": float(ut.statistic),
        "time_mann_whitney_p": float(ut.pvalue),
        "time_cliffs_delta": float(2 * ut.statistic / (nH * nR) - 1),
        "reached_threshold": {
            c: sum(r["time_to_threshold"] is not None for r in rows) for c, rows in per_seed.items()
        },
        "speed_by_period": bands,
        "propagation_flipped_centres": [r["flipped_centres"] for r in per_seed["H"]],
        "resets_after_tipping": {c: [len(r["resets"]) for r in rows] for c, rows in per_seed.items()},
        "intervals": intervals(result, fin),
        "per_seed": per_seed,
    }


# ---------------------------------------------------------------------------------------------
# Figure and files
# ---------------------------------------------------------------------------------------------

COLOURS = {"R": "tab:blue", "H": "tab:red"}
LABELS = {"R": "RL from a random actor (R)", "H": "homeokinetic pre-training, then RL (H)"}


def plot_fig3(result, path, summary=None):
    """Learning curves (mean and 95 % band, thin lines per seed), final speeds, times to threshold."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    summary = summary or summarise(result)
    cfg = result.config
    fig = plt.figure(figsize=(11, 7.5))
    ax = fig.add_subplot(2, 1, 1)
    for c, runs in result.runs.items():
        t = runs[0].t
        S = np.abs(np.array([r.v5 for r in runs]))
        k = max(1, int(round(cfg.smooth / cfg.task.window)))
        smooth = np.array([np.convolve(s, np.ones(k) / k, mode="same") for s in S])
        mean, lo, hi = band(smooth)
        for s in smooth:
            ax.plot(t, s, color=COLOURS[c], lw=0.4, alpha=0.35)
        ax.fill_between(t, lo, hi, color=COLOURS[c], alpha=0.2)
        ax.plot(t, mean, color=COLOURS[c], lw=2, label=LABELS[c])
    switch = np.median([r.switch_time for r in result.runs["H"]])
    ax.axvline(switch, color="k", ls=":", lw=1)
    # at the foot of the line: the legend holds the top left corner, where the switch usually is
    ax.text(switch, 0.03, "  switch to RL (H)", transform=ax.get_xaxis_transform(), va="bottom", fontsize=8)
    ax.axhline(summary["threshold"], color="grey", ls="--", lw=0.8)
    ax.set_ylim(bottom=0.0)
    ax.set(
        xlabel="time (s)",
        ylabel=f"net speed |Δx|/{cfg.task.window:g} s (m/s), {cfg.smooth:g} s mean",
        title=f"Fig. 3: {cfg.seeds} seeds per condition, mean and 95 % band",
    )
    ax.legend(loc="upper left", fontsize=8)

    ax = fig.add_subplot(2, 2, 3)
    for i, c in enumerate(("R", "H")):
        f = [r["final_speed"] for r in summary["per_seed"][c]]
        ax.scatter(np.full(len(f), i) + np.linspace(-0.12, 0.12, len(f)), f, color=COLOURS[c])
        ax.plot([i - 0.25, i + 0.25], [np.mean(f)] * 2, color="k")
    ax.set_xticks([0, 1], ["R", "H"])
    ax.set(
        ylabel=f"final speed, last {cfg.final:g} s (m/s)",
        title=f"Mann–Whitney p = {summary['mann_whitney_p']:.3g}, Cliff's δ = {summary['cliffs_delta']:.2f}",
    )

    ax = fig.add_subplot(2, 2, 4)
    never = cfg.task.duration * 1.05
    for i, (c, key) in enumerate(
        (("R", "time_to_threshold"), ("H", "time_to_threshold"), ("H", "time_to_threshold_after_switch"))
    ):
        vals = [r[key] for r in summary["per_seed"][c]]
        ys = np.full(len(vals), i) + np.linspace(-0.15, 0.15, len(vals))
        got = [(v, y) for v, y in zip(vals, ys) if v is not None]
        miss = [y for v, y in zip(vals, ys) if v is None]
        if got:
            ax.scatter(*zip(*got), color=COLOURS[c])
        if miss:
            ax.scatter([never] * len(miss), miss, marker="x", color=COLOURS[c])
    ax.axvline(cfg.task.duration, color="grey", lw=0.8)
    ax.set_xlim(0.0, never * 1.04)
    ax.set_ylim(-0.5, 2.6)
    ax.text(never, -0.4, "never", ha="center", fontsize=8)
    ax.set_yticks([0, 1, 2], ["R from 0", "H from 0", "H from switch"])
    ax.set(
        xlabel="time to threshold (s)",
        ylabel="condition (× never)",
        title=f"threshold {summary['threshold']:.3f} m/s ({cfg.threshold_frac:.0%} of R's final mean)",
    )
    return save_figure(fig, path, 110)
