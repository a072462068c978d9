"""`homeo reproduce exploration` in fast mode: the summary holds, per candidate, the
coordination of its exploration, what Eq. 14 learns from it and how that walks, and its counts
agree with its per-seed numbers."""

import json

import numpy as np
import pytest

from homeo.errors import HomeoError


@pytest.fixture(scope="module")
def study(built_units, tmp_path_factory):
    from sim.experiments.reproduce import reproduce_correlation

    out = tmp_path_factory.mktemp("runs")
    folder, summary, figure = reproduce_correlation(
        "exploration",
        out=out,
        fast=True,
        settings=["candidates=hk_stiff,dep_lpz,dep_lpz_1nm,hk_legs_pd"],
    )
    return folder, summary, figure


def test_the_summary_has_every_number_per_candidate(study):
    folder, s, figure = study
    assert figure.is_file() and (folder / "config.toml").is_file() and (folder / "meta.json").is_file()
    on_disk = json.loads((folder / "summary.json").read_text())
    assert on_disk["fast"] is True and list(on_disk["table"]) == [
        "hk_stiff",
        "dep_lpz",
        "dep_lpz_1nm",
        "hk_legs_pd",
    ]
    for key in ("hk_stiff", "dep_lpz", "hk_legs_pd"):
        run = s["per_seed"][key]["0"]
        ph = run["phases"]  # the legs' phase locking: a symmetric 6 × 6 matrix in [0, 1], 1 on the diagonal
        plv = np.array(ph["phase_locking"])
        assert plv.shape == (6, 6) and np.allclose(plv, plv.T) and np.allclose(np.diag(plv), 1.0)
        assert ph["mean_phase_locking"] == pytest.approx(plv[np.triu_indices(6, 1)].mean(), abs=1e-12)
        ex = run["exploration"]
        for name in (
            "pc1_share",
            "pc1_shifted_baseline",
            "tripod_index",
            "dominant_frequency",
            "heading_speed",
        ):
            assert np.isfinite(ex[name])
        assert len(ex["leg_cycle_sense"]) == 6 and all(-1 <= v <= 1 for v in ex["leg_cycle_sense"])
        assert 1 / 12 <= ex["pc1_share"] <= 1
        # lag 0 = as printed; 3–10 the chosen lag's; 12–30 the second readout's
        assert {int(k) for k in run["lag_angles"]} == {0, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30}
        assert run["chosen"]["lag"] in (3, 4, 5, 6, 8, 10) and run["chosen_long"]["lag"] != 0
        assert run["printed"]["lag"] == 0 and run["chosen"]["lag"] != 0
        assert run["designed"]["heading_speed"] > 0.5  # P walks on both robots, even in 20 s


def test_counts_follow_from_the_per_seed_numbers(study):
    _, s, _ = study
    for key, t in s["table"].items():
        run = s["per_seed"][key]["0"]
        ex, chosen = run["exploration"], run["chosen"]
        coordinated = ex["tripod_index"] >= 1.0 or ex["pc1_share"] >= 0.3
        assert t["coordinated"] == int(coordinated) == int(ex["coordinated"])
        ref = max(run["designed"]["heading_speed"], run["designed_default_robot"]["heading_speed"])
        walks = chosen.get("heading_speed", 0.0) > 0.1 and chosen.get("heading_speed", 0.0) >= 0.5 * ref
        assert t["walks_own_robot"] == int(walks)
        if run["weak_robot"]:  # the weak-robot rule: H judged on the default robot too
            there = chosen["on_default_robot"]["heading_speed"]
            p_there = run["designed_default_robot"]["heading_speed"]
            walks = walks or (there > 0.1 and there >= 0.5 * p_there)
        assert t["walks"] == int(walks)
        # the second readout: the lag of 3–30 whose H's leading angle is nearest 0.8 rad
        angles = {int(k): v for k, v in run["lag_angles"].items() if int(k) != 0}
        assert run["chosen_long"]["lag"] == min(angles, key=lambda k: abs(angles[k] - 0.8))
        assert t["walks_long"] == int(run["chosen_long"]["walks"])
        assert t["meets_done_when"] == (coordinated and walks)
        assert t["median"]["pc1_share"] == ex["pc1_share"]


def test_the_stiff_robot_is_its_own_reference_and_the_lpz_robot_is_not(study):
    _, s, _ = study
    stiff, lpz = s["per_seed"]["hk_stiff"]["0"], s["per_seed"]["dep_lpz"]["0"]
    assert stiff["designed"] == stiff["designed_default_robot"]
    assert lpz["designed"] != lpz["designed_default_robot"]
    # the same seed, the same default robot, the same noise: P's run is the same in both tasks
    assert lpz["designed_default_robot"] == stiff["designed"]


def test_the_description_names_every_candidate(study):
    from sim.experiments.exploration import describe

    _, s, _ = study
    text = describe(s)
    assert "homeokinesis, stiff position servo" in text and "DEP, LpzRobots servo" in text
    assert "meets the study's criteria (coordinated and walks, each in" in text


def test_an_unknown_candidate_is_a_one_line_error():
    from sim.experiments.correlation import make_config
    from sim.experiments.exploration import selected

    with pytest.raises(HomeoError) as e:
        selected(make_config(candidates="hk_stiff,dep_soft"))
    assert "unknown 'dep_soft'" in str(e.value) and "\n" not in str(e.value)


def test_full_mode_runs_ten_minutes_on_seeds_0_to_5():
    from sim.experiments.registry import EXPERIMENTS
    from sim.experiments.reproduce import experiment_settings

    full = experiment_settings(EXPERIMENTS["exploration"], False)
    assert full["seeds"] == 6 and full["explore_seconds"] >= 600.0 and full["eval_seconds"] == 140.0
    assert "seeds" not in experiment_settings(EXPERIMENTS["exploration"], True)


def test_the_weak_robot_rule_runs_H_on_the_default_robot_only_where_P_does_not_walk(study):
    _, s, _ = study
    weak = s["per_seed"]["dep_lpz_1nm"]["0"]
    assert weak["designed"]["heading_speed"] < 0.1  # P does not walk on LpzRobots' own 1 N·m
    assert weak["weak_robot"] and s["table"]["dep_lpz_1nm"]["weak_robot"] == 1
    for name in ("chosen", "printed"):
        there = weak[name]["on_default_robot"]
        p_there = weak["designed_default_robot"]["heading_speed"]
        assert there["over_designed"] == pytest.approx(there["heading_speed"] / p_there)
        assert weak[name]["walks"] == (weak[name]["walks_own_robot"] or there["walks"])
    for key in ("hk_stiff", "dep_lpz"):  # P walks on these: no extra closed loop
        run = s["per_seed"][key]["0"]
        assert not run["weak_robot"] and "on_default_robot" not in run["chosen"]


def test_the_fast_exploration_is_one_slice_of_the_per_minute_course(study):
    _, s, _ = study
    for key, runs in s["per_seed"].items():
        pm = runs["0"]["per_minute"]
        assert pm["spans"] == [[0.0, 30.0]] and len(pm["pc1_share"]) == 1
        assert s["table"][key]["per_minute_median"]["pc1_share"] == pm["pc1_share"]


def test_per_minute_sees_a_shared_sine_fade_into_independent_noise():
    """Four minutes at 50 Hz: in the first two every joint is one 0.5 Hz sine (with its own gain)
    plus a little noise — PC1 share near 1, far above its shifted-joints baseline; in the last two
    the joints are independent white noise — PC1 share near 1/12 (the largest eigenvalue of a
    12-variable sample covariance of 3000 rows: ≈ (1 + √(12/3000))² / 12 ≈ 0.094)."""
    from sim.experiments.exploration import per_minute

    h, rng = 0.02, np.random.default_rng(0)
    t = np.arange(int(round(240 / h))) * h
    gains = np.linspace(0.5, 1.5, 12)
    q = 0.05 * rng.standard_normal((len(t), 12))
    half = len(t) // 2
    q[:half] += np.sin(2 * np.pi * 0.5 * t[:half])[:, None] * gains
    pm = per_minute(q, h, np.random.default_rng(1))
    assert pm["spans"] == [[0.0, 60.0], [60.0, 120.0], [120.0, 180.0], [180.0, 240.0]]
    pc1, shifted = pm["pc1_share"], pm["pc1_shifted_baseline"]
    assert min(pc1[:2]) > 0.95 and max(pc1[2:]) < 0.11
    # shifted apart, twelve equal-frequency sines span two dimensions (sin, cos): about half
    assert all(0.4 < b < 0.75 for b in shifted[:2])
    assert all(abs(b - p) < 0.02 for b, p in zip(shifted[2:], pc1[2:]))  # noise has no relation to lose


def test_windows_keep_a_remainder_of_at_least_half_a_minute():
    from sim.experiments.exploration import windows

    assert [(w.start, w.stop) for w in windows(3000 * 4 + 1400, 0.02)] == [
        (0, 3000),
        (3000, 6000),
        (6000, 9000),
        (9000, 12000),
    ]
    assert len(windows(3000 * 4 + 1500, 0.02)) == 5
    assert [(w.start, w.stop) for w in windows(1000, 0.02)] == [(0, 1000)]  # shorter than a minute


def test_the_plain_command_runs_every_candidate():
    from sim.experiments.correlation import make_config
    from sim.experiments.exploration import BY_KEY, CANDIDATES, selected
    from sim.experiments.registry import EXPERIMENTS
    from sim.experiments.reproduce import experiment_settings

    exp = EXPERIMENTS["exploration"]
    for fast in (False, True):
        keys = [c.key for c in selected(make_config(fast, **experiment_settings(exp, fast)))]
        assert keys == [c.key for c in CANDIDATES] and len(keys) == 14
    new, old = BY_KEY["dep_lpz_1nm"], BY_KEY["dep_lpz"]
    assert new.robot == {**old.robot, "max_torque": 1.0} and old.robot["max_torque"] == 3.0
    assert (new.rule, new.params, new.noise) == (old.rule, old.params, old.noise)
