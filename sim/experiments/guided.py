"""Guided 12-DoF self-organisation (`homeo reproduce guided`): from homeokinesis on the twelve joints
to a forward gait by rounds of exploration and exploitation, with no tripod put in by hand.

Per candidate (`CANDIDATES`) and seed, from the same root streams
(`sim.experiments.correlation.streams`), `rounds` rounds of:

1. explore for `explore_seconds` from rest with the guided homeokinetic rule
   (`homeo.guided.GuidedHomeokinetic`: homeokinesis on all 12 joints or per leg, still learning,
   its command blended with γ·H_{k−1} from round 2 on, its ε_C optionally modulated by the reward);
2. learn W̄ with Eq. 14 (uncentred r⁺ of the displacement along the heading, x_{t−lag} with y_t,
   the lag of `lag_candidates` whose H has its leading angle nearest `target_angle`: from the data
   alone, as the direction study) and H_k = g·W̄ᵀ/ρ(W̄);
3. run H_k in closed loop for `eval_seconds` from rest (reported per round; the method never uses it).

The homeokinetic rule carries over from round to round (C, D and the reward averages); the robot
starts each round at rest. Nothing in any matrix or wiring couples the legs by hand: no virtual
leg, no cross-motor teaching; H is read out of the robot's own record. The contact candidates'
explorer also senses whether each foot touches the floor (18 inputs, 12 outputs); Eq. 14, H and
every closed loop stay on the 12 joint angles.

The metrics and the rule that picks the winner are fixed here, before any run (`METRICS`,
`winner`); the study's results: docs/results.md, "Guided 12-DoF self-organisation".
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homeo.correlation import leading_angle
from homeo.guided import GuidedHomeokinetic
from homeo.linear_controller import closed_loop_matrix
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
    variant,
)
from sim.hexapod import N_LEGS
from sim.metrics import leg_cycle_sense, pc1_share, tripod_index
from sim.rollout import rollout

# ---------------------------------------------------------------------------------------------
# The metrics and the winner's rule (fixed before the first run)
# ---------------------------------------------------------------------------------------------

WALK_RATIO = 0.5  # walks: final speed ≥ this × the designed matrix's on the same body (and > WALKS)
ENOUGH = 7  # seeds of 10 in which the winner must walk for the study's goal
METRICS = {
    "final_speed": "net speed along the world's +x (the robot's start heading) of the last round's H in "
    "closed loop, from rest, after eval_skip (m/s)",
    "designed_speed": "the same for the designed matrix P on the same body, noise and seed (m/s)",
    "walks": f"final_speed > {WALKS:g} m/s and final_speed ≥ {WALK_RATIO:g} × designed_speed",
    "tripod_signs": "of the 30 ordered leg pairs of the final H, those with the tripod's sign "
    "(homeo.correlation.tripod_structure)",
    "rotation_sense": "homeo.correlation.rotation_sense of the final H (+1: P's sense, forward)",
    "simulated_seconds": "exploration time the method used: rounds × explore_seconds (the per-round "
    "closed loops are reported, not used)",
    "winner": "most seeds that walk; ties: the higher median final/designed ratio; then the fewer "
    "simulated seconds",
    "goal": f"the winner walks in ≥ {ENOUGH} of 10 tuning seeds (0–9), then reported on unseen seeds",
}


def walks(final_speed, designed_speed):
    """The study's verdict on one seed (`METRICS['walks']`)."""
    return bool(final_speed > WALKS and final_speed >= WALK_RATIO * designed_speed)


def winner(table):
    """The key of the winning candidate of {key: over_seeds(...)} (`METRICS['winner']`)."""

    def ratio(k):  # undefined where the designed matrix does not walk: ranked below every number
        v = table[k]["median_over_designed"]
        return v if np.isfinite(v) else -np.inf

    return max(table, key=lambda k: (table[k]["walks"], ratio(k), -table[k]["simulated_seconds"]))


# ---------------------------------------------------------------------------------------------
# The candidates
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    """One guided exploration: the base rule ('homeokinetic' on all joints, 'homeokinetic_legs' per
    leg) with `params`, sensor noise `noise`, on the config's robot with the changes `robot`;
    `rounds` (None: the config's), blend γ from round 2 on, reward modulation β (`advantage`: of
    r̄ minus its slow mean); with `contact` the explorer also senses the six feet's contact
    (`sim.world.HexapodWorld`: 18 inputs, 12 outputs), and Eq. 14 and H keep to the 12 joints."""

    key: str
    label: str
    base: str = "homeokinetic"
    params: dict = field(default_factory=dict)
    robot: dict = field(default_factory=dict)
    noise: float = 0.05
    rounds: int = None
    gamma: float = 0.0
    beta: float = 0.0
    advantage: bool = False
    contact: bool = False


HK = {"eps_C": 0.1}  # 12-DoF homeokinesis as `make demo`
LEGS = {"eps_C": 0.2}  # per leg, as the exploration study
PD = {"servo": "pd", "servo_kp": 8.0, "servo_kd": 0.2}  # the exploration study's compliant body
BETA = 5.0  # reward modulation: 1 − tanh(5 · 0.2 m/s) = 0.24
CANDIDATES = (
    Candidate("once", "12-DoF homeokinesis, one round (no guidance)", params=HK, rounds=1),
    Candidate("iterate", "12-DoF homeokinesis, rounds blended γ 0.5", params=HK, gamma=0.5),
    Candidate(
        "reward", "12-DoF homeokinesis, reward-modulated ε_C, one round", params=HK, rounds=1, beta=BETA
    ),
    Candidate(
        "reward_iterate",
        "12-DoF homeokinesis, reward-modulated, rounds blended",
        params=HK,
        gamma=0.5,
        beta=BETA,
    ),
    Candidate(
        "advantage_iterate",
        "12-DoF homeokinesis, advantage-modulated, rounds blended",
        params=HK,
        gamma=0.5,
        beta=BETA,
        advantage=True,
    ),
    Candidate(
        "legs_iterate", "per-leg homeokinesis, rounds blended γ 0.5", "homeokinetic_legs", LEGS, gamma=0.5
    ),
    Candidate(
        "legs_reward_iterate",
        "per-leg homeokinesis, reward-modulated, rounds blended",
        "homeokinetic_legs",
        LEGS,
        gamma=0.5,
        beta=BETA,
    ),
    Candidate(
        "legs_pd_iterate",
        "per-leg homeokinesis on the PD body, C_max 4, rounds blended",
        "homeokinetic_legs",
        {**LEGS, "C_max": 4.0},
        PD,
        gamma=0.5,
    ),
    Candidate(
        "contact_stiff",
        "18 × 12 homeokinesis, joints + foot contacts, rounds blended",
        params=HK,
        gamma=0.5,
        contact=True,
    ),
    Candidate(
        "contact_compliant",
        "18 × 12 homeokinesis with contacts on the PD body, rounds blended",
        params=HK,
        robot=PD,
        gamma=0.5,
        contact=True,
    ),
    Candidate(
        "contact_reward_iterate",
        "18 × 12 homeokinesis with contacts, reward-modulated, blended",
        params=HK,
        gamma=0.5,
        beta=BETA,
        contact=True,
    ),
)
CONTACTS = N_LEGS  # the contact candidates' extra inputs x[13..18], one per foot
BY_KEY = {c.key: c for c in CANDIDATES}


def selected(cfg):
    """The candidates `cfg.candidates` names (comma-separated keys; "" = all)."""
    return named_candidates(cfg.candidates, CANDIDATES)


# ---------------------------------------------------------------------------------------------
# Runs
# ---------------------------------------------------------------------------------------------


def explore(cfg, cand, rule, seed):
    """One round: `rule` (a `GuidedHomeokinetic`, its state carried over) drives the candidate's
    robot for `explore_seconds` from rest, heading reward, the master's rows kept."""
    return rollout(
        rule,
        cfg.explore_seconds,
        seed,
        noise=cand.noise,
        reward="heading",
        keep_rows=True,
        contact=cand.contact,
        **rollout_world(cfg, cand.noise, cand.robot),
    )


def closed_loop(cfg, H, robot, seed):
    """y = tanh(Hx) for `eval_seconds` from rest on the config's robot with the changes `robot`:
    `measure` (net speed along +x with its interval, tripod phases, upright)."""
    unit = config_unit(cfg, "linear_controller", 12, {"H": H})
    try:
        rec = rollout(
            unit,
            cfg.eval_seconds,
            seed,
            noise=cfg.eval_noise,
            reward="heading",
            **rollout_world(cfg, cfg.eval_noise, robot),
        )
    finally:
        unit.close()
    return measure(rec, cfg)


def read_out(rec, cfg):
    """Eq. 14 on a round's record (r⁺ along the heading, x_{t−lag} with y_t): (W̄, lag, {lag: angle})
    with the lag of `lag_candidates` whose H has its leading angle nearest `target_angle`."""
    table = {}
    for lag in cfg.lag_candidates:
        W = learn(rec, cfg, variant(lag)).W_bar
        table[int(lag)] = (W, leading_angle(closed_loop_matrix(W, cfg.gain)) if np.any(W) else 0.0)
    lag = min(table, key=lambda k: abs(table[k][1] - cfg.target_angle))
    return table[lag][0], lag, {k: v[1] for k, v in table.items()}


def exploration_report(rec):
    """A round's exploration over its last half, from the noise-free joint angles: PC1 share,
    tripod index, per-leg cycle sense; its speed along the heading and net along +x; with the
    contact sensors, each foot's share of the time on the floor."""
    q1 = rec.columns.index("q1")  # the joint angles q1..q12, whether or not contacts follow them
    q = rec.rows[len(rec.rows) // 2 :, q1 : q1 + 12]
    half = len(rec.r) // 2
    out = {
        "pc1_share": pc1_share(q),
        "tripod_index": tripod_index(q),
        "leg_cycle_sense": leg_cycle_sense(q),
        "heading_speed": float(np.mean(rec.r[half:])),
        "net_speed_x": rec.mean_speed(rec.t[half]) if half < len(rec.t) else 0.0,
        "upright": bool(np.min(rec.up) > 0.0),
    }
    if rec.contact is not None:
        out["foot_on_floor"] = np.mean(rec.contact[half:], axis=0).tolist()
    return out


def one_task(task):
    """One (config, candidate key): the rounds, each with its exploration, H and closed loop; the
    designed matrix on the same body; the verdict of `METRICS`."""
    cfg, key = task
    cand = BY_KEY[key]
    st = streams(cfg.seed)
    rounds = cand.rounds or cfg.rounds
    noise_seeds = st["homeokinetic"].spawn(rounds)
    params = {**cand.params, "seed": int(cfg.seed)}
    n = 12 + (CONTACTS if cand.contact else 0)
    rule = GuidedHomeokinetic(n, 12, cand.base, params, beta=cand.beta, advantage=cand.advantage)
    P = designed(cfg)
    out = {"rounds": []}
    H = None
    for k in range(rounds):
        if k > 0:  # H acts on the joints; the contact inputs (if any) get no column of it
            rule.set_blend(np.hstack([H, np.zeros((12, n - 12))]), cand.gamma)
        rec = explore(cfg, cand, rule, noise_seeds[k])
        W, lag, angles = read_out(rec, cfg)
        row = {"round": k + 1, "gamma": rule.gamma, "exploration": exploration_report(rec), "lag": lag}
        row["lag_angles"] = angles
        if not np.any(W):
            row.update(learned=False)
            out["rounds"].append(row)
            break
        H = closed_loop_matrix(W, cfg.gain)
        row.update(
            learned=True,
            H=matrix_report(H, cfg, P),
            closed_loop=closed_loop(cfg, H, cand.robot, st["eval_variant"]),
        )
        out["rounds"].append(row)
    out["designed"] = closed_loop(cfg, P, cand.robot, st["eval_variant"])
    last = out["rounds"][-1]
    final = last["closed_loop"]["mean_speed"] if last.get("learned") else 0.0
    out["final_speed"] = final
    out["designed_speed"] = out["designed"]["mean_speed"]
    out["walks"] = walks(final, out["designed_speed"])
    out["over_designed"] = final / out["designed_speed"] if out["designed_speed"] > WALKS else float("nan")
    out["rotation_sense"] = last["H"]["rotation_sense"] if last.get("learned") else 0.0
    out["tripod_signs"] = int(round(30 * last["H"]["tripod_agreement"])) if last.get("learned") else 0
    out["simulated_seconds"] = len(out["rounds"]) * cfg.explore_seconds
    out["final_H"] = H.tolist() if H is not None else None
    return out


# ---------------------------------------------------------------------------------------------
# The study
# ---------------------------------------------------------------------------------------------


def run(cfg, sweep=None):
    """Every selected candidate on seeds cfg.seed … cfg.seed + seeds − 1, one task each, where
    `sweep` says (`sim.sweep.map_tasks`)."""
    cands = selected(cfg)
    seeds, per = candidate_sweep(cfg, cands, one_task, sweep)
    table = {key: over_seeds(list(runs.values())) for key, runs in per.items()}
    first = per[cands[0].key][str(seeds[0])]
    best = winner(table)
    summary = {
        # the default candidate (the first named) on the first seed: what one run reports
        "candidate": cands[0].key,
        "final_speed": first["final_speed"],
        "designed_speed": first["designed_speed"],
        "walks": first["walks"],
        "rounds": [round_line(r) for r in first["rounds"]],
        "seeds": seeds,
        "metrics": METRICS,
        "labels": {c.key: c.label for c in cands},
        "candidates": {
            c.key: {
                "base": c.base,
                "params": c.params,
                "robot": c.robot,
                "noise": c.noise,
                "rounds": c.rounds or cfg.rounds,
                "gamma": c.gamma,
                "beta": c.beta,
                "advantage": c.advantage,
                **({"contact": True} if c.contact else {}),
            }
            for c in cands
        },
        "table": table,
        "winner": best,
        "goal_met": bool(len(seeds) >= 10 and table[best]["walks"] >= ENOUGH),
        "per_seed": per,
    }
    return {"summary": summary}


def round_line(r):
    """The numbers of one round a person reads: exploration, H, its closed loop."""
    line = {
        "round": r["round"],
        "gamma": r["gamma"],
        "pc1_share": r["exploration"]["pc1_share"],
        "exploration_heading_speed": r["exploration"]["heading_speed"],
        "lag": r["lag"],
    }
    if r.get("learned"):
        line.update(
            leading_angle=r["H"]["leading_angle"],
            rotation_sense=r["H"]["rotation_sense"],
            tripod_signs=int(round(30 * r["H"]["tripod_agreement"])),
            speed=r["closed_loop"]["mean_speed"],
        )
    return line


def over_seeds(runs):
    """Counts and medians of one candidate over its seeds."""
    final = np.array([r["final_speed"] for r in runs])
    design = np.array([r["designed_speed"] for r in runs])
    return {
        "walks": int(sum(r["walks"] for r in runs)),
        "forward": int(np.sum(final > WALKS)),
        "backward": int(np.sum(final < -WALKS)),
        "final_speeds": final.tolist(),
        "designed_speeds": design.tolist(),
        "median_final": float(np.median(final)),
        "median_designed": float(np.median(design)),
        "median_over_designed": float(np.median(final / np.where(design > WALKS, design, np.nan)))
        if np.any(design > WALKS)
        else float("nan"),
        "rotation_senses": [r["rotation_sense"] for r in runs],
        "tripod_signs": [r["tripod_signs"] for r in runs],
        "simulated_seconds": float(np.median([r["simulated_seconds"] for r in runs])),
        "per_round_median_speed": _per_round(runs, lambda r: r.get("closed_loop", {}).get("mean_speed")),
        "per_round_median_pc1": _per_round(runs, lambda r: r["exploration"]["pc1_share"]),
        "per_round_median_sense": _per_round(runs, lambda r: r.get("H", {}).get("rotation_sense")),
    }


def _per_round(runs, get):
    """The median over seeds of `get(round)` for each round index (seeds that stopped early left out)."""
    n = max(len(r["rounds"]) for r in runs)
    out = []
    for k in range(n):
        vals = [get(r["rounds"][k]) for r in runs if len(r["rounds"]) > k]
        vals = [v for v in vals if v is not None]
        out.append(float(np.median(vals)) if vals else None)
    return out


def describe(s):
    """The lines a person reads: the default's rounds, then one line per candidate."""
    lines = [f"  {s['labels'][s['candidate']]}, seed {s['seeds'][0]}:"]
    for r in s["rounds"]:
        tail = (
            f", H: ∠λ₁ {r['leading_angle']:.2f} rad, rotation sense {r['rotation_sense']:+.2f}, "
            f"tripod signs {r['tripod_signs']}/30, closed loop {r['speed']:+.3f} m/s"
            if "speed" in r
            else ", nothing learned"
        )
        lines.append(
            f"    round {r['round']} (γ {r['gamma']:.2f}): PC1 {r['pc1_share']:.2f}, exploration "
            f"{r['exploration_heading_speed']:+.3f} m/s along its heading, lag {r['lag']}{tail}"
        )
    verdict = "walks" if s["walks"] else "does not walk"
    lines.append(
        f"    final {s['final_speed']:+.3f} m/s against the designed {s['designed_speed']:+.3f} m/s on the "
        f"same body: {verdict} (≥ {WALK_RATIO:g} × designed)"
    )
    n = len(s["seeds"])
    for key, t in s["table"].items():
        speeds = " ".join(f"{v:+.2f}" for v in t["final_speeds"])
        lines.append(
            f"  {s['labels'][key]:58s} walks {t['walks']}/{n}, forward {t['forward']}, backward "
            f"{t['backward']}; median {t['median_final']:+.3f} m/s (× designed {t['median_over_designed']:.2f}); "
            f"per seed {speeds}"
        )
    if n > 1:
        goal = "met" if s["goal_met"] else "not met"
        lines.append(f"  winner: {s['labels'][s['winner']]} ({s['winner']}); goal (≥ {ENOUGH} of 10): {goal}")
    return "\n".join(lines)


def plot(result, out_dir):
    """Per candidate: the closed-loop speed along +x of each round's H, per seed, against half the
    designed matrix's median speed on the same body (the walking line)."""
    import matplotlib.pyplot as plt

    s = result["summary"]
    keys = list(s["table"])
    fig, axes = plt.subplots(1, len(keys), figsize=(2.6 * len(keys) + 1, 3.4), sharey=True, squeeze=False)
    for ax, key in zip(axes[0], keys):
        for run in s["per_seed"][key].values():
            v = [r.get("closed_loop", {}).get("mean_speed", 0.0) for r in run["rounds"]]
            ax.plot(range(1, len(v) + 1), v, "o-", ms=3, lw=0.8, alpha=0.7)
        ax.axhline(WALK_RATIO * s["table"][key]["median_designed"], color="k", lw=0.6, ls="--")
        ax.axhline(0.0, color="k", lw=0.4)
        ax.set(title=key, xlabel="round")
        ax.title.set_fontsize(8)
    axes[0][0].set(ylabel="H's closed loop along +x (m/s)")
    fig.suptitle(
        f"guided 12-DoF self-organisation, seeds {s['seeds'][0]}–{s['seeds'][-1]} "
        f"(dashed: {WALK_RATIO:g} × the designed matrix's median on the same body)"
    )
    fig.tight_layout()
    path = Path(out_dir) / "guided.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
