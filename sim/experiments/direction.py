"""The direction study: which reward weighting of Eq. 14 makes the learned gait walk forward.

The variant of the high-dimensional pipeline learns a clean tripod gait from virtual-leg
exploration, but whether it walks forward or backward is one binary choice — the sense of rotation
carried by the antisymmetric part of W̄ (H and Hᵀ walk at the same speed in opposite directions).
This study asks which way of weighting the correlation by the reward lets the reward make that
choice, on the *same* recorded explorations for every candidate:

1. per seed, `explore_seconds` of virtual-leg homeokinesis (no reward acts on it) are recorded once,
   with the trunk pose at every step, so the reward can be measured two ways
   (`sim.rollout.rewards`): along the world's +x axis, and along the trunk's own heading;
2. every candidate (`CANDIDATES`: a reward frame, `CorrelationLearner` options and which learned
   matrix is used) learns W̄ from that record for each lag in `lag_candidates`; the lag whose H has
   its leading angle nearest `target_angle` is kept, from the data alone;
3. H = g·W̄ᵀ/ρ(W̄) runs in closed loop for `eval_seconds` from rest and is measured after
   `eval_skip` (net forward speed with a 95 % interval, tripod phases); the new default and the
   previous one are run again with a second closed-loop noise seed (the direction must not hinge on
   last bits). Beside them: Eq. 13 without reward, and the baseline that tries H and Hᵀ in closed
   loop and keeps the faster (two rollouts, which the method itself does not get).

`homeo.correlation.rotation_sense(H)` predicts the direction before any closed loop: the cosine
between H's antisymmetric part and the designed matrix P's (+: P's sense, lift leading swing,
forward); it is in every matrix report.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np

from homeo.correlation import leading_angle
from homeo.linear_controller import closed_loop_matrix
from sim.experiments.correlation import (
    WALKS,
    designed,
    learn,
    matrix_report,
    measure,
    run_matrix,
    run_virtual_leg,
    streams,
    variant,
)
from sim.rollout import rewards
from sim.sweep import map_tasks
from sim.wiring import wiring_matrices

# Each weighting: (key, label, CorrelationLearner options besides the lag, matrix used) ...
WEIGHTINGS = (
    ("rplus", "r⁺", {}, "W_bar"),
    ("signed", "signed r", {"rectify": 0}, "W_bar"),
    ("centred", "r − ⟨r⟩ (sliding τ_W)", {"rectify": 0, "centre_reward": 1}, "W_bar"),
    ("centred_ep", "r − ⟨r⟩ (whole episode)", {"rectify": 0, "centre_reward": 2}, "W_bar"),
    ("window", "window displacement⁺ (10 s)", {"reward_window": 500}, "W_bar"),
    ("best", "W̄ of the best-rewarded stretch", {}, "W_best"),
    ("eps1e-5", "r⁺, ε_W 1e-5", {"eps_W": 1e-5}, "W_bar"),
)
# ... in each reward frame: (key prefix, label, `sim.world.forward_reward` kind).
FRAMES = (("world", "world x", "forward_x"), ("heading", "heading", "heading"))
_NOTES = {"world_rplus": " (the previous default)", "heading_rplus": " (the new default)"}
# (key, label, reward frame, CorrelationLearner options besides the lag, matrix used)
CANDIDATES = tuple(
    (f"{f}_{w}", f"{label}, {frame_label}{_NOTES.get(f'{f}_{w}', '')}", kind, options, which)
    for f, frame_label, kind in FRAMES
    for w, label, options, which in WEIGHTINGS
) + (("no_reward", "Eq. 13, no reward", "heading", {"reward_weighted": 0}, "W_bar"),)
DEFAULT, PREVIOUS = "heading_rplus", "world_rplus"


def sense_and_displacement(record, window=30.0):
    """Does the exploration's sense of rotation go with its forward displacement, per frame?

    Over windows of `window` seconds: L_w, the signed area the virtual leg's sensors (lift, swing)
    sweep (Σ lift·Δswing − swing·Δlift; > 0 in P's sense, forward), and the trunk's displacement
    along the world's +x and along its heading (Σ r·h of each reward). Returns the correlation of L_w
    with each displacement over the windows: {"forward_x": …, "heading": …, "windows": n}."""
    S, _ = wiring_matrices("virtual_leg", 2, 2)
    v = record.x @ S.T
    area = v[:-1, 0] * np.diff(v[:, 1]) - v[:-1, 1] * np.diff(v[:, 0])
    per = int(round(window / record.h))
    n = len(area) // per
    L = area[: n * per].reshape(n, per).sum(axis=1)
    out = {"windows": int(n)}
    for kind in ("forward_x", "heading"):
        d = rewards(record, kind)[: n * per].reshape(n, per).sum(axis=1) * record.h
        out[kind] = float(np.corrcoef(L, d)[0, 1]) if n > 2 and np.std(L) > 0 and np.std(d) > 0 else 0.0
    return out


def learned_matrix(explore, r, cfg, options, which):
    """(W, lag, {lag: angle}): the candidate's matrix for each lag; the lag nearest the target angle."""
    table = {}
    for lag in cfg.lag_candidates:
        W = getattr(learn(explore, cfg, {**variant(lag), **options}, r=r), which)
        table[int(lag)] = (W, leading_angle(closed_loop_matrix(W, cfg.gain)) if np.any(W) else 0.0)
    lag = min(table, key=lambda k: abs(table[k][1] - cfg.target_angle))
    return table[lag][0], lag, {k: v[1] for k, v in table.items()}


def evaluate(H, cfg, seed):
    """H in closed loop for `eval_seconds`: speed with its interval, tripod phases, H's diagnostics."""
    rec = run_matrix(cfg, H, seed, cfg.eval_seconds)
    return {**matrix_report(H, cfg), **measure(rec, cfg)}


def one_seed(cfg):
    """Every candidate on one seed's exploration: {key: report}, plus the designed matrix and the
    H-or-Hᵀ baseline."""
    st = streams(cfg.seed)
    explore = run_virtual_leg(replace(cfg, reward="heading"), st["virtual_leg"], cfg.explore_seconds)
    r = {"heading": explore.r, "forward_x": rewards(explore, "forward_x")}
    out = {
        "exploration": {
            **measure(explore, cfg, skip=0.0),
            "sense_vs_displacement": sense_and_displacement(explore),
        }
    }
    for key, _label, frame, options, which in CANDIDATES:
        W, lag, angles = learned_matrix(explore, r[frame], cfg, options, which)
        if not np.any(W):
            out[key] = {"learned": False, "lag": lag}
            continue
        H = closed_loop_matrix(W, cfg.gain)
        rep = evaluate(H, cfg, st["eval_variant"])
        rep.update(learned=True, lag=lag, lag_angles=angles)
        if key in (DEFAULT, PREVIOUS):
            rep["second_noise"] = measure(run_matrix(cfg, H, st["spare"], cfg.eval_seconds), cfg)
        if key == PREVIOUS:
            back = evaluate(H.T, cfg, st["eval_variant"])
            best = rep if rep["mean_speed"] >= back["mean_speed"] else back
            out["faster_of_H_HT"] = {**best, "transposed": best is back}
        out[key] = rep
    out["designed"] = evaluate(designed(cfg), cfg, st["eval_variant"])
    return out


def run(cfg, sweep=None):
    """`cfg.seeds` seeds from `cfg.seed`, one task each, where `sweep` says (`sim.sweep.map_tasks`;
    every seed's configuration carries its seed, so the table does not depend on where they ran)."""
    cfgs = [replace(cfg, seed=cfg.seed + i) for i in range(cfg.seeds)]
    per_seed = map_tasks(one_seed, cfgs, sweep, labels=[f"seed {c.seed}" for c in cfgs])
    seeds = [c.seed for c in cfgs]
    keys = [c[0] for c in CANDIDATES] + ["faster_of_H_HT"]
    table = {key: _over_seeds([r[key] for r in per_seed], [r["designed"] for r in per_seed]) for key in keys}
    summary = {
        "seeds": seeds,
        "default": DEFAULT,
        "previous": PREVIOUS,
        "labels": {c[0]: c[1] for c in CANDIDATES} | {"faster_of_H_HT": "faster of H, Hᵀ (two closed loops)"},
        "per_seed": {str(s): r for s, r in zip(seeds, per_seed)},
        "table": table,
        "designed_median": float(np.median([r["designed"]["mean_speed"] for r in per_seed])),
        "same_direction_second_noise": {
            key: _same_direction([r[key] for r in per_seed]) for key in (DEFAULT, PREVIOUS)
        },
    }
    return {"summary": summary}


def _over_seeds(reports, designs):
    """Counts and medians of one candidate over seeds."""
    v = np.array([d.get("mean_speed", 0.0) for d in reports])
    walking = [d for d in reports if abs(d.get("mean_speed", 0.0)) > WALKS]
    senses = [d for d in walking if "rotation_sense" in d]
    design = np.array([d["mean_speed"] for d in designs])
    return {
        "speeds": v.tolist(),
        "forward": int(np.sum(v > WALKS)),
        "backward": int(np.sum(v < -WALKS)),
        "median_speed": float(np.median(v)),
        "median_over_designed": float(np.median(v) / np.median(design)),
        "tripod_when_walking": int(sum(d.get("tripod_is_tripod", False) for d in walking)),
        "walking": len(walking),
        "sense_predicts_direction": int(
            sum(np.sign(d["rotation_sense"]) == np.sign(d["mean_speed"]) for d in senses)
        ),
    }


def _same_direction(reports):
    """How many walking seeds keep their direction with the second closed-loop noise seed."""
    walking = [d for d in reports if "second_noise" in d and abs(d["mean_speed"]) > WALKS]
    same = sum(np.sign(d["mean_speed"]) == np.sign(d["second_noise"]["mean_speed"]) for d in walking)
    return {"walking": len(walking), "same": int(same)}


def plot(result, out_dir):
    """Forward speed per candidate and seed (dots), the designed matrix's median as a line."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    s = result["summary"]
    keys = list(s["table"])
    fig, ax = plt.subplots(figsize=(10, 0.42 * len(keys) + 1.2))
    for i, key in enumerate(keys):
        v = s["table"][key]["speeds"]
        colour = "C3" if key == s["default"] else ("C0" if key == s["previous"] else "C7")
        ax.plot(v, np.full(len(v), i), "o", color=colour, ms=4, alpha=0.8)
        ax.plot([np.median(v)], [i], "|", color="k", ms=12)
    ax.axvline(0.0, color="k", lw=0.5)
    ax.axvline(s["designed_median"], color="C2", lw=1, ls="--", label="designed P (median)")
    ax.set_yticks(range(len(keys)), [s["labels"][k] for k in keys], fontsize=8)
    ax.invert_yaxis()
    ax.set(xlabel="net forward speed in closed loop (m/s)", title=f"direction study, {len(s['seeds'])} seeds")
    ax.legend(loc="lower left", fontsize=8)
    return save_figure(fig, Path(out_dir) / "direction.png", 110)


def describe(s):
    """The lines `homeo reproduce direction` prints: one per candidate."""
    lines = [
        f"direction study over seeds {s['seeds'][0]}–{s['seeds'][-1]} (designed median {s['designed_median']:+.3f} m/s):"
    ]
    for key, t in s["table"].items():
        mark = " ← default" if key == s["default"] else ""
        lines.append(
            f"  {s['labels'][key]:44s} forward {t['forward']:2d}, backward {t['backward']:2d} of "
            f"{len(s['seeds'])}; median {t['median_speed']:+.3f} m/s (× designed {t['median_over_designed']:.2f}); "
            f"tripod {t['tripod_when_walking']}/{t['walking']} walking; sense predicts "
            f"{t['sense_predicts_direction']}/{t['walking']}{mark}"
        )
    for key, d in s["same_direction_second_noise"].items():
        lines.append(
            f"  second noise seed, {s['labels'][key]}: same direction in {d['same']} of {d['walking']} walking"
        )
    return "\n".join(lines)
