"""The hexapod world as an FMI 2.0 FMU (sim.hexapod_fmu): it passes every check of `homeo fmu
check`, as `[world] fmu` it gives the native hexapod's rows bit for bit, and a run on it resumes
exactly."""

import os
import signal

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.fmu.check import check_fmu
from sim.checkpoint import RunInterrupted
from sim.config import load_config
from sim.master import Master
from sim.run import resume_run, run_environment

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUIET = ["output.gif=false", "output.plots=false"]


def environment(duration, fmu=None, extra=(), seed=5):
    world = [f'world.fmu="{fmu}"'] if fmu else []
    return load_config(
        f"{ROOT}/environment.toml", overrides=QUIET + world + list(extra), duration=duration, seed=seed
    )


def test_the_checker_passes_every_check_with_the_state_round_trip(hexapod_fmu):
    v = check_fmu(hexapod_fmu)
    assert v.ok, v.line()
    assert "state round trip (serialized too)" in v.passed and "determinism" in v.passed


def test_world_fmu_gives_the_native_hexapods_rows(hexapod_fmu):
    native = run_environment(environment(3.0), None, progress=False)
    fmu = run_environment(environment(3.0, hexapod_fmu), None, progress=False)
    assert fmu.columns == native.columns
    assert np.array_equal(fmu.rows, native.rows)
    q = native.block("q")
    assert np.std(q[-50:], axis=0).max() > 1e-3  # the legs move: not a comparison of constants
    assert fmu.summary["distance"] == native.summary["distance"]


def test_world_fmu_noise_follows_the_root_seed(hexapod_fmu):
    a = run_environment(environment(0.5, hexapod_fmu), None, progress=False)
    b = run_environment(environment(0.5, hexapod_fmu, seed=6), None, progress=False)
    assert not np.array_equal(a.block("x"), b.block("x"))
    assert np.array_equal(a.block("q")[0], b.block("q")[0])  # the same rest posture


def test_a_run_on_the_world_fmu_resumes_exactly(hexapod_fmu, tmp_path, monkeypatch):
    full = run_environment(environment(2.0, hexapod_fmu), tmp_path / "full", progress=False)
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == 40:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(RunInterrupted):
        run_environment(environment(2.0, hexapod_fmu), tmp_path / "run", progress=False)
    monkeypatch.setattr(Master, "step", step)
    assert (tmp_path / "run/checkpoint/world.state").stat().st_size > 10_000  # the PyBullet world
    resumed = resume_run(tmp_path / "run", progress=False)
    assert resumed.summary["resumed_at_step"] == 40
    assert (tmp_path / "run/timeseries.csv").read_bytes() == (tmp_path / "full/timeseries.csv").read_bytes()
    np.testing.assert_array_equal(resumed.learned["controller"]["C"], full.learned["controller"]["C"])


def test_a_seed_beyond_an_fmi_integer_is_one_line(hexapod_fmu):
    with pytest.raises(HomeoError, match="at most 2147483647"):
        run_environment(environment(0.1, hexapod_fmu, seed=3_000_000_000), None, progress=False)


def test_the_compliance_checker_runs_it_with_the_documented_host(hexapod_fmu, tmp_path):
    import csv
    import subprocess

    from sim.hexapod_fmu import host_environment
    from tests.test_fmi_conformance import CHECKER

    if not CHECKER.exists():
        pytest.skip(f"no {CHECKER}")
    out = tmp_path / "out.csv"
    cmd = [str(CHECKER), "-h", "0.02", "-s", "2", "-o", str(out), str(hexapod_fmu)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=host_environment())
    report = r.stdout + r.stderr
    assert "0 Warning(s)" in report and "0 Error(s)" in report, report
    with open(out) as f:
        table = list(csv.reader(f))
    up = np.array([float(row[table[0].index("up")]) for row in table[1:]])
    assert len(up) == 101 and np.all(up > 0.9)  # 2 s of the robot standing, upright
