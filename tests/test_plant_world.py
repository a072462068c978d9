"""A plant FMU as the world ([world] fmu, sim.plant) and the system as SSP (sim.ssp).

The plant is the Modelica CoupledPendulums (FMI 2.0, built here), the controller the Homeokinetic2
FMU. Checked: a normal run folder; resume after an interruption equals the uninterrupted run
bit for bit; bad worlds are one line with nothing written; the SSP file validates against FMPy's
schema and FMPy's simulate_ssp gives the trajectories of homeo's master (to 1e-9: FMPy adds up its
time steps, homeo computes t_k = k·h, and the plant's drive sin(2π f t) sees the difference).
"""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from homeo.units.modelica_plant import PLANTS, build_modelica
from sim.cli import main
from sim.config import load_config
from sim.run import run_environment
from sim.ssp import export_ssp, simulate_in_fmpy

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER = ROOT / "fmus/dist/fmi2/Homeokinetic2.fmu"

ENV = """name = "pendulums"
duration = {duration}
seed = 3
control_interval = 0.02

[world]
fmu = "{world}"
sensor_noise = {noise}
coupling = "{coupling}"

[world.parameters]
drive = {drive}

[output]
dir = "{out}"

[units.controller]
fmu = "{controller}"

[units.controller.parameters]
eps_C = 0.1
eps_A = 0.1
"""


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    dist = tmp_path_factory.mktemp("world")
    (built,) = build_modelica(PLANTS / "CoupledPendulums.mo", dist=dist, build=dist / "b", versions=(2,))
    return built.path


def environment(tmp_path, world, duration=20.0, noise=0.05, coupling="gauss-seidel", drive=0.0):
    path = tmp_path / "env.toml"
    path.write_text(
        ENV.format(
            duration=duration,
            world=world,
            noise=noise,
            coupling=coupling,
            drive=drive,
            out=tmp_path / "runs",
            controller=CONTROLLER,
        )
    )
    return path


def test_homeo_run_with_a_plant_world_writes_a_run_folder(tmp_path, world, capsys):
    assert main(["run", str(environment(tmp_path, world))]) == 0
    printed = capsys.readouterr().out
    (folder,) = (tmp_path / "runs" / "pendulums").iterdir()
    names = {p.name for p in folder.iterdir()}
    assert {
        "config.toml",
        "meta.json",
        "timeseries.csv",
        "summary.json",
        "sensors.png",
        "C_controller.png",
    } <= names
    header = (folder / "timeseries.csv").read_text().splitlines()[0]
    assert header == "t,x1,x2,y1,y2,r"
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["world"]["sensors"] == ["phi[1]", "phi[2]"] and meta["world"]["motors"] == ["u[1]", "u[2]"]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["complete"] and summary["steps"] == 1000
    assert f"PC1 share {summary['pc1_share']:.3f}" in printed  # what is printed is the summary's number
    assert summary["sensor_std_last_20s"] > 3 * summary["sensor_std_first_1s"]  # motion grew from noise


def test_a_resumed_plant_run_equals_the_uninterrupted_one(tmp_path, world):
    env = environment(tmp_path, world, duration=40.0)
    whole = run_environment(load_config(env), None)
    cmd = [sys.executable, "-m", "sim.cli", "run", str(env)]
    p = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()  # "writing <folder>": the loop is starting
    folder = Path(line.split(" ", 1)[1].strip())
    while (
        not (folder / "timeseries.csv").exists()
        or len((folder / "timeseries.csv").read_text().splitlines()) < 3
    ):
        pass
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert (folder / "checkpoint" / "world.state").is_file()
    assert main(["run", "--resume", str(folder)]) == 0
    rows = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)
    assert np.array_equal(rows, whole.rows)
    assert not (folder / "error.txt").exists()


def test_a_plant_without_ports_and_a_mismatched_controller_are_one_line(tmp_path, world, capsys):
    source = "model Still\n  parameter Real a = 1;\n  Real x(start = 1);\nequation\n  der(x) = -a * x;\nend Still;\n"
    (tmp_path / "Still.mo").write_text(source)
    (still,) = build_modelica(tmp_path / "Still.mo", dist=tmp_path / "d", build=tmp_path / "b", versions=(2,))
    env = environment(tmp_path, still.path)
    assert main(["run", str(env)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a world needs Float64 outputs (the sensors x)" in err, err
    text = (
        env.read_text().replace("Homeokinetic2.fmu", "Homeokinetic.fmu").replace(str(still.path), str(world))
    )
    env.write_text(text)
    assert main(["run", str(env)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the world CoupledPendulums.fmu has 2 sensors and 2 motors" in err, err
    assert not (tmp_path / "runs").exists()


def test_the_ssp_export_runs_in_fmpy_as_in_homeo(tmp_path, world, capsys):
    env = environment(tmp_path, world, noise=0.0, coupling="jacobi", drive=0.02)
    ssp = tmp_path / "system.ssp"
    assert main(["ssp", "export", str(env), "--out", str(ssp)]) == 0
    assert "note" not in capsys.readouterr().out  # nothing left out: no noise, FMPy's coupling
    read_ssd(str(ssp), validate=True)  # the SSD schema FMPy ships
    config = load_config(env)
    homeo_run = run_environment(config, None)
    fmpy_run = simulate_in_fmpy(ssp, stop_time=config["duration"], step_size=config["control_interval"])
    # FMPy records after each step's exchange: its row k holds the plant's x_{k+1}, the
    # controller's y_k, which homeo's Jacobi master sends to the plant in step k + 1.
    x, y = homeo_run.block("x"), homeo_run.block("y")
    fx = np.column_stack([fmpy_run["world.phi[1]"], fmpy_run["world.phi[2]"]])
    fy = np.column_stack([fmpy_run["controller.y[1]"], fmpy_run["controller.y[2]"]])
    n = len(x) - 1
    assert np.std(x) > 0.1  # the loop moves
    assert np.max(np.abs(fx[:n] - x[1:])) < 1e-9 and np.max(np.abs(fy[:n] - y[1:])) < 1e-9


def test_ssp_export_says_which_coupling_other_masters_use(tmp_path, world, capsys):
    env = environment(tmp_path, world, noise=0.05)
    notes = export_ssp(load_config(env), tmp_path / "a.ssp")
    assert len(notes) == 1 and "jacobi" in notes[0]  # the noise goes along (tests/test_ssp_export.py)


def test_the_hexapod_environment_has_no_world_table():
    assert "world" not in load_config(ROOT / "environment.toml")
    assert os.path.exists(CONTROLLER)
