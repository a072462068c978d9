"""The pre-training study (sim.experiments.pretraining): its drop metric on known curves, that its
'printed' candidate is exactly Fig. 3's condition H, and one-line errors for bad settings."""

import dataclasses

import numpy as np
import pytest

from homeo.errors import HomeoError
from sim.experiments import fig3 as fig3_mod
from sim.experiments import pretraining as study

pytestmark = pytest.mark.usefixtures("built_units")


def test_switch_drop_on_a_known_curve():
    class Run:
        t = np.arange(1, 21) * 5.0  # windows ending at 5 … 100 s
        v5 = np.r_[np.full(10, -0.4), np.full(10, 0.1)]  # |v5| 0.4 before the switch at 50 s, 0.1 after
        switch_time = 50.0

    assert study.switch_drop(Run, 20.0) == pytest.approx(0.1 - 0.4)
    assert study.switch_speeds(Run, 20.0) == pytest.approx((0.4, 0.1))  # before, after
    Run.v5 = np.r_[np.full(10, -0.4), np.full(5, 0.1), np.full(5, -0.3)]  # 0.1 over 50–75 s, 0.3 over 75–100
    assert study.switch_speeds(Run, 50.0) == pytest.approx((0.4, 0.2))
    assert study.switch_speeds(Run, 25.0) == pytest.approx((0.4, 0.1))


def test_candidates_change_only_the_actor_critic_settings_of_H():
    task = study.PretrainingConfig().figure.task
    assert task.pretrain == 600.0  # the study's base: the seed's set-up
    gain = study.candidate_task(task, "gain")
    assert gain.actor_critic == {"switch_gain": 1.3}
    assert dataclasses.replace(gain, actor_critic={}) == task
    early = study.candidate_task(task, "early")
    assert early.pretrain == 300.0 and dataclasses.replace(early, pretrain=task.pretrain) == task
    # rounds 2 and 3: the propagation against a baseline, negated or reflected, all switched at 300 s
    for name, mode, opposite in (
        ("early_mean_V", 1, 0),
        ("early_visited_V", 2, 0),
        ("reflect_mean", 1, 1),
        ("reflect_visited", 2, 1),
        ("early_advantage", 3, 0),  # round 3: the advantage along the pre-training trajectory
    ):
        c = study.candidate_task(task, name)
        assert c.pretrain == 300.0
        assert c.actor_critic == {"propagate_mode": mode, **({"propagate_opposite": 1} if opposite else {})}
        assert dataclasses.replace(c, actor_critic={}) == early


def test_bad_candidate_is_one_line():
    with pytest.raises(HomeoError, match="candidates: unknown \\['nope'\\]"):
        study.PretrainingConfig(candidates=("printed", "nope")).check()


@pytest.mark.xdist_group("fig3_fast")
def test_the_early_candidate_is_fig3s_default_and_printed_is_the_seeds_setup(tmp_path, fig3_fast):
    """The study's 'early' H runs are Fig. 3's default H (switch at half the base pre-training), its
    'printed' H runs are Fig. 3 with the seed's switch time; R is Fig. 3's R (fast mode). (Fig. 3's
    default, `fig3_fast`, ran on two local workers, the rest here.)"""
    config, runs = study.run(study.PretrainingConfig.fast())
    figure = fig3_fast
    seeds_setup = fig3_mod.fig3(fig3_mod.Fig3Config.fast(pretrain=20.0))
    for name, other in (("early", figure), ("printed", seeds_setup)):
        for ours, theirs in zip(runs[name], other.runs["H"]):
            np.testing.assert_array_equal(ours.v5, theirs.v5)
        for ours, theirs in zip(runs["R"], other.runs["R"]):
            np.testing.assert_array_equal(ours.v5, theirs.v5)
    assert runs["early"][0].switch_time == 10.0 and runs["printed"][0].switch_time == 20.0
    summary = study.summarise_study(config, runs, tmp_path)
    assert (tmp_path / "fig3_early.png").is_file()
    row = summary["candidates"]["early"]
    assert row["final_mean"] == fig3_mod.summarise(figure)["final_speed_mean"]
    assert len(row["switch_drop"]) == 2 and all(np.isfinite(row["switch_drop"]))
    assert all(probe["amplitude"][0] >= 0 for probe in row["final_actor"])
    assert "early" in study.describe(summary)


def test_candidates_are_chosen_with_set_and_a_wrong_one_is_one_line(tmp_path):
    from sim.experiments.reproduce import reproduce

    with pytest.raises(HomeoError, match="candidates: unknown \\['nope'\\]"):
        reproduce("pretraining", out=tmp_path, fast=True, settings=["candidates=static,nope"])
    assert not any(tmp_path.rglob("summary.json"))  # refused before anything ran


def test_frozen_actor_tells_a_resting_leg_from_a_circling_one():
    """A zero actor holds the leg at rest (stuck); a rotating field, z(c) = 2 R(60°) c at every
    centre c (the shape homeokinesis fits), makes it circle with a clear sense of rotation."""
    from sim.experiments.low_dim import LowDimConfig, actor_net, config_dict

    task = LowDimConfig()
    rest = study.frozen_actor((config_dict(task), np.zeros((2, 49))))
    assert rest["stuck"] and max(rest["amplitude"]) < 0.01 and abs(rest["speed"]) < 0.05
    a = np.radians(60.0)
    R = 2.0 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    W = (actor_net(task).centres @ R.T).T  # command (lift, swing) at each centre (lift, swing)
    turning = study.frozen_actor((config_dict(task), W))
    assert not turning["stuck"] and min(turning["amplitude"]) > 0.1 and abs(turning["sense"]) > 0.5
    mirrored = study.frozen_actor((config_dict(task), (actor_net(task).centres @ R).T))  # R(−60°)
    assert np.sign(mirrored["sense"]) == -np.sign(turning["sense"])
