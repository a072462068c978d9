"""`homeo reproduce guided` in fast mode, and the guided homeokinetic rule it runs: with neither
blending nor reward it is the base rule step for step; its blend and its modulation are the
formulas of homeo/guided.py computed here from the base rule's own state."""

import json

import numpy as np
import pytest

from homeo.errors import HomeoError


@pytest.fixture(scope="module")
def study(built_units, tmp_path_factory):
    from sim.experiments.reproduce import reproduce_correlation

    out = tmp_path_factory.mktemp("runs")
    return reproduce_correlation(
        "guided",
        out=out,
        fast=True,
        settings=[
            "candidates=legs_reward_iterate,once,iterate,contact_stiff,contact_compliant,contact_reward_iterate"
        ],
    )


def test_the_summary_reports_the_default_candidates_rounds_and_speeds(study):
    folder, s, figure = study
    assert figure.is_file() and (folder / "config.toml").is_file() and (folder / "meta.json").is_file()
    on_disk = json.loads((folder / "summary.json").read_text())
    assert on_disk["fast"] is True and on_disk["candidate"] == "legs_reward_iterate"
    run = s["per_seed"]["legs_reward_iterate"]["0"]
    assert on_disk["final_speed"] == run["final_speed"] == run["rounds"][-1]["closed_loop"]["mean_speed"]
    assert on_disk["designed_speed"] == run["designed"]["mean_speed"] > 0.5  # P walks, even in 12 s
    assert [r["round"] for r in on_disk["rounds"]] == [1, 2]  # fast mode: two rounds
    assert on_disk["rounds"][0]["gamma"] == 0.0 and on_disk["rounds"][1]["gamma"] == 0.5
    assert len(s["per_seed"]["once"]["0"]["rounds"]) == 1
    # one round of a candidate is the first round of its iterated form: the same rule, seeds, noise
    first = [s["per_seed"][k]["0"]["rounds"][0] for k in ("once", "iterate")]
    assert json.dumps(first[0], sort_keys=True) == json.dumps(first[1], sort_keys=True)


def test_the_verdicts_follow_from_the_speeds(study):
    _, s, _ = study
    for key, t in s["table"].items():
        run = s["per_seed"][key]["0"]
        v, d = run["final_speed"], run["designed_speed"]
        assert run["walks"] == (v > 0.1 and v >= 0.5 * d)
        assert t["walks"] == int(run["walks"]) and t["final_speeds"] == [v]
        H = np.array(run["final_H"])
        from homeo.correlation import rotation_sense, tripod_structure

        assert run["rotation_sense"] == pytest.approx(rotation_sense(H))
        assert run["tripod_signs"] == round(30 * tripod_structure(H)["agreement"])
        # the chosen lag is the one whose H's leading angle is nearest the target, per round
        for r in run["rounds"]:
            angles = {int(k): a for k, a in r["lag_angles"].items()}
            assert r["lag"] == min(angles, key=lambda k: abs(angles[k] - 0.8))
    assert s["winner"] in s["table"]


def test_the_contact_candidates_explore_with_18_inputs_and_read_out_12_by_12(study):
    _, s, _ = study
    for key in ("contact_stiff", "contact_compliant", "contact_reward_iterate"):
        assert s["candidates"][key]["contact"] is True
        run = s["per_seed"][key]["0"]
        assert [r["round"] for r in run["rounds"]] == [1, 2]
        for r in run["rounds"]:
            share = r["exploration"]["foot_on_floor"]  # each foot's time on the floor, last half
            assert len(share) == 6 and all(0.0 <= v <= 1.0 for v in share) and max(share) > 0.0
        assert np.array(run["final_H"]).shape == (12, 12)
    assert "contact" not in s["candidates"]["iterate"]
    assert "foot_on_floor" not in s["per_seed"]["iterate"]["0"]["rounds"][0]["exploration"]
    # the contact inputs change the exploration: not the 12-joint explorer's first round
    ours, theirs = (s["per_seed"][k]["0"]["rounds"][0]["exploration"] for k in ("contact_stiff", "iterate"))
    assert ours["pc1_share"] != theirs["pc1_share"]
    # each candidate's designed matrix runs on its own body: the PD body's differs from the stiff one's
    designed = {k: s["per_seed"][k]["0"]["designed_speed"] for k in ("contact_compliant", "contact_stiff")}
    assert designed["contact_stiff"] == s["per_seed"]["iterate"]["0"]["designed_speed"]
    assert designed["contact_compliant"] != designed["contact_stiff"]


def test_the_contact_rule_blends_h_on_the_joints_only():
    from homeo.guided import GuidedHomeokinetic
    from homeo.homeokinetic import Homeokinetic

    rng = np.random.default_rng(5)
    H = rng.normal(size=(12, 12)) * 0.3
    padded = np.hstack([H, np.zeros((12, 6))])  # as one_task blends a 12 × 12 H into the 18-input rule
    guided = GuidedHomeokinetic(18, 12, "homeokinetic", {"eps_C": 0.1}, H=padded, gamma=0.5)
    twin = Homeokinetic(18, 12, eps_C=0.1)
    for _ in range(50):
        x = np.concatenate([np.tanh(rng.normal(size=12)), rng.integers(0, 2, 6).astype(float)])
        twin.step(x)
        y = np.tanh(0.5 * (twin.C @ x + twin.c) + 0.5 * (H @ x[:12]))
        twin.y_prev = y.copy()
        assert np.allclose(guided.step(x), y, atol=1e-12)


def test_the_winner_is_most_walks_then_the_ratio_then_the_shorter_time():
    from sim.experiments.guided import winner

    def t(walks, ratio, seconds):
        return {"walks": walks, "median_over_designed": ratio, "simulated_seconds": seconds}

    assert winner({"a": t(3, 0.9, 100), "b": t(4, 0.1, 900)}) == "b"
    assert winner({"a": t(4, 0.9, 900), "b": t(4, 0.8, 100)}) == "a"
    assert winner({"a": t(4, 0.9, 900), "b": t(4, 0.9, 100)}) == "b"
    # a ratio the designed matrix cannot give (it does not walk on that body) ranks below any number
    assert winner({"a": t(0, float("nan"), 100), "b": t(0, -0.2, 900)}) == "b"
    assert winner({"b": t(0, -0.2, 900), "a": t(0, float("nan"), 100)}) == "b"


def test_without_blend_or_reward_the_guided_rule_is_the_base_rule():
    from homeo.guided import GuidedHomeokinetic
    from homeo.homeokinetic_legs import HomeokineticLegs

    rng = np.random.default_rng(3)
    guided = GuidedHomeokinetic(12, 12, "homeokinetic_legs", {"eps_C": 0.2, "seed": 5})
    base = HomeokineticLegs(12, 12, eps_C=0.2, seed=5)
    for _ in range(200):
        x = np.tanh(rng.normal(size=12))
        assert np.array_equal(guided.step(x, r=rng.normal()), base.step(x))


def test_the_blend_and_the_modulation_are_the_documented_formulas():
    from homeo.guided import GuidedHomeokinetic
    from homeo.homeokinetic import Homeokinetic

    rng = np.random.default_rng(4)
    H = rng.normal(size=(12, 12)) * 0.3
    guided = GuidedHomeokinetic(12, 12, "homeokinetic", {"eps_C": 0.1}, H=H, gamma=0.4, beta=5.0)
    twin = Homeokinetic(12, 12, eps_C=0.1)  # the base rule, fed the same commands by hand
    r_bar = 0.0
    for _ in range(100):
        x, r = np.tanh(rng.normal(size=12)), rng.normal() * 0.3
        r_bar += (r - r_bar) / 50.0
        twin.set_param("eps_C", 0.1 * (1.0 - np.tanh(5.0 * r_bar)))
        twin.step(x)
        y = np.tanh((1.0 - 0.4) * (twin.C @ x + twin.c) + 0.4 * (H @ x))
        twin.y_prev = y.copy()  # the model learns from the command sent
        assert np.allclose(guided.step(x, r=r), y, atol=1e-12)
    assert np.allclose(guided.inspect()["C"], twin.C, atol=1e-12)


def test_bad_input_is_one_line():
    from homeo.guided import GuidedHomeokinetic
    from sim.experiments.correlation import make_config
    from sim.experiments.guided import selected

    with pytest.raises(HomeoError) as e:
        selected(make_config(candidates="iterate,tripod"))
    assert "unknown 'tripod'" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(HomeoError, match="needs a matrix H"):
        GuidedHomeokinetic(12, 12, gamma=0.5)
    with pytest.raises(HomeoError, match="base 'dep'"):
        GuidedHomeokinetic(12, 12, "dep")
