"""Experiment files on the environment schema: one-line errors naming the file and
the key, `--set robot.servo=pd` reaching the Hexapod an experiment builds, the flat shorthands
mapping to the canonical keys, and a result folder's config.toml running the same experiment."""

import json
import tomllib

import pytest

from homeo.errors import HomeoError
from sim.config import SCHEMA, read_file, read_sets
from sim.experiments.correlation import KEYS
from sim.experiments.reproduce import low_dim_keys, reproduce
from sim.hexapod import Hexapod, PhysicsParams, RobotParams


def one_line(e, *parts):
    text = str(e.value)
    assert "\n" not in text and all(p in text for p in parts), text


@pytest.mark.parametrize(
    "text, key, expected",
    [
        ("[robots]\nservo = 'pd'", "robots.servo", "expected one of seed, control_interval"),
        ("[robot]\nservoo = 'pd'", "robot.servoo", "robot.servo"),
        ("[experiment]\ngain = 'big'", "experiment.gain", "expected a number, got 'big'"),
        ("[robot]\nservo = 'hydraulic'", "robot.servo", "expected one of 'position', 'lpz', 'pd'"),
        ("[physics]\ndt = 0.5", "physics.dt", "expected a value in [0.0001, 0.05]"),
        ("seed = -1", "seed", "expected a value in [0,"),
        ("[units.correlation.parameters]\neps_W = 1", "units.correlation.parameters.eps_W", "unknown key"),
        ("[full.robot]\nknee = 1", "full.robot.knee", "expected a string, got 1"),
    ],
)
def test_schema_errors_are_one_line_naming_the_file_and_the_key(tmp_path, text, key, expected):
    path = tmp_path / "mine.toml"
    path.write_text(text)
    with pytest.raises(HomeoError) as e:
        read_file(path, KEYS, fast=False)
    one_line(e, f"{path}: ", key, expected)


@pytest.mark.parametrize(
    "text, item",
    [
        ("[robot]\nservo = 'hydraulic'", "robot.servo=hydraulic"),
        ("[physics]\ndt = 0.5", "physics.dt=0.5"),
        ("control_interval = 'x'", "control_interval=x"),
        ("[robot]\nservoo = 1", "robot.servoo=1"),
    ],
)
def test_environment_and_experiment_files_are_read_and_checked_alike(tmp_path, text, item):
    """The one reader and the one check: a shared key's error in an environment file and in an
    experiment file (and from `--set`) is the same line."""
    from sim.config import ENVIRONMENT

    path = tmp_path / "mine.toml"
    path.write_text(text)
    for read in (lambda keys: read_file(path, keys), lambda keys: read_sets([item], keys)):
        messages = []
        for keys in (ENVIRONMENT, KEYS):
            with pytest.raises(HomeoError) as e:
                read(keys)
            messages.append(str(e.value))
        assert messages[0] == messages[1] and "\n" not in messages[0], messages
    assert str(e.value).startswith(f"--set {item!r}: ")


def test_the_same_errors_from_set_and_for_the_low_dimensional_units():
    with pytest.raises(HomeoError) as e:
        read_sets(["robot.servo=hydraulic"], KEYS)
    one_line(e, "--set 'robot.servo=hydraulic'", "robot.servo: expected one of")
    with pytest.raises(HomeoError) as e:
        read_sets(["units.actor_critic.parameters.propagate_mode=4"], low_dim_keys("fig2"))
    one_line(e, "propagate_mode")
    with pytest.raises(HomeoError) as e:
        read_sets(["units.actor_critic.parameters.nope=1"], low_dim_keys("fig3"))
    one_line(e, "unknown key 'units.actor_critic.parameters.nope'")


def test_the_defaults_have_one_home():
    """SCHEMA's robot.* and physics.* defaults are RobotParams()'s and PhysicsParams()'s, and
    environment.toml restates exactly those values."""
    from sim.demo import DEFAULT_ENVIRONMENT

    env = tomllib.loads(DEFAULT_ENVIRONMENT.read_text())
    for table, params in (("robot", RobotParams()), ("physics", PhysicsParams())):
        for key, spec in SCHEMA.items():
            if key.startswith(table + "."):
                name = key.partition(".")[2]
                assert spec.default == getattr(params, name), key
                if name in env[table]:
                    assert env[table][name] == getattr(params, name), key
        assert set(env[table]) <= {k.partition(".")[2] for k in SCHEMA if k.startswith(table + ".")}


def test_shorthands_map_to_the_canonical_keys(tmp_path):
    fmu = tmp_path / "Mine.fmu"
    fmu.write_bytes(b"not read here")
    sets = ["gain=2.5", "backend=numpy", f"fmu_correlation={fmu}", "seed=3", "virtual_leg.eps_C=0.1"]
    assert read_sets(sets, KEYS) == {
        "experiment.gain": 2.5,
        **{f"units.{u}.backend": "numpy" for u in ("linear_controller", "homeokinetic", "virtual_leg")},
        "units.correlation.backend": "numpy",
        "units.correlation.fmu": str(fmu),
        "seed": 3,
        "units.virtual_leg.parameters.eps_C": 0.1,
    }
    # narrowed to an experiment, the shorthand sets only the units it runs; another unit's key is refused
    fig9 = KEYS.only("fig9", (), ("linear_controller", "correlation"))
    assert read_sets(["backend=numpy"], fig9) == {
        "units.linear_controller.backend": "numpy",
        "units.correlation.backend": "numpy",
    }
    with pytest.raises(HomeoError) as e:
        read_sets(["virtual_leg.eps_C=0.1"], fig9)
    one_line(e, "`homeo reproduce fig9` does not use this key")
    with pytest.raises(HomeoError) as e:  # the spelling of earlier files is pointed to its key
        read_sets(["hk_eps_C=0.1"], KEYS)
    one_line(e, "hk_eps_C: this key is now units.homeokinetic.parameters.eps_C")
    assert read_sets(
        ["backend=numpy", "actor_critic.propagate_mode=1", "pretrain=300"], low_dim_keys("fig3")
    ) == {
        "units.homeokinetic.backend": "numpy",
        "units.actor_critic.backend": "numpy",
        "units.actor_critic.parameters.propagate_mode": 1,
        "experiment.pretrain": 300.0,
    }
    study = low_dim_keys("pretraining")
    assert read_sets(["candidates=printed,early", "root_seed=1"], study) == {
        "experiment.candidates": ("printed", "early"),
        "seed": 1,
    }
    assert read_sets(["root_seed=1"], low_dim_keys("fig2")) == {"experiment.root_seed": 1}


@pytest.fixture
def built_robots(monkeypatch):
    """The RobotParams and PhysicsParams of every Hexapod built while the fixture is active."""
    built = []
    original = Hexapod.__init__

    def init(self, robot=RobotParams(), physics=PhysicsParams(), *a, **kw):
        original(self, robot, physics, *a, **kw)
        built.append((self.robot, self.physics))

    monkeypatch.setattr(Hexapod, "__init__", init)
    return built


def test_set_robot_servo_reaches_the_hexapod_of_a_correlation_and_a_low_dim_experiment(
    tmp_path, built_robots
):
    """The real Hexapods the experiments build (their params read back from the built robot)."""
    reproduce(
        "fig9",
        out=tmp_path,
        fast=True,
        settings=["robot.servo=pd", "robot.servo_kp=6", "physics.friction=0.8"],
    )
    assert built_robots and all(r.servo == "pd" and r.servo_kp == 6.0 for r, _ in built_robots)
    assert all(p.friction == 0.8 for _, p in built_robots)
    assert all(r.sensor_noise == 0.05 for r, _ in built_robots)  # fig9's eval_noise, the phase's own
    built_robots.clear()
    reproduce("fig2", out=tmp_path, fast=True, settings=["robot.servo=pd", "robot.knee=spring"])
    (robot, physics), *rest = built_robots
    assert not rest and robot.servo == "pd" and robot.knee == "spring" and physics == PhysicsParams()
    assert robot.sensor_noise == pytest.approx(0.05 * 6**0.5)  # the task's virtual_noise·√6 wins


def test_the_control_interval_is_a_whole_number_of_physics_steps():
    from sim.backends import make_unit
    from sim.experiments.correlation import make_config
    from sim.rollout import rollout

    def still():
        return make_unit("linear_controller", 12, 12, {"H": [[0.0] * 12] * 12}, "numpy")

    rec = rollout(still(), 0.06, 0, control_interval=0.03, physics=PhysicsParams(dt=0.005))
    assert rec.h == 6 * 0.005 and len(rec.t) == 2
    with pytest.raises(HomeoError) as e:
        rollout(still(), 0.06, 0, control_interval=0.025)
    one_line(e, "rollout: control_interval: expected a whole multiple of physics.dt")
    with pytest.raises(HomeoError) as e:
        make_config(control_interval=0.025)
    one_line(e, "control_interval: expected a whole multiple of physics.dt")


def summary_without_walls(folder):
    s = json.loads((folder / "summary.json").read_text())
    s.pop("wall_seconds", None)
    return s


@pytest.mark.parametrize("name", ["fig9", "fig2"])
def test_a_result_folders_config_toml_runs_the_same_experiment(tmp_path, name):
    """`homeo reproduce NAME --fast --config <folder>/config.toml` gives the same summary, bit for
    bit, as the run that wrote it (one correlation figure, one low-dimensional one)."""
    settings = ["robot.servo_kp=6.0"] + (["gain=2.5"] if name == "fig9" else ["pretrain=15"])
    reproduce(name, out=tmp_path / "first", fast=True, settings=settings)
    (first,) = (tmp_path / "first" / name).iterdir()
    resolved = tomllib.loads((first / "config.toml").read_text())
    assert resolved["robot"]["servo_kp"] == 6.0 and "experiment" in resolved
    reproduce(name, out=tmp_path / "again", fast=True, config=first / "config.toml")
    (again,) = (tmp_path / "again" / name).iterdir()
    assert summary_without_walls(again) == summary_without_walls(first)
    assert (again / "config.toml").read_text() == (first / "config.toml").read_text()


def test_a_low_dim_unit_is_swapped_by_its_fmu_key(tmp_path):
    """`[units.actor_critic] fmu` (relative to the file's folder) runs fig2 on that file: a copy of
    homeo's ActorCritic2 under another name gives the same numbers, and meta.json records it."""
    import shutil

    from sim.experiments.low_dim import ACTOR_CRITIC2_FMU

    shutil.copy(ACTOR_CRITIC2_FMU, tmp_path / "Mine.fmu")
    mine = tmp_path / "mine.toml"
    mine.write_text('[units.actor_critic]\nfmu = "Mine.fmu"\n')
    reproduce("fig2", out=tmp_path / "ours", fast=True)
    reproduce("fig2", out=tmp_path / "theirs", fast=True, config=mine)
    (ours,), (theirs,) = ((tmp_path / k / "fig2").iterdir() for k in ("ours", "theirs"))
    meta = json.loads((theirs / "meta.json").read_text())
    assert meta["units"]["actor_critic2"]["fmu"] == str(tmp_path / "Mine.fmu")
    assert tomllib.loads((theirs / "config.toml").read_text())["units"]["actor_critic"]["fmu"] == str(
        tmp_path / "Mine.fmu"
    )
    a, b = (json.loads((f / "summary.json").read_text()) for f in (ours, theirs))
    assert a["config"]["task"].pop("actor_critic_fmu") == ""
    assert b["config"]["task"].pop("actor_critic_fmu") == str(tmp_path / "Mine.fmu")
    assert a == b
