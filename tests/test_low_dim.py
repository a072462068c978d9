"""The low-dimensional task through the master, the Fig. 2/3 pipeline in fast mode, and sweeps that
give the same results with 1 and 2 worker processes and through a Dask LocalCluster."""

import json
import subprocess
import sys

import distributed
import numpy as np
import pytest

from homeo.errors import HomeoError
from sim.experiments import fig2 as fig2_mod
from sim.experiments import fig3 as fig3_mod
from sim.experiments.low_dim import LowDimConfig, config_dict, run_condition, run_task
from sim.sweep import Sweep, map_tasks

SHORT = LowDimConfig(duration=10.0, pretrain=5.0)


def _same(a, b):
    return (
        np.array_equal(a.v5, b.v5)
        and np.array_equal(a.W_A_final, b.W_A_final)
        and np.array_equal(a.w_V_final, b.w_V_final)
        and a.switch_time == b.switch_time
    )


def test_condition_H_switches_on_the_same_time_axis_and_is_deterministic():
    a = run_condition(SHORT, 3, "H")
    b = run_condition(SHORT, 3, "H")
    assert _same(a, b)
    assert a.switch_time == 5.0 and np.allclose(a.t, np.arange(1, 3) * 5.0)
    assert a.flipped == 0  # r = |v| ≥ 0: V > 0 at every centre, the propagation keeps everything
    assert np.all(a.w_V_switch > 0)
    # pre-training fitted the actor (it moved away from the random start) and the driver learned
    assert np.max(np.abs(a.W_A_switch - a.W_A_init)) > 0.05
    assert not np.allclose(a.C_switch, np.eye(2))
    r = run_condition(SHORT, 3, "R")
    assert np.array_equal(r.W_A_init, a.W_A_init)  # the two conditions share the initial actor
    assert r.switch_time == 0.0 and r.flipped == -1


def test_a_tipped_robot_is_put_back_and_the_run_continues():
    """reset_up 1.01 counts every window as tipped: the robot is restored to rest after each one,
    the learners keep their weights, the times are recorded, and it is deterministic."""
    cfg = LowDimConfig(duration=15.0, pretrain=5.0, reset_up=1.01)
    a, b = run_condition(cfg, 1, "H"), run_condition(cfg, 1, "H")
    assert a.resets == (5.0, 10.0, 15.0) and _same(a, b)
    never = run_condition(LowDimConfig(duration=15.0, pretrain=5.0, reset_up=-1.0), 1, "H")
    assert (
        never.resets == () and np.array_equal(never.v5[:1], a.v5[:1]) and not np.array_equal(never.v5, a.v5)
    )


def test_numpy_and_fmu_drivers_both_run():
    cfg = LowDimConfig(duration=10.0, pretrain=5.0, backends={"homeokinetic": "numpy", "actor_critic": "fmu"})
    a = run_condition(cfg, 0, "H")
    b = run_condition(SHORT, 0, "H")
    assert a.v5.shape == b.v5.shape and np.all(np.isfinite(a.v5)) and np.all(np.isfinite(b.v5))


def test_actor_critic_unit_in_the_loop_matches_numpy_through_pretraining():
    """Learner 'fmu' (the ActorCritic2 unit in the master, the default) vs 'numpy': during pre-training the same
    driver moves the robot, so the physics is identical and the learned weights agree to rounding.
    After the switch the learner drives: 1e-17 differences grow through the contacts (chaos), so
    the runs are compared only up to the switch."""
    a = run_condition(
        LowDimConfig(duration=10.0, pretrain=5.0, backends={"homeokinetic": "fmu", "actor_critic": "numpy"}),
        2,
        "H",
    )
    b = run_condition(SHORT, 2, "H")  # the default: the ActorCritic2 unit
    assert np.array_equal(a.v5[:1], b.v5[:1]) and np.array_equal(a.C_switch, b.C_switch)
    assert np.max(np.abs(a.W_A_switch - b.W_A_switch)) < 1e-12
    assert np.max(np.abs(a.w_V_switch - b.w_V_switch)) < 1e-12 and a.fit_error == pytest.approx(
        b.fit_error, abs=1e-14
    )
    assert np.array_equal(a.W_A_init, b.W_A_init)


def test_bad_settings_are_one_line_errors():
    with pytest.raises(HomeoError, match="switch"):
        LowDimConfig(switch="sometimes").check()
    with pytest.raises(HomeoError, match="pretrain"):
        LowDimConfig(duration=10.0, pretrain=20.0).check()
    with pytest.raises(HomeoError, match="window"):
        LowDimConfig(window=0.015).check()
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "reproduce", "fig3", "--fast", "--seeds", "1"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--seeds" in r.stderr


def test_sweep_results_do_not_depend_on_workers_or_dask():
    task = config_dict(SHORT)
    tasks = [(task, s, c) for s in (0, 1) for c in ("R", "H")]
    here = map_tasks(run_task, tasks)
    one = map_tasks(run_task, tasks, Sweep(workers=1))
    two = map_tasks(run_task, tasks, Sweep(workers=2))
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = map_tasks(run_task, tasks, Sweep(scheduler=cluster.scheduler_address))
    for a, b, c, d in zip(one, two, dask, here):
        assert _same(a, b) and _same(a, c) and _same(a, d)
    assert not _same(one[0], one[2])  # different seeds differ


@pytest.mark.xdist_group("fig3_fast")
def test_fast_pipeline_fig2_and_fig3(tmp_path, fig3_fast):
    """Fig. 2, and Fig. 3 on two local workers (`fig3_fast`, shared with test_pretraining), written
    as figures and summaries."""
    res2 = fig2_mod.fig2(fig2_mod.Fig2Config.fast())
    s2, p2 = fig2_mod.write_fig2(res2, tmp_path / "fig2")
    assert p2.is_file() and p2.stat().st_size > 10000
    toy, walk = s2["rewards"]["lift"], s2["rewards"]["speed"]
    assert walk["flipped_centres"] == 0 and walk["V_range"][0] > 0  # |v| ≥ 0: V > 0 everywhere
    assert 0 < toy["flipped_centres"] < toy["of_centres"]  # the toy reward changes sign
    s3, p3 = fig3_mod.write_fig3(fig3_fast, tmp_path / "fig3")
    assert p3.is_file()
    saved = json.loads((tmp_path / "fig3" / "summary.json").read_text())
    assert saved["per_seed"]["H"][0]["switch_time"] == 10.0  # Fig. 3 switches at half the seed's time
    assert 0.0 <= saved["mann_whitney_p"] <= 1.0 and -1.0 <= saved["cliffs_delta"] <= 1.0


def test_fig3_statistics_against_hand_computed_values():
    """Time to threshold, final speed and Cliff's δ on synthetic curves with known answers."""
    t = np.arange(1, 21) * 5.0

    class Run:
        def __init__(self, v5, switch=0.0, seed=0):
            self.t, self.v5, self.switch_time, self.seed = t, np.asarray(v5, float), switch, seed
            self.flipped, self.fit_error, self.up_min = 0, 0.0, np.ones(20)

    ramp = Run(np.r_[np.zeros(10), np.full(10, -0.5)])  # backward walker: |v5| counts
    assert fig3_mod.final_speed(ramp, 25.0) == 0.5
    # 10 s spans (2 windows): the first span with mean ≥ 0.25 ends at window 11 (t = 55 s)
    assert fig3_mod.time_to_threshold(ramp, 0.25, 10.0, 5.0) == 55.0
    assert fig3_mod.time_to_threshold(ramp, 0.25, 10.0, 5.0, after=70.0) == 80.0
    assert fig3_mod.time_to_threshold(ramp, 0.9, 10.0, 5.0) is None
    cfg = fig3_mod.Fig3Config(
        seeds=3, task=LowDimConfig(duration=100.0, pretrain=50.0), final=25.0, smooth=10.0
    )
    runs = {
        "R": [Run(np.full(20, v), seed=i) for i, v in enumerate((0.1, 0.2, 0.3))],
        "H": [Run(np.full(20, v), 50.0, i) for i, v in enumerate((0.25, 0.4, 0.5))],
    }
    s = fig3_mod.summarise(fig3_mod.Fig3Result(cfg, runs))
    # U_H = pairs (h, r) with h > r: 0.25 beats 0.1, 0.2; 0.4 and 0.5 beat all three → 8 of 9
    assert s["mann_whitney_U_H_vs_R"] == 8.0
    assert s["cliffs_delta"] == pytest.approx(2 * 8 / 9 - 1)
    assert s["threshold"] == pytest.approx(0.9 * 0.2)
    assert [r["time_to_threshold"] for r in s["per_seed"]["R"]] == [None, 10.0, 10.0]
    # times (never = 100 s): R [100, 10, 10], H [10, 10, 10]; U_H counts H sooner as losses:
    # H's 10 s ties R's two 10 s (½ each) and loses to nothing, beats none → U_H = 3 × (0 + ½ + ½) = 3
    assert s["time_to_threshold_median"] == {"R": 10.0, "H": 10.0}
    assert s["time_mann_whitney_U_H_vs_R"] == 3.0
    assert s["time_cliffs_delta"] == pytest.approx(2 * 3 / 9 - 1)
    assert s["time_to_threshold_ratio_H_R"] == 1.0


def test_reproduce_fig2_writes_config_meta_and_summary(tmp_path):
    import tomllib

    from sim.experiments.reproduce import reproduce

    text = reproduce("fig2", out=tmp_path, fast=True)
    (folder,) = (tmp_path / "fig2").iterdir()
    assert "propagation negated" in text
    config = tomllib.loads((folder / "config.toml").read_text())
    meta = json.loads((folder / "meta.json").read_text())
    assert config["units"]["actor_critic"]["backend"] == "fmu" and config["experiment"]["pretrain"] == 20.0
    assert set(meta["units"]) == {"homeokinetic2", "actor_critic2"}
    assert all(len(u["sha256"]) == 64 for u in meta["units"].values())
    assert json.loads((folder / "summary.json").read_text())["rewards"]


def test_reproduce_fig2_on_the_numpy_backend_and_bad_settings(tmp_path):
    import tomllib

    from sim.experiments.reproduce import reproduce

    reproduce("fig2", out=tmp_path, fast=True, settings=["backend=numpy"])
    (folder,) = (tmp_path / "fig2").iterdir()
    config = tomllib.loads((folder / "config.toml").read_text())
    meta = json.loads((folder / "meta.json").read_text())
    assert [config["units"][u]["backend"] for u in ("homeokinetic", "actor_critic")] == ["numpy", "numpy"]
    assert "fmu" not in config["units"]["actor_critic"]  # the numpy backend runs no FMU
    assert meta["units"] == {} and set(meta["backends"].values()) == {"numpy"}
    with pytest.raises(HomeoError, match="unknown key 'eps_W'; expected one of seed, control_interval"):
        reproduce("fig2", out=tmp_path, fast=True, settings=["eps_W=1"])
    with pytest.raises(
        HomeoError, match="--set 'backend=c': backend: expected one of 'fmu', 'numpy', got 'c'"
    ):
        reproduce("fig2", out=tmp_path, fast=True, settings=["backend=c"])
    with pytest.raises(HomeoError, match="experiment.driver: this key is now units.homeokinetic.backend"):
        reproduce("fig2", out=tmp_path, fast=True, settings=["experiment.driver=numpy"])


def test_actor_critic_settings_reach_the_run_and_the_panel(tmp_path):
    """`--set actor_critic.propagate_mode=1` propagates against the mean of V: for the walking
    reward (V > 0 everywhere) it negates centres where the printed rule negates none, and panel (d)
    marks exactly the centres `propagate` negated. Unknown names and values out of range: one line."""
    from homeo.actor_critic import propagate
    from sim.config import read_sets
    from sim.experiments.reproduce import low_dim_config, low_dim_keys, reproduce

    def configured(*settings):
        return low_dim_config("fig2", True, read_sets(settings, low_dim_keys("fig2")))

    base = fig2_mod.Fig2Config.fast()
    task = configured("actor_critic.propagate_mode=1", "units.actor_critic.parameters.eta_V=0.5").task
    assert task.actor_critic == {**base.task.actor_critic, "propagate_mode": 1, "eta_V": 0.5}
    res = fig2_mod.fig2(configured("actor_critic.propagate_mode=1"))
    walk = res.maps["speed"]
    _, mask = propagate(walk["W_learned"], walk["w_V"], res.net, 1)
    assert np.array_equal(walk["flipped_mask"], mask) and 0 < walk["flipped"] == mask.sum() < res.net.K
    with pytest.raises(HomeoError, match="unknown key 'actor_critic.nope'; expected a parameter of"):
        reproduce("fig2", out=tmp_path, fast=True, settings=["actor_critic.nope=1"])
    with pytest.raises(HomeoError, match=r"propagate_mode: expected a finite value in \[0, 3\], got 4"):
        reproduce("fig2", out=tmp_path, fast=True, settings=["actor_critic.propagate_mode=4"])


def test_panel_d_under_mode_3_flips_where_the_observers_advantage_is_negative():
    """Fig. 2's map of one observer with propagate_mode 3: the numpy rule and the ActorCritic2 unit,
    fed the same 20 s of pre-training inputs, mark the same centres, those where the advantage each
    one accumulated (its attribute or the unit's local `advantage`) is negative."""
    from sim.experiments.low_dim import actor_critic_params, actor_net, critic_reward, learner

    rng = np.random.default_rng(1)
    t = np.arange(2000) * 0.01
    x = np.stack([0.7 * np.sin(1.3 * t), 0.7 * np.cos(0.9 * t)], 1) + 0.05 * rng.standard_normal((2000, 2))
    y_prev = np.vstack([np.zeros(2), np.tanh(1.2 * x[:-1])])
    reward = critic_reward("lift")
    maps, advantages = {}, {}
    for backend in ("numpy", "fmu"):
        task = LowDimConfig(
            backends={"homeokinetic": "fmu", "actor_critic": backend},
            actor_critic={"propagate_mode": 3, "advantage_tau": 5.0},
        )
        ac = learner(task, 7, 0, reward, "observer")
        W_init = np.array(ac.W_A)
        for k in range(len(t)):
            if backend == "numpy":
                ac.step(x[k], y_prev[k], reward(x[k], 0.0))
            else:
                ac.set_inputs(x[k], y_prev[k], 0.0)
                ac.do_step(t[k], 0.01)
        advantages[backend] = np.array(ac.advantage if backend == "numpy" else ac.read_local("advantage"))
        maps[backend] = fig2_mod._critic_map(ac, W_init, actor_net(task), actor_critic_params(task))
        if backend == "fmu":
            ac.close()
    np.testing.assert_allclose(advantages["fmu"], advantages["numpy"], rtol=1e-12, atol=1e-15)
    for backend, m in maps.items():
        assert np.array_equal(m["flipped_mask"], advantages[backend] < 0), backend
        assert 0 < m["flipped"] < 49
    assert np.array_equal(maps["fmu"]["flipped_mask"], maps["numpy"]["flipped_mask"])


def test_reflected_propagation_reaches_panel_d():
    """`--set actor_critic.propagate_opposite=1`: panel (d) holds, at the centres below the
    reference, the columns `homeo.actor_critic.reflect` gives (2c − u about each centre, computed
    here from the learned actor alone), and the learned columns everywhere else."""
    from homeo.actor_critic import propagate, reflect
    from sim.config import read_sets
    from sim.experiments.reproduce import low_dim_config, low_dim_keys

    sets = ("actor_critic.propagate_mode=1", "actor_critic.propagate_opposite=1")
    res = fig2_mod.fig2(low_dim_config("fig2", True, read_sets(sets, low_dim_keys("fig2"))))
    walk = res.maps["speed"]
    _, mask = propagate(walk["W_learned"], walk["w_V"], res.net, 1)
    assert 0 < mask.sum() < res.net.K and walk["opposite"] == "reflected"
    want = reflect(walk["W_learned"], res.net.centres)
    assert np.array_equal(walk["W_propagated"][:, mask], want[:, mask])
    assert np.array_equal(walk["W_propagated"][:, ~mask], walk["W_learned"][:, ~mask])
    assert not np.allclose(want[:, mask], -walk["W_learned"][:, mask])  # not the negation
