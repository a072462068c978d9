"""The exploration study (`homeo reproduce exploration`): which 12-DoF exploration is coordinated,
and does Eq. 14 turn it into a gait — without the virtual leg, without a hand-imposed tripod.

Every candidate (`CANDIDATES`: an exploration rule with its parameters, on a robot) explores on all
12 joints (wiring 'direct') per seed, from the same root streams (`sim.experiments.correlation.streams`).
`one_task` measures the exploration's coordination (`coordination_report`, `per_minute`,
`phase_report`; the metrics in `sim.metrics`), learns Eq. 14's W̄ from it (`learned_table`; seed
Eqs. 13–15 in `homeo.correlation`) and runs H = g·W̄ᵀ/ρ(W̄) in closed loop against the designed
matrix P (`walk_report`, `verdict`). The thresholds and the study's results: docs/results.md,
"Coherent 12-DoF exploration".
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.correlation import leading_angle
from homeo.linear_controller import closed_loop_matrix
from sim.backends import RULES, make_unit
from sim.experiments.correlation import (
    WALKS,
    candidate_sweep,
    config_unit,
    designed,
    learn,
    matrix_report,
    measure,
    named_candidates,
    rollout_world,
    streams,
    unit_backend,
    variant,
)
from sim.master import _Q
from sim.metrics import (
    dominant_frequency,
    leg_cycle_sense,
    mean_phase_locking,
    pc1_share,
    phase_locking,
    tripod_index,
)
from sim.rollout import rollout


@dataclass(frozen=True)
class Candidate:
    """One exploration: `rule` ('homeokinetic', 'homeokinetic_legs', 'dep' or 'sox') with `params`, sensor noise `noise`
    (None: the config's hk_noise), on the config's robot with the changes `robot`."""

    key: str
    label: str
    rule: str
    params: dict = field(default_factory=dict)
    robot: dict = field(default_factory=dict)
    noise: float = None


# LpzRobots' hexapod: its velocity servo (damp 0) and spring knees, at this robot's torque cap of 3 N·m
# (at its own coxaPower of 1 N·m the designed matrix does not walk: docs/results.md).
LPZ_HEXAPOD = {"servo": "lpz", "max_torque": 3.0, "servo_damp": 0.0, "knee": "spring"}
# PD gains: the pair on which the designed matrix walks best (docs/results.md)
PD = {"servo": "pd", "servo_kp": 8.0, "servo_kd": 0.2}
# DEP's gains, tuned off the study's seeds (docs/results.md)
DEP_PARAMS = {"kappa": 1.4, "urate": 0.05, "norm": 1, "timedist": 2}
CANDIDATES = (
    Candidate("hk_stiff", "homeokinesis, stiff position servo (make demo)", "homeokinetic"),
    Candidate("hk_spring", "homeokinesis, spring knees", "homeokinetic", robot={"knee": "spring"}),
    Candidate("hk_lpz", "homeokinesis, LpzRobots servo + spring knees", "homeokinetic", robot=LPZ_HEXAPOD),
    Candidate("hk_pd", "homeokinesis, PD torque servo", "homeokinetic", robot=PD),
    Candidate("dep_stiff", "DEP, stiff position servo", "dep", DEP_PARAMS, noise=0.02),
    Candidate("dep_lpz", "DEP, LpzRobots servo + spring knees", "dep", DEP_PARAMS, LPZ_HEXAPOD, 0.02),
    Candidate("dep_pd", "DEP, PD torque servo", "dep", DEP_PARAMS, PD, 0.02),
    # LpzRobots' hexapod at its own coxaPower of 1 N·m, where P does not walk (the weak-robot rule)
    Candidate(
        "dep_lpz_1nm",
        "DEP, LpzRobots servo at its own 1 N·m",
        "dep",
        DEP_PARAMS,
        {**LPZ_HEXAPOD, "max_torque": 1.0},
        0.02,
    ),
)
# Homeokinesis per leg (homeo.homeokinetic_legs): ε_C 0.2 and sensor noise 0.05, tuned off the study's
# seeds (docs/results.md).
LEGS_PARAMS = {"eps_C": 0.2}
CANDIDATES += (
    Candidate(
        "hk_legs_stiff",
        "homeokinesis per leg, stiff position servo",
        "homeokinetic_legs",
        LEGS_PARAMS,
        noise=0.05,
    ),
    Candidate(
        "hk_legs_pd", "homeokinesis per leg, PD torque servo", "homeokinetic_legs", LEGS_PARAMS, PD, 0.05
    ),
    # |C_ij| ≤ 4 after each step: an unbounded C_l can grow until the leg latches (docs/results.md)
    Candidate(
        "hk_legs_pd_cmax",
        "homeokinesis per leg, PD torque servo, |C_ij| ≤ 4",
        "homeokinetic_legs",
        {**LEGS_PARAMS, "C_max": 4.0},
        PD,
        0.05,
    ),
)
# The Sox rule (homeo.sox: the extended world model x ≈ Ay + Sx + b, the error in sensor space) at
# LpzRobots' defaults (ε_C = ε_A = ε_S 0.1, sensor noise 0.05), untuned.
CANDIDATES += (
    Candidate("sox_stiff", "Sox, stiff position servo", "sox", noise=0.05),
    Candidate("sox_lpz", "Sox, LpzRobots servo + spring knees", "sox", robot=LPZ_HEXAPOD, noise=0.05),
    Candidate("sox_pd", "Sox, PD torque servo", "sox", robot=PD, noise=0.05),
)
BY_KEY = {c.key: c for c in CANDIDATES}
COORDINATED_TRIPOD, COORDINATED_PC1 = 1.0, 0.3  # the study's thresholds
WALK_RATIO = 0.5  # of the designed matrix's heading speed
MINUTE = 60.0  # s: the slices of the per-minute coordination
ENOUGH = 4  # seeds of 6


def selected(cfg):
    """The candidates `cfg.candidates` names (comma-separated keys; "" = all)."""
    return named_candidates(cfg.candidates, CANDIDATES)


# ---------------------------------------------------------------------------------------------
# Runs
# ---------------------------------------------------------------------------------------------


def explore(cfg, cand, seed):
    """The candidate's exploration for `explore_seconds` (heading reward, the master's rows kept),
    on the config's robot with the candidate's changes and the config's physics."""
    if cand.rule == "homeokinetic":
        unit = config_unit(cfg, "homeokinetic", 12, cand.params)
    elif RULES[cand.rule][1]:  # a unit is built for the rule (homeokinetic_legs): the 12-DoF unit's backend
        unit = make_unit(cand.rule, 12, 12, cand.params, unit_backend(cfg, "homeokinetic", 12))
    else:
        unit = make_unit(cand.rule, 12, 12, cand.params, "numpy")  # DEP, Sox: no unit yet, the numpy rule
    noise = cfg.hk_noise if cand.noise is None else cand.noise
    try:
        return rollout(
            unit,
            cfg.explore_seconds,
            seed,
            noise=noise,
            reward="heading",
            keep_rows=True,
            **rollout_world(cfg, noise, cand.robot),
        )
    finally:
        unit.close()


def closed_loop(cfg, H, robot, seed):
    """y = tanh(Hx) for `eval_seconds` from rest, heading reward, on the config's robot with the
    changes `robot` (a dict): the record."""
    unit = config_unit(cfg, "linear_controller", 12, {"H": H})
    try:
        return rollout(
            unit,
            cfg.eval_seconds,
            seed,
            noise=cfg.eval_noise,
            reward="heading",
            **rollout_world(cfg, cfg.eval_noise, robot),
        )
    finally:
        unit.close()


def walk_report(cfg, rec):
    """measure() (world-x speed, tripod phases, upright) plus the mean heading speed after the skip."""
    k0 = int(np.searchsorted(rec.t, cfg.eval_skip))
    return {**measure(rec, cfg), "heading_speed": float(np.mean(rec.r[k0:])) if k0 < len(rec.r) else 0.0}


def shifted_joints(q, rng):
    """q with every column circularly shifted by its own uniform random offset: each joint keeps
    its spectrum and variance, the joints lose their relation."""
    shifts = rng.integers(0, len(q), size=q.shape[1])
    return np.column_stack([np.roll(q[:, j], s) for j, s in enumerate(shifts)])


def shifted_pc1(q, rng, repeats=5):
    """The independent-joint baseline: the mean PC1 share of `shifted_joints(q)` over `repeats` draws."""
    return float(np.mean([pc1_share(shifted_joints(q, rng)) for _ in range(repeats)]))


def coordination_report(rec, rng):
    """The exploration's coordination over the last half of the record, from the noise-free
    normalised joint angles: PC1 share against two independent-joint baselines (1/12, and
    `shifted_pc1` of the same angles), tripod index, dominant frequency, per-leg cycle sense, the
    speed along the heading and net along world x. *Coordinated*: tripod index ≥ COORDINATED_TRIPOD
    or PC1 share ≥ COORDINATED_PC1."""
    q = rec.rows[len(rec.rows) // 2 :, _Q]
    half = len(rec.r) // 2
    tripod, pc1 = tripod_index(q), pc1_share(q)
    return {
        "pc1_share": pc1,
        "pc1_independent_1_over_12": 1.0 / 12.0,
        "pc1_shifted_baseline": shifted_pc1(q, rng),
        "tripod_index": tripod,
        "dominant_frequency": dominant_frequency(q, rec.h),
        "leg_cycle_sense": leg_cycle_sense(q),
        "joint_std": float(q.std(axis=0).mean()),
        "heading_speed": float(np.mean(rec.r[half:])),
        "net_speed_x": rec.mean_speed(rec.t[half]) if half < len(rec.t) else 0.0,
        "upright": bool(np.min(rec.up) > 0.0),
        "min_up": float(np.min(rec.up)),
        "coordinated": bool(tripod >= COORDINATED_TRIPOD or pc1 >= COORDINATED_PC1),
    }


def phase_report(q, rng):
    """The legs' phase relations over the angles q (reported, not a criterion): the pairwise phase
    locking of the legs' (lift, swing) phase angles (`sim.metrics.phase_locking`: 1 a fixed
    relation, ≈ 0 none), its mean over the 15 pairs, the same mean for `shifted_joints(q)`, and
    the mean phase difference of every pair."""
    plv, dphi = phase_locking(q)
    return {
        "mean_phase_locking": mean_phase_locking(q),
        "mean_phase_locking_shifted": mean_phase_locking(shifted_joints(q, rng)),
        "phase_locking": plv.tolist(),
        "phase_difference": dphi.tolist(),
    }


def windows(n_rows, h, seconds=MINUTE):
    """Row slices of consecutive `seconds`-long windows from row 0: a remainder shorter than half a
    window is dropped; a record shorter than one window is one slice."""
    n = int(round(seconds / h))
    starts = range(0, n_rows, n)
    out = [slice(k, min(k + n, n_rows)) for k in starts if min(k + n, n_rows) - k >= n / 2]
    return out or [slice(0, n_rows)]


def per_minute(q, h, rng, seconds=MINUTE):
    """Coordination minute by minute, so that the time-course shows whether a shared mode fades: per
    window of `windows`, its span (s), the PC1 share and the shifted-joints baseline of the joint
    angles q (rows are control steps of h seconds)."""
    spans, pc1, shifted = [], [], []
    for w in windows(len(q), h, seconds):
        spans.append([w.start * h, w.stop * h])
        pc1.append(pc1_share(q[w]))
        shifted.append(shifted_pc1(q[w], rng))
    return {"window_seconds": seconds, "spans": spans, "pc1_share": pc1, "pc1_shifted_baseline": shifted}


def learned_table(rec, cfg):
    """{lag: (W̄, leading angle of H)} for lag 0 and every lag of `lag_candidates` and `long_lags`
    (r⁺, heading)."""
    table = {}
    for lag in (0, *cfg.lag_candidates, *cfg.long_lags):
        W = learn(rec, cfg, variant(lag)).W_bar
        table[int(lag)] = (W, leading_angle(closed_loop_matrix(W, cfg.gain)) if np.any(W) else 0.0)
    return table


def one_task(task):
    """One (config, candidate key): exploration, its coordination, Eq. 14, the closed loops.

    Eq. 14 (the default weighting: uncentred r⁺ of the displacement along the heading) learns from
    the record, x_{t−lag} with y_t, for lag 0 (as printed) and every lag of `lag_candidates` and
    `long_lags`. The **chosen** matrix is the one of `lag_candidates` whose H has its leading angle
    nearest `target_angle`, from the data alone; **chosen_long** applies the same rule over
    `lag_candidates` + `long_lags`, reported beside it. Each H runs in closed loop on the
    candidate's robot, as P does: it *walks* by `verdict` against P's heading speed on this robot
    or on the config's robot, whichever is faster. The weak-robot rule: where P does not walk on
    the candidate's robot (heading speed < WALKS), H also runs on the config's robot and walks if it
    walks there against P there; both verdicts are kept."""
    cfg, key = task
    cand = BY_KEY[key]
    st = streams(cfg.seed)
    robot = cand.robot
    rec = explore(cfg, cand, st["homeokinetic"])
    rng = np.random.default_rng(st["spare"])
    out = {"exploration": coordination_report(rec, rng)}
    # The later baselines draw from the same generator after the coordination's, so its numbers
    # do not depend on them.
    out["per_minute"] = per_minute(rec.rows[:, _Q], rec.h, rng)
    out["phases"] = phase_report(rec.rows[len(rec.rows) // 2 :, _Q], rng)
    P = designed(cfg)
    design = walk_report(cfg, closed_loop(cfg, P, robot, st["eval_variant"]))
    out["designed"] = design
    # The yardstick: P's heading speed on this robot, or on the config's robot (the default
    # robot unless the file changes it) when that is faster (a robot on which P hardly walks would
    # make any learned gait look fast).
    stiff = (
        design
        if {**cfg.robot, **robot} == cfg.robot
        else walk_report(cfg, closed_loop(cfg, P, {}, st["eval_variant"]))
    )
    out["designed_default_robot"] = stiff
    reference = max(design["heading_speed"], stiff["heading_speed"])
    out["reference_speed"] = reference
    # The weak-robot rule: P does not walk on this robot, so H is also judged on the default one.
    weak = design["heading_speed"] < WALKS and {**cfg.robot, **robot} != cfg.robot
    out["weak_robot"] = bool(weak)
    table = learned_table(rec, cfg)

    def nearest(lags):
        return min(lags, key=lambda k: abs(table[k][1] - cfg.target_angle))

    chosen = nearest(cfg.lag_candidates)
    chosen_long = nearest((*cfg.lag_candidates, *cfg.long_lags))
    for name, lag in (("chosen", chosen), ("printed", 0), ("chosen_long", chosen_long)):
        if name == "chosen_long" and lag == chosen:
            out[name] = out["chosen"]  # the same matrix: the same closed loop
            continue
        W = table[lag][0]
        if not np.any(W):
            out[name] = {"learned": False, "lag": lag, "walks": False, "walks_own_robot": False}
            continue
        H = closed_loop_matrix(W, cfg.gain)
        rep = {**matrix_report(H, cfg, P), **walk_report(cfg, closed_loop(cfg, H, robot, st["eval_variant"]))}
        rep.update(learned=True, lag=lag, **verdict(rep["heading_speed"], reference))
        rep["walks_own_robot"] = rep["walks"]
        if weak:
            default = walk_report(cfg, closed_loop(cfg, H, {}, st["eval_variant"]))
            default.update(verdict(default["heading_speed"], stiff["heading_speed"]))
            rep["on_default_robot"] = default
            rep["walks"] = bool(rep["walks"] or default["walks"])
        out[name] = rep
    out["lag_angles"] = {k: v[1] for k, v in table.items()}
    return out


def verdict(speed, reference):
    """The walk verdict of a heading speed against the designed matrix's `reference`: the ratio,
    and whether it walks (> 0.1 m/s and ≥ 0.5 × the reference)."""
    ratio = speed / reference if reference > 0 else float("nan")
    return {"over_designed": ratio, "walks": bool(speed > WALKS and ratio >= WALK_RATIO)}


# ---------------------------------------------------------------------------------------------
# The study
# ---------------------------------------------------------------------------------------------


def run(cfg, sweep=None):
    """Every selected candidate on seeds cfg.seed … cfg.seed + seeds − 1, one task each, where
    `sweep` says (`sim.sweep.map_tasks`)."""
    cands = selected(cfg)
    seeds, per = candidate_sweep(cfg, cands, one_task, sweep)
    table = {key: over_seeds(list(runs.values())) for key, runs in per.items()}
    summary = {
        "seeds": seeds,
        "labels": {c.key: c.label for c in cands},
        "candidates": {
            c.key: {"rule": c.rule, "params": c.params, "robot": c.robot, "noise": c.noise} for c in cands
        },
        "thresholds": {
            "coordinated": f"tripod index ≥ {COORDINATED_TRIPOD:+g} or PC1 share ≥ {COORDINATED_PC1:g}",
            "walks": f"heading speed > {WALKS:g} m/s and ≥ {WALK_RATIO:g} × the designed matrix's "
            "(on this robot or the default one, the faster)",
            "enough": f"≥ {ENOUGH} of 6 seeds",
            "weak_robot": f"where P's heading speed < {WALKS:g} m/s, H also runs on the default robot and "
            f"walks if it walks there against P there",
        },
        "table": table,
        "meets_done_when": [k for k, t in table.items() if t["meets_done_when"]],
        "long_lags": list(cfg.long_lags),
        "meets_done_when_long": [k for k, t in table.items() if t["meets_done_when_long"]],
        "per_seed": per,
    }
    return {"summary": summary}


def over_seeds(runs):
    """Counts and medians of one candidate over its seeds."""
    ex = [r["exploration"] for r in runs]

    def med(rows, key):
        return float(np.median([d[key] for d in rows if key in d])) if any(key in d for d in rows) else None

    n = len(runs)
    need = ENOUGH if n >= 6 else max(1, int(np.ceil(ENOUGH * n / 6)))
    coordinated = sum(d["coordinated"] for d in ex)
    walks = {name: sum(r[name]["walks"] for r in runs) for name in ("chosen", "printed", "chosen_long")}
    both = sum(r["exploration"]["coordinated"] and r["chosen"]["walks"] for r in runs)
    return {
        "coordinated": int(coordinated),
        "walks": walks["chosen"],
        "walks_printed": walks["printed"],
        "walks_long": walks["chosen_long"],
        "chosen_long_heading_speeds": [r["chosen_long"].get("heading_speed", 0.0) for r in runs],
        "chosen_long_lags": [r["chosen_long"]["lag"] for r in runs],
        "meets_done_when_long": bool(coordinated >= need and walks["chosen_long"] >= need),
        "coordinated_and_walks": int(both),
        "median": {
            k: med(ex, k)
            for k in (
                "pc1_share",
                "pc1_shifted_baseline",
                "tripod_index",
                "dominant_frequency",
                "joint_std",
                "heading_speed",
            )
        },
        "median_abs_leg_sense": float(np.median([np.mean(np.abs(d["leg_cycle_sense"])) for d in ex])),
        "median_phase_locking": float(np.median([r["phases"]["mean_phase_locking"] for r in runs])),
        "median_phase_locking_shifted": float(
            np.median([r["phases"]["mean_phase_locking_shifted"] for r in runs])
        ),
        "upright": int(sum(d["upright"] for d in ex)),
        "designed_heading_median": med([r["designed"] for r in runs], "heading_speed"),
        "reference_median": float(np.median([r["reference_speed"] for r in runs])),
        "chosen_heading_median": med([r["chosen"] for r in runs], "heading_speed"),
        "chosen_over_designed_median": med([r["chosen"] for r in runs], "over_designed"),
        "printed_heading_median": med([r["printed"] for r in runs], "heading_speed"),
        "chosen_heading_speeds": [r["chosen"].get("heading_speed", 0.0) for r in runs],
        "weak_robot": int(sum(r["weak_robot"] for r in runs)),
        "walks_own_robot": int(sum(r["chosen"]["walks_own_robot"] for r in runs)),
        "walks_default_robot": int(
            sum(r["chosen"].get("on_default_robot", {}).get("walks", False) for r in runs)
        ),
        "chosen_default_robot_heading_speeds": [
            r["chosen"]["on_default_robot"]["heading_speed"]
            for r in runs
            if "on_default_robot" in r["chosen"]
        ],
        "per_minute_median": {
            k: np.median([r["per_minute"][k] for r in runs], axis=0).tolist()
            for k in ("pc1_share", "pc1_shifted_baseline")
        },
        "meets_done_when": bool(coordinated >= need and walks["chosen"] >= need),
    }


def describe(s):
    """One line per candidate: coordination counts and medians, what Eq. 14 walks."""
    lines = [
        f"  seeds {s['seeds'][0]}–{s['seeds'][-1]}; coordinated: {s['thresholds']['coordinated']}; walks: {s['thresholds']['walks']}"
    ]
    for key, t in s["table"].items():
        m = t["median"]
        lines.append(
            f"  {s['labels'][key]:48s} coordinated {t['coordinated']}/{len(s['seeds'])} "
            f"(PC1 {m['pc1_share']:.2f} vs shifted {m['pc1_shifted_baseline']:.2f}, tripod {m['tripod_index']:+.2f}, "
            f"{m['dominant_frequency']:.2f} Hz, |leg sense| {t['median_abs_leg_sense']:.2f}, "
            f"phase locking {t['median_phase_locking']:.2f} vs shifted {t['median_phase_locking_shifted']:.2f}); Eq. 14 walks "
            f"{t['walks']}/{len(s['seeds'])} (lag 0: {t['walks_printed']}), heading {t['chosen_heading_median']:+.3f} "
            f"vs designed {t['designed_heading_median']:+.3f} m/s"
        )
        lags = " ".join(
            f"{k}:{v:+.3f}" for k, v in zip(t["chosen_long_lags"], t["chosen_long_heading_speeds"])
        )
        lines.append(
            f"    with lags up to {max(s['long_lags'])}: Eq. 14 walks {t['walks_long']}/{len(s['seeds'])} (lag:heading {lags})"
        )
        pm = t["per_minute_median"]
        lines.append(
            "    PC1 per minute (median): "
            + " ".join(f"{v:.2f}" for v in pm["pc1_share"])
            + "; shifted: "
            + " ".join(f"{v:.2f}" for v in pm["pc1_shifted_baseline"])
        )
        if t["weak_robot"]:
            speeds = " ".join(f"{v:+.3f}" for v in t["chosen_default_robot_heading_speeds"])
            lines.append(
                f"    P does not walk here in {t['weak_robot']} seeds: H on the default robot {speeds} m/s, "
                f"walks there {t['walks_default_robot']}, on its own robot {t['walks_own_robot']}"
            )
    met = s["meets_done_when"]
    lines.append(
        f"  meets the study's criteria (coordinated and walks, each in ≥ {ENOUGH} of 6 seeds): "
        + (", ".join(met) if met else "none")
    )
    met = s["meets_done_when_long"]
    lines.append("  with the longer lags: " + (", ".join(met) if met else "none"))
    return "\n".join(lines)


def plot(result, out_dir):
    """Per candidate and seed: PC1 share and tripod index of the exploration (left), heading speed
    of the learned matrix over the designed one's (right)."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    s = result["summary"]
    keys = list(s["table"])
    fig, axes = plt.subplots(1, 3, figsize=(13, 0.45 * len(keys) + 1.6), sharey=True)
    for i, key in enumerate(keys):
        runs = list(s["per_seed"][key].values())
        pc1 = [r["exploration"]["pc1_share"] for r in runs]
        tri = [r["exploration"]["tripod_index"] for r in runs]
        ratio = [r["chosen"].get("over_designed", 0.0) for r in runs]
        axes[0].plot(pc1, np.full(len(pc1), i), "o", color="C0", ms=4)
        axes[1].plot(tri, np.full(len(tri), i), "o", color="C1", ms=4)
        axes[2].plot(np.nan_to_num(ratio), np.full(len(ratio), i), "o", color="C3", ms=4)
    axes[0].axvline(COORDINATED_PC1, color="k", lw=0.6, ls="--")
    axes[1].axvline(COORDINATED_TRIPOD, color="k", lw=0.6, ls="--")
    axes[2].axvline(WALK_RATIO, color="k", lw=0.6, ls="--")
    axes[0].set_yticks(range(len(keys)), [s["labels"][k] for k in keys], fontsize=8)
    axes[0].set(xlabel="PC1 share, last half")
    axes[1].set(xlabel="tripod index, last half")
    axes[2].set(xlabel="Eq. 14's H: heading speed / designed")
    fig.suptitle(f"12-DoF exploration candidates, seeds {s['seeds'][0]}–{s['seeds'][-1]}")
    return save_figure(fig, Path(out_dir) / "exploration_study.png", 110)
