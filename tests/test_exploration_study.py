"""`homeo reproduce exploration` in fast mode (issue 14): the summary holds, per candidate, the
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
        "exploration", out=out, fast=True, workers=1, settings=["candidates=hk_stiff,dep_lpz"]
    )
    return folder, summary, figure


def test_the_summary_has_every_number_per_candidate(study):
    folder, s, figure = study
    assert figure.is_file() and (folder / "config.toml").is_file() and (folder / "meta.json").is_file()
    on_disk = json.loads((folder / "summary.json").read_text())
    assert on_disk["fast"] is True and list(on_disk["table"]) == ["hk_stiff", "dep_lpz"]
    for key in ("hk_stiff", "dep_lpz"):
        run = s["per_seed"][key]["0"]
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
        assert {int(k) for k in run["lag_angles"]} == {0, 3, 4, 5, 6, 8, 10}  # lag 0 = as printed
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
        assert t["walks"] == int(walks)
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
    assert "meets issue 14's done-when" in text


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
