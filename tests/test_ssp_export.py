"""The hexapod experiment as an SSP file (sim.ssp, sim.ssp_run): it validates against FMPy's SSD
schema, carries its parameters per component, its step and stop time where FMPy and libcosim find
them, and its sensor noise (in the hexapod world FMU); FMPy's simulate_ssp and libcosim run it and
their controller outputs equal homeo's master at their coupling."""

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


def test_homeos_master_on_the_ssp_files_is_homeo_run(system):
    c = run_ssp(system, "homeo", coupling="gauss-seidel")
    assert c.max_abs == 0.0 and np.std(c.outputs) > 0.01
    jacobi = run_ssp(system, "homeo", coupling="jacobi")
    assert jacobi.max_abs > 1e-3  # the coupling matters: the comparison can fail
