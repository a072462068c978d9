"""The learned gait leaves homeo: the story's H (learned from 240 s of virtual-leg exploration, the
fast story's pipeline) as the LinearController's matrix parameters, on the hexapod world FMU, in an
SSP file (sim.gait_ssp); FMPy and libcosim run it as homeo's master does and the robot walks
forward (+x) in both."""

from pathlib import Path

import numpy as np
import pytest

from sim.cli import main
from sim.config import load_config
from sim.run import run_environment
from sim.ssp import read_system
from sim.ssp_run import run_ssp

pytestmark = pytest.mark.usefixtures("built_units", "hexapod_fmu")


@pytest.fixture(scope="module")
def gait(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait") / "gait.ssp"
    args = ["ssp", "gait", "--fast", "--set", "explore_seconds=240", "--walk-seconds", "8", "--out", str(out)]
    assert main(args) == 0
    return out


def test_the_gait_file_carries_the_learned_matrix(gait):
    values, stop, step = read_system(gait)
    H = np.array([[values[f"controller.H[{i},{j}]"] for j in range(1, 13)] for i in range(1, 13)])
    assert (stop, step) == (8.0, 0.02) and values["controller.gamma"] == 1.0
    assert np.max(np.abs(np.linalg.eigvals(H))) == pytest.approx(2.0)  # H = g·W̄ᵀ/ρ(W̄), g = 2


@pytest.mark.parametrize("tool", ["fmpy", "libcosim"])
def test_another_master_walks_the_learned_gait_as_homeo(gait, tool):
    c = run_ssp(gait, tool)
    assert c.max_abs <= 1e-9, c.line(gait)
    assert c.distance > 2.0, c.line(gait)  # forward along +x: more than 0.25 m/s over 8 s


def test_homeo_run_takes_the_environment_beside_it(gait):
    result = run_environment(load_config(Path(gait).with_suffix(".toml")), None, progress=False)
    assert result.summary["distance"] > 2.0
