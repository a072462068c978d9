"""Seed Fig. 9: blending from the designed matrix into the learned one.

One run, control steps k:

- k < L (`blend_learn_steps`): the designed P drives (γ = 0); the learner observes (Eq. 14 as
  printed: x_t with y_t, uncentred r⁺);
- L ≤ k < E (`blend_end_steps`): y = tanh(((1 − γ)P + γH)x) with γ raised linearly from `gamma0`
  to 1, H = g·W̄ᵀ/ρ(W̄) refreshed every step from the learner, which keeps observing;
- E ≤ k < E + A (`blend_after_steps`): closed loop on H alone (γ = 1), in two branches run from the
  same seed (identical up to E): learning frozen at E, or continued.
"""

from pathlib import Path

import numpy as np

from homeo.linear_controller import closed_loop_matrix
from sim.experiments.correlation import (
    PRINTED,
    config_unit,
    describe_condition,
    designed,
    matrix_report,
    rollout_world,
    speed_ci,
    streams,
    tripod_phase,
)
from sim.hexapod import check_interval
from sim.rollout import rollout


def gamma_schedule(k, cfg):
    """γ(k): 0 before L, linear from γ₀ at L to 1 at E, then 1."""
    L, E = cfg.blend_learn_steps, cfg.blend_end_steps
    if k < L:
        return 0.0
    if k >= E:
        return 1.0
    return cfg.gamma0 + (1.0 - cfg.gamma0) * (k - L) / (E - L)


def blend_run(cfg, continue_learning):
    """One blending run; returns (record, final H).

    The LinearController and the CorrelationLearner are units of their backends (their FMUs by
    default, `sim.experiments.correlation.config_unit`): γ and H are the controller unit's tunable parameters, set
    before each step; the learner unit observes each (x_k, y_k, r_k) once r_k is known."""
    P = designed(cfg)
    E = cfg.blend_end_steps
    h = check_interval("fig9", cfg.control_interval, cfg.physics["dt"]) * cfg.physics["dt"]
    ctrl = config_unit(cfg, "linear_controller", 12, {"P": P, "gamma": 0.0})
    learner = config_unit(
        cfg, "correlation", 12, {"tau_W": cfg.tau_W, "eps_W": cfg.eps_W, **PRINTED}, role="observer"
    )
    learning = [True]
    H = [np.zeros((12, 12))]

    def hook(k):
        if k == E and not continue_learning:
            learner.set_parameter("learning", 0)
            learning[0] = False
        if k >= cfg.blend_learn_steps and learning[0]:
            H[0] = closed_loop_matrix(learner.read_local("W_bar"), cfg.gain)
            ctrl.set_parameter("H", H[0])
        ctrl.set_parameter("gamma", gamma_schedule(k, cfg))

    def observe(k, x, y, r):
        learner.set_inputs(x, y, r)
        learner.do_step(k * h, h)

    try:
        rec = rollout(
            ctrl,
            (E + cfg.blend_after_steps) * h,
            streams(cfg.seed)["blend"],
            noise=cfg.eval_noise,
            **rollout_world(cfg, cfg.eval_noise),
            hooks=[hook],
            observers=[observe],
            reward=cfg.reward,
        )
    finally:
        ctrl.close()
        learner.close()
    return rec, H[0]


def _phase_speed(rec, k0, k1):
    return float((rec.trunk[k1 - 1, 0] - rec.trunk[k0, 0]) / ((k1 - 1 - k0) * rec.h))


def run(cfg):
    """Both branches; returns {"curves": …, "gamma": …, "summary": …}."""
    L, E = cfg.blend_learn_steps, cfg.blend_end_steps
    P = designed(cfg)
    out = {"curves": {}, "summary": {}}
    for name, cont in (("frozen", False), ("continued", True)):
        rec, H = blend_run(cfg, cont)
        N = len(rec.t)
        after = rec.t[E] if E < N else rec.t[-1]
        out["curves"][name] = {"t": rec.t[::25], "x": rec.trunk[::25, 0]}
        out["summary"][name] = {
            "speed_designed_phase": _phase_speed(rec, 0, L),
            "speed_blend_phase": _phase_speed(rec, L, E),
            "speed_closed_loop_phase": _phase_speed(rec, E, N),
            "closed_loop": {**speed_ci(rec, after, cfg.window), **tripod_phase(rec, after)},
            "final_H": matrix_report(H, cfg, P),
            "upright": bool(np.min(rec.up) > 0),
        }
    out["gamma"] = [gamma_schedule(k, cfg) for k in range(0, E + cfg.blend_after_steps, 25)]
    return out


def describe(s):
    """The lines `homeo reproduce fig9` prints: the closed loop after the ramp, in both branches."""
    return "\n".join(
        describe_condition(f"closed loop, learning {k}", s[k]["closed_loop"]) for k in ("frozen", "continued")
    )


def plot(result, out_dir):
    """Trunk position against time for both branches, with γ on a second axis."""
    import matplotlib.pyplot as plt

    from sim.plots import save_figure

    fig, ax = plt.subplots(figsize=(10, 4.2))
    for name, c in result["curves"].items():
        s = result["summary"][name]["closed_loop"]["mean_speed"]
        ax.plot(c["t"], c["x"], label=f"{name} learning after γ = 1 (v = {s:.2f} m/s)")
    t = result["curves"]["frozen"]["t"]
    ax2 = ax.twinx()
    ax2.plot(t[: len(result["gamma"])], result["gamma"][: len(t)], "k--", lw=0.8, label="γ")
    ax2.set(ylabel="γ", ylim=(-0.05, 1.05))
    ax.set(xlabel="time (s)", ylabel="trunk x (m)", title="blending from P into the learned H")
    ax.legend(loc="upper left")
    return save_figure(fig, Path(out_dir) / "fig9_blending.png", 110)
