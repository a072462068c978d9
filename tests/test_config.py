"""environment.toml: defaults, overrides, and one-line errors that name the file and the key."""

import subprocess
import sys
import tomllib

import pytest

from homeo.errors import HomeoError
from sim.config import SCHEMA, load_config, to_toml

GOOD = """
name = "t"
duration = 2.0
[physics]
dt = 0.01
[units.controller]
fmu = "unit.fmu"
[units.controller.parameters]
eps_C = 0.1
"""


@pytest.fixture
def env(tmp_path):
    (tmp_path / "unit.fmu").write_bytes(b"placeholder: only its existence is checked here")

    def write(text):
        p = tmp_path / "environment.toml"
        p.write_text(text)
        return p

    return write


def error(path, **kw):
    with pytest.raises(HomeoError) as e:
        load_config(path, **kw)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_defaults_filled_and_paths_resolved(env):
    c = load_config(env(GOOD))
    assert c["physics"]["solver_iterations"] == SCHEMA["physics.solver_iterations"].default == 50
    assert c["robot"]["sensor_noise"] == 0.05 and c["control_interval"] == 0.02
    u = c["units"]["controller"]
    assert u["role"] == "controller" and u["wiring"] == "direct" and u["parameters"] == {"eps_C": 0.1}
    assert u["fmu"].endswith("unit.fmu") and u["fmu"].startswith("/")


def test_resolved_config_round_trips_through_toml(env):
    c = load_config(env(GOOD))
    assert tomllib.loads(to_toml(c)) == c
    c = load_config(env(GOOD + '"gain[1]" = 0.5\n'), overrides=['name="a \\"quoted\\" name"'])
    assert tomllib.loads(to_toml(c)) == c and c["units"]["controller"]["parameters"]["gain[1]"] == 0.5


def test_set_overrides_any_key_with_toml_values(env):
    c = load_config(
        env(GOOD),
        overrides=[
            "physics.dt=0.005",
            "robot.back_box=false",
            'name="x y"',
            "units.controller.parameters.eps_C=0.05",
            "robot.knee=spring",
        ],
        duration=7,
        seed=3,
    )
    assert c["physics"]["dt"] == 0.005 and c["robot"]["back_box"] is False and c["name"] == "x y"
    assert c["units"]["controller"]["parameters"]["eps_C"] == 0.05 and c["robot"]["knee"] == "spring"
    assert c["duration"] == 7.0 and c["seed"] == 3


def test_controller_swap_resets_parameters(env, tmp_path):
    other = tmp_path / "other.fmu"
    other.write_bytes(b"x")
    c = load_config(env(GOOD), controller=str(other))
    assert c["units"]["controller"]["fmu"] == str(other) and c["units"]["controller"]["parameters"] == {}


@pytest.mark.parametrize(
    "text, expected",
    [
        (GOOD + "\n[robot]\nlift_limt = 0.3\n", "unknown key 'robot.lift_limt'"),
        (GOOD.replace("dt = 0.01", "dt = 'fast'"), "physics.dt: expected a number, got 'fast'"),
        (
            GOOD.replace("dt = 0.01", "dt = -0.01"),
            "physics.dt: expected a value in [0.0001, 0.05] (a smaller step makes a run that only looks hung), got -0.01",
        ),
        (
            GOOD + "seed = 1.5\n".replace("seed", "[robot]\nback_box"),
            "robot.back_box: expected true or false, got 1.5",
        ),
        (GOOD.replace('fmu = "unit.fmu"', 'fmu = "missing.fmu"'), "units.controller.fmu: file not found"),
        (
            GOOD.replace('fmu = "unit.fmu"', 'fmu = "unit.fmu"\nwirring = "direct"'),
            "unknown key 'units.controller.wirring'",
        ),
        (
            GOOD.replace("duration = 2.0", "duration = 2.0\ncontrol_interval = 0.015"),
            "control_interval: expected a whole multiple",
        ),
        (
            GOOD.replace('[units.controller]\nfmu = "unit.fmu"', '[units.controller]\nrole = "controller"'),
            "units.controller.fmu: missing",
        ),
        ('name = "t"\n', "units: expected at least one"),
        (GOOD + '[robot]\nknee = "floppy"\n', "robot.knee: expected one of 'rigid', 'spring', got 'floppy'"),
        (
            GOOD.replace("duration = 2.0", "duration = 0.005"),
            "duration: expected at least one control interval",
        ),
    ],
)
def test_bad_files_give_one_line_errors_naming_file_and_key(env, text, expected):
    path = env(text)
    msg = error(path)
    assert msg.startswith(str(path)) and expected in msg, msg


def test_toml_syntax_error_names_the_line(env):
    msg = error(env(GOOD.replace("dt = 0.01", "dt = = 0.01")))
    assert "TOML syntax error" in msg and "line 5" in msg


def test_bad_override_names_the_key(env):
    assert "unknown key 'physics.dtt'" in error(env(GOOD), overrides=["physics.dtt=1"])
    with pytest.raises(HomeoError, match="expected key=value"):
        load_config(env(GOOD), overrides=["physics.dt"])


def test_missing_environment_file(tmp_path):
    assert "environment file not found" in error(tmp_path / "nope.toml")


def test_cli_prints_one_line_and_exits_2(env):
    path = env(GOOD.replace("dt = 0.01", "dt = 'fast'"))
    r = subprocess.run([sys.executable, "-m", "sim.cli", "run", str(path)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "physics.dt: expected a number" in r.stderr
    assert "Traceback" not in r.stderr


def test_every_key_is_documented_and_set_in_the_shipped_file():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    doc = (root / "docs" / "environment.md").read_text()
    assert all(f"`{key}`" in doc for key in SCHEMA)
    shipped = tomllib.loads((root / "environment.toml").read_text())
    assert shipped["units"]["controller"]["fmu"] == "fmus/dist/fmi2/Homeokinetic.fmu"
    assert shipped["robot"]["sensor_noise"] == 0.05
    # the learning rate times the control rate stays at the stable limit of 5 s⁻¹
    assert shipped["units"]["controller"]["parameters"]["eps_C"] / shipped["control_interval"] <= 5.0
