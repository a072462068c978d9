"""Seed Fig. 4: the designed matrix and the learned correlation matrices, as heatmaps.

Four matrices, all shown in the learner's orientation (rows sensors, columns motors):

1. the designed CPG matrix P (shown as Pᵀ, scaled to spectral radius g);
2. W̄ learned without reward (Eq. 13) from P's own closed-loop walk;
3. W̄ learned reward-weighted (Eqs. 14–15) during 12-DoF homeokinetic exploration, as printed;
4. W̄ learned by the variant: virtual-leg exploration, sensors lagged `lag` steps (chosen from the
   data, `learn_variant`), uncentred r⁺;
   beside it, the same data without reward (Eq. 13 with the lag) to show what the reward adds.

Each learned W̄ becomes H = g·W̄ᵀ/ρ(W̄); the summary gives H's leading-eigenvalue angle, its tripod
sign structure and the forward speed of the closed loop y = tanh(Hx).
"""

from pathlib import Path

import numpy as np

from sim.experiments.correlation import (
    NO_REWARD,
    PRINTED,
    describe_condition,
    designed,
    evaluated,
    learn_variant,
    learned_and_evaluated,
    matrix_report,
    measure,
    run_designed,
    run_homeokinetic,
    run_virtual_leg,
    streams,
    variant,
)


def run(cfg):
    """Run the four pipelines for `cfg.seed`; returns {"matrices": {...}, "summary": {...},
    "records": {"virtual_leg": the variant's exploration}} (the notebook re-learns from it)."""
    st = streams(cfg.seed)
    P = designed(cfg)
    rec_P = run_designed(cfg, st["designed"], cfg.P_seconds)
    rec_hk = run_homeokinetic(cfg, st["homeokinetic"], cfg.explore_seconds)
    rec_vl = run_virtual_leg(cfg, st["virtual_leg"], cfg.explore_seconds)
    H_P, W_P, from_P = learned_and_evaluated(rec_P, cfg, NO_REWARD, st["eval_from_P"], P)
    H_pr, W_pr, printed = learned_and_evaluated(rec_hk, cfg, PRINTED, st["eval_printed"])
    W_va, lag, table = learn_variant(rec_vl, cfg)
    H_va, W_va, var = evaluated(W_va, cfg, variant(lag), st["eval_variant"])
    var["lag_angles"] = {k: v["leading_angle"] for k, v in table.items()}
    no_reward_lag = {**variant(lag), "reward_weighted": 0}
    _, W_nr, var_nr = learned_and_evaluated(rec_vl, cfg, no_reward_lag, st["eval_no_reward"])
    summary = {
        "designed": {**matrix_report(P, cfg), **measure(rec_P, cfg)},
        "learned_from_P_no_reward": from_P,
        "homeokinetic_exploration": measure(rec_hk, cfg, skip=0.0),
        "printed_pipeline": printed,
        "virtual_leg_exploration": measure(rec_vl, cfg, skip=0.0),
        "variant": var,
        "variant_without_reward": var_nr,
    }
    matrices = {
        "P (designed, as Pᵀ)": P.T,
        "W̄ from P, Eq. 13": W_P,
        "W̄ 12-DoF homeokinesis, Eq. 14 as printed": W_pr,
        f"W̄ virtual leg, Eq. 14, lag {lag}": W_va,
    }
    return {"matrices": matrices, "summary": summary, "records": {"virtual_leg": rec_vl}}


def describe(s):
    """The lines `homeo reproduce fig4` prints: one per condition."""
    keys = ("designed", "learned_from_P_no_reward", "printed_pipeline", "variant", "variant_without_reward")
    return "\n".join(describe_condition(key, s[key]) for key in keys)


def plot(result, out_dir):
    """Heatmaps of the four matrices (each scaled to its largest entry); returns the figure's path."""
    import matplotlib.pyplot as plt

    s = result["summary"]
    notes = [s["designed"], s["learned_from_P_no_reward"], s["printed_pipeline"], s["variant"]]
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.6))
    labels = [f"{leg}{j}" for leg in ("RR", "RL", "MR", "ML", "FR", "FL") for j in ("l", "s")]
    for ax, (title, M), note in zip(axes, result["matrices"].items(), notes):
        M = np.asarray(M)
        im = ax.imshow(M / np.max(np.abs(M)), cmap="RdBu_r", vmin=-1, vmax=1)
        ax.set_title(
            f"{title}\nv = {note['mean_speed']:.2f} m/s, ∠λ₁ = {note['leading_angle']:.2f} rad", fontsize=9
        )
        ax.set_xticks(range(12), labels, rotation=90, fontsize=6)
        ax.set_yticks(range(12), labels, fontsize=6)
        ax.set_xlabel("motor")
        ax.set_ylabel("sensor")
    fig.colorbar(im, ax=axes, shrink=0.8, label="entry / max |entry|")
    path = Path(out_dir) / "fig4_matrices.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
