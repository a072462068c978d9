"""`homeo run`, `homeo demo` and `homeo bench cosim` from the command line, end to end."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def homeo(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_run_with_swapped_controller_seed_duration_set_and_out(tmp_path):
    r = homeo(
        "run",
        "--controller",
        "fmus/dist/fmi2/TripodPattern.fmu",
        "--duration",
        "3",
        "--seed",
        "7",
        "--set",
        "output.gif=false",
        "--set",
        "units.controller.parameters.amplitude_lift=0.5",
        "--out",
        str(tmp_path),
    )
    assert r.returncode == 0, r.stderr
    (folder,) = (tmp_path / "homeokinesis").iterdir()
    assert folder.name.endswith("_s7") and str(folder) in r.stdout
    config = tomllib.loads((folder / "config.toml").read_text())
    assert config["duration"] == 3.0 and config["seed"] == 7 and config["output"]["gif"] is False
    assert config["units"]["controller"]["fmu"].endswith("TripodPattern.fmu")
    assert config["units"]["controller"]["parameters"] == {"amplitude_lift": 0.5}
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["units"]["controller"]["parameters"]["dt"] == 0.02  # the unit keeps the master's clock
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["steps"] == 150 and summary["complete"]
    assert not (folder / "hexapod.gif").exists() and (folder / "legs.png").exists()


def test_demo_prints_where_the_results_are(tmp_path):
    r = homeo("demo", "--duration", "2", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    (folder,) = (tmp_path / "homeokinesis").iterdir()
    assert f"run folder: {folder.resolve()}" in r.stdout
    assert "PC1 share" in r.stdout and "tripod index" in r.stdout and "dominant frequency" in r.stdout
    assert (folder / "hexapod.gif").exists()


def test_bench_cosim_prints_ratios_of_loops_on_the_same_trajectory():
    r = homeo("bench", "cosim", "--duration", "5", "--repeats", "1")
    assert r.returncode == 0, r.stderr
    assert "ratio full / bare = " in r.stdout
    assert "same trajectory in all loops: yes" in r.stdout
    assert "the master's step: compiled (" in r.stdout  # the one FMU controller, wired directly
    assert "units in a child process" in r.stdout and "of the in-process loop" in r.stdout
