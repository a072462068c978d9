"""The hexapod experiment as an SSP file (sim.ssp, sim.ssp_run): it validates against FMPy's SSD
schema, carries its parameters per component, its step and stop time where FMPy and libcosim find
them, and its sensor noise (in the hexapod world FMU); FMPy's simulate_ssp and libcosim run it and
their controller outputs equal homeo's master at their coupling. The same for a plant world, whose
noise goes along in the NoisyWorld wrapper (sim.noisy_world)."""

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from sim.cli import main
from sim.ssp import read_system
from sim.ssp_run import run_ssp

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.usefixtures("built_units", "hexapod_fmu")


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp") / "s.ssp"
    assert (
        main(["ssp", "export", str(ROOT / "environment.toml"), "--set", "duration=3", "--out", str(out)]) == 0
    )
    return out


def test_the_file_validates_and_carries_parameters_step_and_stop_time(system):
    read_ssd(str(system), validate=True)
    values, stop, step = read_system(system)
    assert (stop, step) == (3.0, 0.02)
    assert values["world.seed"] == 0 and values["world.sensor_noise"] == 0.05
    assert values["world.robot.servo"] == 0 and values["controller.eps_C"] == 0.1
    assert "controller.seed" in values  # the unit's seed, spawned from the root seed
    names = zipfile.ZipFile(system).namelist()
    assert {"resources/world.fmu", "resources/controller.fmu", "resources/homeo/environment.toml"} <= set(
        names
    )


@pytest.mark.parametrize("tool", ["fmpy", "libcosim"])
def test_another_master_gives_homeos_controller_outputs(system, tool):
    c = run_ssp(system, tool)
    assert c.reference.shape == (149, 12) and c.outputs.shape == c.reference.shape
    assert c.max_abs <= 1e-9, c.line(system)
    assert np.std(c.outputs[-50:], axis=0).max() > 0.01  # the legs move: the noise was carried


@pytest.mark.parametrize(("tool", "coupling"), [("fmpy", "jacobi-from-zero"), ("libcosim", "jacobi")])
def test_homeo_run_at_the_masters_coupling_gives_their_outputs(system, tool, coupling, tmp_path, capsys):
    world = f'world.fmu="{ROOT / "fmus/dist/fmi2/Hexapod.fmu"}"'
    sets = ["duration=3", world, f'world.coupling="{coupling}"', "output.plots=false"]
    args = ["run", str(ROOT / "environment.toml"), "--out", str(tmp_path)]
    assert main([*args, *[a for s in sets for a in ("--set", s)]]) == 0
    (csv,) = tmp_path.glob("*/*/timeseries.csv")
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    y = rows[1:, 25:37]  # y1..y12 of rows 1…: the commands y_0 … the world got one step late
    theirs = run_ssp(system, tool).outputs
    assert np.max(np.abs(theirs - y)) <= 1e-9 and np.std(y) > 0.01
    assert "run folder" in capsys.readouterr().out


def test_homeos_master_on_the_ssp_files_is_homeo_run(system):
    c = run_ssp(system, "homeo", coupling="gauss-seidel")
    assert c.max_abs == 0.0 and np.std(c.outputs) > 0.01
    jacobi = run_ssp(system, "homeo", coupling="jacobi")
    assert jacobi.max_abs > 1e-3  # the coupling matters: the comparison can fail


@pytest.fixture(scope="module")
def pendulums(tmp_path_factory):
    from homeo.units.modelica_plant import build_shipped

    build_shipped()
    out = tmp_path_factory.mktemp("ssp") / "p.ssp"
    env = ROOT / "environments" / "pendulums.toml"
    assert main(["ssp", "export", str(env), "--set", "duration=6", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("tool", ["fmpy", "libcosim"])
def test_a_plant_world_goes_out_with_its_noise(pendulums, tool):
    values, _, _ = read_system(pendulums)
    assert values["world.sensor_noise"] == 0.05 and values["world.seed"] == 0
    c = run_ssp(pendulums, tool)
    assert c.max_abs <= 1e-9, c.line(pendulums)
    assert np.std(c.outputs[-100:], axis=0).max() > 0.01  # the noise moved the pendulums


def test_the_noisy_wrapper_adds_the_noise_homeos_master_adds(pendulums):
    c = run_ssp(pendulums, "homeo", coupling="gauss-seidel")  # the wrapper vs the plant + master noise
    assert c.max_abs == 0.0 and np.std(c.outputs) > 0.01


def test_the_noisy_wrapper_passes_the_checker(pendulums, tmp_path):
    from homeo.fmu.check import check_fmu

    world = tmp_path / "world.fmu"
    world.write_bytes(zipfile.ZipFile(pendulums).read("resources/world.fmu"))
    v = check_fmu(world)
    assert v.ok and "state round trip (serialized too)" in v.passed, v.line()


def test_a_file_that_is_not_an_ssp_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    assert main(["ssp", "run", str(bad), "--tool", "fmpy"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.ssp: not an SSP file homeo can read" in err, err


@pytest.mark.parametrize(
    "text, why",
    [
        (b"duration = 3\n\0\0", "a binary file (a NUL byte at offset 13)"),
        (b"duration = 3 # \xff\n", "not UTF-8 text (byte 0xff at offset 15)"),
        (b"duration = " + b"[" * 2000, "tables or arrays nested too deeply"),
        (b"duration = = 3\n", "TOML syntax error"),
    ],
)
def test_a_hostile_carried_environment_is_one_line_naming_the_ssp(tmp_path, capsys, text, why):
    bad = tmp_path / "hostile.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd="x"/>')
        z.writestr("resources/homeo/environment.toml", text)
    assert main(["ssp", "run", str(bad), "--tool", "homeo"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"hostile.ssp: resources/homeo/environment.toml: {why}" in err, err
