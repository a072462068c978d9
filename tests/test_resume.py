"""SIGINT/SIGTERM during a run flush the time series and write a checkpoint (serialized FMU states,
physics, noise generator); resuming gives exactly the run that was never interrupted: every column of
timeseries.csv and every learned matrix bit-identical (see sim/checkpoint.py for why)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError
from sim.checkpoint import RunInterrupted
from sim.config import load_config
from sim.master import Master
from sim.run import resume_run, run_environment

ROOT = Path(__file__).parent.parent
K = 333  # the step after which the run is interrupted


def config(duration=16.0):
    return load_config(
        ROOT / "environment.toml",
        overrides=["output.gif=false", "output.plots=false"],
        duration=duration,
        seed=11,
    )


def interrupted_run(folder, monkeypatch, signum=signal.SIGTERM):
    """Run with a real signal sent to this process right after step K."""
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == K:
            os.kill(os.getpid(), signum)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(RunInterrupted) as e:
        run_environment(config(), folder, progress=False)
    monkeypatch.setattr(Master, "step", step)
    return e.value


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("full") / "run"
    run_environment(config(), folder, progress=False)
    return folder


def test_signal_flushes_rows_and_writes_checkpoint(tmp_path, monkeypatch, uninterrupted):
    folder = tmp_path / "run"
    e = interrupted_run(folder, monkeypatch)
    assert (e.step, e.exit_status) == (K, 128 + signal.SIGTERM)
    assert f"interrupted by SIGTERM after step {K}" in str(e) and f"--resume {folder}" in str(e)
    lines = (folder / "timeseries.csv").read_text().splitlines()
    full = (uninterrupted / "timeseries.csv").read_text().splitlines()
    assert lines == full[: 1 + K]  # every row up to the signal, exactly as in the full run
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["steps"] == K and summary["complete"] is False and "SIGTERM" in summary["error"]
    cp = folder / "checkpoint"
    state = json.loads((cp / "state.json").read_text())
    assert state["k"] == K and (cp / "physics.bullet").stat().st_size > 0
    assert "controller.C" in np.load(folder / "learned.npz").files  # C as it was when the run stopped
    assert (cp / "units" / "controller.state").stat().st_size > 1000  # C, A, buffers, counter, RNG


def test_fmi3_unit_resumes_bit_identically(tmp_path, monkeypatch):
    fmi3 = config()
    fmi3["units"]["controller"]["fmu"] = str(ROOT / "fmus/dist/fmi3/Homeokinetic.fmu")
    full = run_environment(fmi3, tmp_path / "full", progress=False)
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == K:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(RunInterrupted):
        run_environment(fmi3, tmp_path / "run", progress=False)
    monkeypatch.setattr(Master, "step", step)
    resumed = resume_run(tmp_path / "run", progress=False)
    assert (tmp_path / "run/timeseries.csv").read_bytes() == (tmp_path / "full/timeseries.csv").read_bytes()
    np.testing.assert_array_equal(resumed.learned["controller"]["C"], full.learned["controller"]["C"])


@pytest.mark.parametrize("physics", ["replay", "snapshot"])
def test_resume_is_bit_identical_to_the_uninterrupted_run(tmp_path, monkeypatch, uninterrupted, physics):
    folder = tmp_path / "run"
    interrupted_run(folder, monkeypatch)
    assert (folder / "error.txt").exists()  # the interruption, until the run completes
    if physics == "replay":
        result = resume_run(folder, progress=False)
    else:
        result = run_environment(
            load_config(folder / "config.toml"), folder, progress=False, resume="snapshot"
        )
    assert result.summary["complete"] and result.summary["resumed_at_step"] == K
    assert (folder / "timeseries.csv").read_bytes() == (uninterrupted / "timeseries.csv").read_bytes()
    a, b = np.load(uninterrupted / "learned.npz"), np.load(folder / "learned.npz")
    assert sorted(a.files) == sorted(b.files) and "controller.C" in a.files
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])
    assert not (folder / "checkpoint").exists()  # used up
    assert not (folder / "error.txt").exists()  # complete: no error left behind
    assert "error" not in json.loads((folder / "summary.json").read_text())


def test_resumed_gif_frames_equal_the_uninterrupted_ones(tmp_path, monkeypatch):
    gif = config(6.0)
    gif["output"].update(gif=True, gif_frames=12, gif_width=64)
    full = run_environment(gif, tmp_path / "full", progress=False)
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == 157:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(RunInterrupted):
        run_environment(gif, tmp_path / "run", progress=False)
    monkeypatch.setattr(Master, "step", step)
    resumed = resume_run(tmp_path / "run", progress=False)
    assert len(resumed.frames) == len(full.frames) == 12
    for a, b in zip(full.frames, resumed.frames):
        np.testing.assert_array_equal(a, b)
    assert (tmp_path / "run/hexapod.gif").read_bytes() == (tmp_path / "full/hexapod.gif").read_bytes()


def test_resume_without_checkpoint_is_one_line(tmp_path, uninterrupted):
    with pytest.raises(HomeoError, match="no checkpoint"):
        resume_run(uninterrupted)
    with pytest.raises(HomeoError, match="no config.toml"):
        resume_run(tmp_path)


def test_resume_refuses_a_changed_fmu(tmp_path, monkeypatch):
    import shutil

    fmu = tmp_path / "Homeokinetic.fmu"
    shutil.copy(ROOT / "fmus/dist/fmi2/Homeokinetic.fmu", fmu)
    folder = tmp_path / "run"
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == 20:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(Master, "step", step_then_signal)
    cfg = config(2.0)
    cfg["units"]["controller"]["fmu"] = str(fmu)
    with pytest.raises(RunInterrupted):
        run_environment(cfg, folder, progress=False)
    monkeypatch.setattr(Master, "step", step)
    shutil.copy(ROOT / "fmus/dist/fmi3/Homeokinetic.fmu", fmu)  # another build under the same name
    with pytest.raises(HomeoError, match="not the FMU the run started with"):
        resume_run(folder, progress=False)


def homeo(*args, **kw):
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "sim.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        **kw,
    )


def test_cli_sigint_then_resume(tmp_path):
    common = [
        "run",
        ROOT / "environment.toml",
        "--duration",
        "100",
        "--seed",
        "5",
        "--set",
        "output.gif=false",
        "--set",
        "output.plots=false",
    ]
    p = homeo(*common, "--out", tmp_path / "a")
    csv = None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and p.poll() is None:  # wait until rows are streaming
        found = list((tmp_path / "a").glob("*/*/timeseries.csv"))
        if found and len(found[0].read_text().splitlines()) > 100:
            csv = found[0]
            break
        time.sleep(0.01)
    assert csv is not None and p.poll() is None, "the run ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("writing ")]
    assert "Traceback" not in err and len(lines) == 1 and "interrupted by SIGINT" in lines[0]
    folder = csv.parent
    r = homeo("run", "--resume", folder)
    out, err = r.communicate(timeout=120)
    assert r.returncode == 0, err
    full = homeo(*common, "--out", tmp_path / "b")
    full.communicate(timeout=120)
    (full_csv,) = (tmp_path / "b").glob("*/*/timeseries.csv")
    assert csv.read_bytes() == full_csv.read_bytes()


def test_resume_refuses_other_options():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim.cli",
            "run",
            "--resume",
            "somewhere",
            "--duration",
            "5",
            "--set",
            "seed=3",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (
        "homeo run: --resume somewhere: continues the run with the config.toml of its "
        "folder; --duration, --set cannot be combined with it"
    )
