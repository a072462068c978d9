"""The high-dimensional experiment on the real hexapod: the designed matrix walks, Eq. 13 on its
walk recovers its structure, the record's bookkeeping, determinism, and every figure in fast mode."""

import json

import numpy as np
import pytest

from homeo.correlation import CorrelationLearner, leading_angle, sign_agreement, tripod_structure
from homeo.linear_controller import LinearController, closed_loop_matrix, designed_matrix, normalise
from sim.experiments.correlation import NO_REWARD, make_config
from sim.experiments.registry import CORRELATION as FIGURES
from sim.experiments.reproduce import reproduce_correlation as reproduce
from sim.rollout import rollout


def walk(P, seconds=40.0, seed=0, **kw):
    return rollout(LinearController(12, 12, H=normalise(P, 2.0)), seconds, seed, **kw)


def test_designed_matrix_walks_forward_in_closed_loop_and_reversed_walks_backward():
    fwd = walk(designed_matrix(0.8, 0.5))
    assert fwd.mean_speed(10.0) > 0.5
    assert np.min(fwd.up) > 0.9
    k = int(10.0 / fwd.h)
    fr_ml = np.corrcoef(fwd.feet[k:, 0], fwd.feet[k:, 1])[0, 1]  # same tripod: in phase
    fr_fl = np.corrcoef(fwd.feet[k:, 0], fwd.feet[k:, 2])[0, 1]  # other tripod: anti-phase
    assert fr_ml > 0.9 and fr_fl < -0.5
    assert walk(designed_matrix(-0.8, 0.5)).mean_speed(10.0) < -0.5
    # At gain 1 the rest state is stable: no gait.
    rest = rollout(LinearController(12, 12, H=normalise(designed_matrix(), 0.9)), 20.0, 0)
    assert abs(rest.mean_speed(5.0)) < 0.05


def test_eq13_on_the_designed_walk_recovers_its_sign_structure_and_walks():
    P = normalise(designed_matrix(0.8, 0.5), 2.0)
    rec = walk(designed_matrix(0.8, 0.5), seconds=60.0)
    learner = CorrelationLearner(12, 12, tau_W=500, eps_W=1e-3, **NO_REWARD)
    for x, y, r in zip(rec.x, rec.y, rec.r):
        learner.step(x, y, r)
    H = closed_loop_matrix(learner.W_bar, 2.0)
    t = tripod_structure(H)
    assert t["is_tripod"], t
    assert sign_agreement(H, P) >= 0.95
    assert abs(leading_angle(H) - 0.8) < 0.3
    assert rollout(LinearController(12, 12, H=H), 40.0, 1).mean_speed(10.0) > 0.5


def test_record_pairs_each_command_with_the_reward_it_earned():
    seen = []
    rec = walk(
        designed_matrix(), seconds=4.0, observers=[lambda k, x, y, r: seen.append((k, x.copy(), y.copy(), r))]
    )
    dx = np.diff(np.concatenate([[rec.trunk[0, 0] - rec.r[0] * rec.h], rec.trunk[:, 0]]))
    np.testing.assert_allclose(rec.r, dx / rec.h, atol=1e-12)
    assert [s[0] for s in seen] == list(range(len(rec.t)))
    for k, x, y, r in seen:
        assert np.array_equal(x, rec.x[k]) and np.array_equal(y, rec.y[k]) and r == rec.r[k]
    np.testing.assert_allclose(
        rec.y[1:], np.tanh(normalise(designed_matrix(), 2.0) @ rec.x[1:].T).T, atol=1e-12
    )


def test_same_seed_same_record_and_seed_matters():
    a, b, c = (walk(designed_matrix(), seconds=6.0, seed=s) for s in (3, 3, 4))
    assert np.array_equal(a.x, b.x) and np.array_equal(a.trunk, b.trunk)
    assert not np.array_equal(a.x, c.x)


def test_unknown_config_key_is_named():
    from homeo.errors import HomeoError

    with pytest.raises(HomeoError, match="tau_w"):
        make_config(tau_w=3)
    with pytest.raises(HomeoError, match="fig10"):
        reproduce("fig10", out="unused")


def assert_result_folder(folder, name, backend):
    """config.toml (resolved, readable TOML) and meta.json with the sha256 of every FMU the
    experiment ran, as in a run folder."""
    import tomllib

    from sim.backends import fmu_path
    from sim.experiments.registry import experiment

    config = tomllib.loads((folder / "config.toml").read_text())
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["experiment"] == name and meta["versions"]["numpy"] == np.__version__
    from sim.experiments.story import UNITS

    units = UNITS if name == "story" else experiment(name).units
    assert set(meta["backends"].values()) == {backend}
    if backend == "fmu":
        assert set(meta["units"]) == {f"{r}{n}" for r, n in units}
        for rule, n in units:
            entry = meta["units"][f"{rule}{n}"]
            assert entry["fmu"] == str(fmu_path(rule, n, n)) and len(entry["sha256"]) == 64
    else:
        assert meta["units"] == {}
    return config, meta


@pytest.mark.parametrize("name", FIGURES)
def test_every_figure_runs_in_fast_mode(name, tmp_path):
    folder, summary, path = reproduce(name, out=tmp_path, fast=True)
    assert path.exists() and path.stat().st_size > 10_000
    written = json.loads((folder / "summary.json").read_text())
    assert written["figure"] == name and written["fast"] is True
    assert_result_folder(folder, name, backend="fmu")
    if name == "fig4":
        assert summary["designed"]["mean_speed"] > 0.5
        assert summary["learned_from_P_no_reward"]["tripod_is_tripod"]
        for key in ("printed_pipeline", "variant"):
            assert 0.0 <= summary[key]["leading_angle"] <= np.pi
    if name == "fig8":
        assert {"designed", "homeokinetic", "learned", "printed"} <= set(summary["median_speed"])
        assert summary["median_speed"]["designed"] > 0.5
    if name == "fig9":
        assert summary["frozen"]["speed_designed_phase"] > 0.3
    if name == "direction":
        from sim.experiments.direction import CANDIDATES

        assert set(summary["table"]) == {c[0] for c in CANDIDATES} | {"faster_of_H_HT"}
        designed = summary["per_seed"]["0"]["designed"]
        assert designed["mean_speed"] > 0.5 and designed["rotation_sense"] == pytest.approx(1.0)


def test_rewards_recomputed_from_the_poses_are_the_masters_in_both_frames():
    """One exploration serves both reward frames: the master's r with reward='heading' or
    'forward_x' equals `rewards(record, kind)` bit for bit, and the run itself does not change."""
    from sim.rollout import rewards

    P = designed_matrix(0.8, 0.5)
    head = walk(P, seconds=6.0, reward="heading")
    world = walk(P, seconds=6.0, reward="forward_x")
    assert np.array_equal(head.trunk, world.trunk) and np.array_equal(head.x, world.x)
    assert np.array_equal(rewards(head, "heading"), head.r)
    assert np.array_equal(rewards(head, "forward_x"), world.r)
    assert not np.array_equal(head.r, world.r)  # the trunk's heading is not exactly +x


def test_fmu_and_numpy_learners_give_the_same_matrices():
    from sim.experiments.correlation import learn, variant

    rec = walk(designed_matrix(0.8, 0.5), seconds=20.0)
    opts = {**variant(3), "reward_window": 50}
    fmu = learn(rec, make_config(tau_W=200.0), opts)
    ref = learn(rec, make_config(tau_W=200.0, backend="numpy"), opts)
    for name in ("W", "W_bar", "W_best"):
        assert np.max(np.abs(getattr(fmu, name) - getattr(ref, name))) <= 1e-13, name
    assert np.max(np.abs(ref.W_best)) > 0.01


def test_story_runs_in_fast_mode_and_writes_its_folder(tmp_path):
    from sim.experiments.story import describe_story, story

    summary = story(tmp_path, fast=True, walk_seconds=8.0)
    for name in ("story.png", "hexapod.gif", "summary.json"):
        assert (tmp_path / name).stat().st_size > 500
    config, meta = assert_result_folder(tmp_path, "story", backend="fmu")
    assert config["experiment"]["walk_seconds"] == 8.0
    assert {u: t["backend"] for u, t in config["units"].items()} == dict.fromkeys(
        ("virtual_leg", "correlation", "linear_controller"), "fmu"
    )
    assert config["units"]["virtual_leg"]["parameters"] == {"eps_C": 0.2}
    assert json.loads((tmp_path / "summary.json").read_text())["lag"] == summary["lag"]
    text = describe_story(summary, tmp_path)
    assert "closed loop" in text
    assert text.endswith("config.toml, hexapod.gif, meta.json, story.png, summary.json")  # what is there


def test_demo_with_story_prints_both_folders(tmp_path, monkeypatch, capsys):
    """One demo with --story and --seed: both folders printed, the story beside the run, with the
    demo's seed (the story's default seed 0 is test_story_runs_in_fast_mode_and_writes_its_folder's)."""
    from sim.cli import main

    monkeypatch.setenv("HOMEO_FAST", "1")
    assert main(["demo", "--duration", "2", "--story", "--seed", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "run folder:" in out and "story:" in out and "closed loop" in out
    assert "rotation sense of H" in out
    assert len(list(tmp_path.glob("story/*/hexapod.gif"))) == 1
    (story_summary,) = tmp_path.glob("story/*_s2/summary.json")
    assert json.loads(story_summary.read_text())["seed"] == 2


def test_same_config_same_figure_result():
    from sim.experiments import fig9

    cfg = make_config(fast=True, blend_end_steps=400, blend_after_steps=100)
    a, b = fig9.run(cfg), fig9.run(cfg)
    assert json.dumps(a["summary"], sort_keys=True) == json.dumps(b["summary"], sort_keys=True)
    assert np.array_equal(a["curves"]["continued"]["x"], b["curves"]["continued"]["x"])


def test_settings_are_typed_and_bad_ones_named(capsys):
    from sim.cli import main
    from sim.config import read_sets
    from sim.experiments.correlation import KEYS

    assert read_sets(["eps_W=1e-5", "lag=4", "lag_candidates=2,3", "experiment.gain=2"], KEYS) == {
        "experiment.eps_W": 1e-5,
        "experiment.lag": 4,
        "experiment.lag_candidates": (2, 3),
        "experiment.gain": 2.0,
    }
    assert main(["reproduce", "fig4", "--fast", "--set", "eps_w=1"]) == 2
    assert "eps_w" in capsys.readouterr().err
    assert main(["reproduce", "fig4", "--fast", "--set", "lag=1.5"]) == 2
    assert "lag: expected an integer, got 1.5" in capsys.readouterr().err


def test_every_experiment_file_loads_and_says_what_full_mode_changes():
    from sim.experiments.registry import EXPERIMENTS
    from sim.experiments.reproduce import experiment_settings

    for name in FIGURES:
        assert EXPERIMENTS[name].settings_file is not None, name
        full, fast = (experiment_settings(EXPERIMENTS[name], f) for f in (False, True))
        make_config(**full), make_config(fast=True, **fast)  # every key is a Config field, typed
    assert experiment_settings(EXPERIMENTS["fig8"], False)["seeds"] == 6
    assert experiment_settings(EXPERIMENTS["direction"], False)["eval_seconds"] == 140.0
    assert "seeds" not in experiment_settings(EXPERIMENTS["direction"], True)


def test_a_user_experiment_file_is_read_like_an_environment_file(tmp_path):
    """[experiment] keys typed; [full] only outside --fast; relative FMU paths from the file's
    folder; --set wins over the file; every mistake is one line naming the file and the key."""
    from homeo.errors import HomeoError
    from sim.cli import main
    from sim.config import read_file
    from sim.experiments.correlation import KEYS

    good = tmp_path / "mine.toml"
    good.write_text(
        "[experiment]\nblend_after_steps = 100\neps_W = 1\nlag_candidates = [2, 3]\n"
        "[full.experiment]\nseeds = 3\n"
    )
    assert read_file(good, KEYS, fast=True) == {
        "experiment.blend_after_steps": 100,
        "experiment.eps_W": 1.0,
        "experiment.lag_candidates": (2, 3),
    }
    assert read_file(good, KEYS, fast=False)["experiment.seeds"] == 3
    bad = tmp_path / "bad.toml"
    for text, message in (
        ("[experiment]\neps_w = 1e-5", "unknown key 'experiment.eps_w'"),
        ('[experiment]\nlag = "four"', "experiment.lag: expected an integer, got 'four'"),
        ("[full]\nseed = 1.5", "full.seed: expected an integer, got 1.5"),
        (
            '[units.correlation]\nfmu = "Mine.fmu"',
            f"units.correlation.fmu: file not found: {tmp_path / 'Mine.fmu'}",
        ),
        ("lag = ", "TOML syntax error"),
    ):
        bad.write_text(text)
        with pytest.raises(HomeoError) as e:
            read_file(bad, KEYS, fast=False)
        assert str(e.value).startswith(f"{bad}: ") and message in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(HomeoError, match="experiment file not found"):
        read_file(tmp_path / "none.toml", KEYS, fast=True)
    # fig9 reads no lag_candidates: a key the experiment does not read is refused, not ignored
    assert main(["reproduce", "fig9", "--fast", "--config", str(good), "--out", str(tmp_path)]) == 2
    assert not (tmp_path / "fig9").exists()
    good.write_text("[experiment]\nblend_after_steps = 100\neps_W = 1\n[full.experiment]\nseeds = 3\n")
    assert (
        main(
            [
                "reproduce",
                "fig9",
                "--fast",
                "--config",
                str(good),
                "--set",
                "eps_W=1e-4",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    (folder,) = (tmp_path / "fig9").iterdir()
    config = json.loads((folder / "summary.json").read_text())["config"]
    assert config["blend_after_steps"] == 100 and config["eps_W"] == 1e-4 and config["seeds"] == 1
