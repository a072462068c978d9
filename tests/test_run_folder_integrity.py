"""A run folder cannot be corrupted silently: `homeo run --resume` verifies the checkpoint against the
folder (its own hash, the settings, the rows up to its step, every state file) and refuses a damaged,
foreign or mismatched one in one line; one process at a time writes a folder; a full disk or a
read-only folder is one line, the time series ends at a row boundary and the last whole checkpoint is
kept. The untampered resume stays bit-identical (tests/test_resume.py)."""

import contextlib
import errno
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError
from sim.checkpoint import RunInterrupted
from sim.config import load_config
from sim.master import Master
from sim.run import resume_run, run_environment

ROOT = Path(__file__).parent.parent
K = 150  # the step after which the run is interrupted


def config(seed=11, duration=6.0, **output):
    cfg = load_config(
        ROOT / "environment.toml",
        overrides=["output.gif=false", "output.plots=false"],
        duration=duration,
        seed=seed,
    )
    cfg["output"].update(output)
    return cfg


def interrupted(folder, monkeypatch, cfg, at=K):
    """A run of `cfg` into `folder`, stopped by a real SIGTERM right after step `at`."""
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == at:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(RunInterrupted):
        run_environment(cfg, folder, progress=False)
    monkeypatch.setattr(Master, "step", step)
    return folder


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """Two interrupted run folders, seeds 11 and 1, to copy and tamper with."""
    mp = pytest.MonkeyPatch()
    base = tmp_path_factory.mktemp("stopped")
    try:
        return {s: interrupted(base / f"s{s}", mp, config(seed=s)) for s in (11, 1)}
    finally:
        mp.undo()


def resume(folder, *extra):
    """`homeo run --resume folder` as a user runs it; (status, stderr lines, stdout)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "run", "--resume", str(folder), *extra],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
    )
    return r.returncode, r.stderr.strip().splitlines(), r.stdout


def refused(folder, *needles):
    status, err, _ = resume(folder)
    assert status != 0 and len(err) == 1 and "Traceback" not in err[0], err
    for n in needles:
        assert n in err[0], err
    return err[0]


def copy(stopped, tmp_path, seed=11):
    return Path(shutil.copytree(stopped[seed], tmp_path / "run"))


def flip_bit(path, offset=-100):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


def test_a_flipped_bit_in_a_unit_state_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    flip_bit(folder / "checkpoint/units/controller.state")
    refused(folder, "controller.state", "damaged")
    assert (folder / "checkpoint").is_dir()  # nothing is removed: the user can look


def test_a_flipped_bit_in_the_physics_snapshot_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    flip_bit(
        folder / "checkpoint/physics.bullet",
        offset=len((folder / "checkpoint/physics.bullet").read_bytes()) // 2,
    )
    refused(folder, "physics.bullet", "damaged")


def test_an_edited_state_json_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    path = folder / "checkpoint/state.json"
    state = json.loads(path.read_text())
    state["noise_i"] = (state["noise_i"] + 1) % 500
    path.write_text(json.dumps(state))
    refused(folder, "state.json", "damaged")


def test_an_undecodable_state_json_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    (folder / "checkpoint/state.json").write_bytes(b"\xff\xfe{not json")
    refused(folder, "state.json", "damaged")


def test_another_seeds_checkpoint_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    shutil.rmtree(folder / "checkpoint")
    shutil.copytree(stopped[1] / "checkpoint", folder / "checkpoint")
    refused(folder, "config.toml", "seed differs")


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("friction = 1.0", "friction = 0.8", "physics.friction"),
        ("sensor_noise = 0.05", "sensor_noise = 0.1", "robot.sensor_noise"),
    ],
)
def test_an_edited_config_is_refused(stopped, tmp_path, old, new, key):
    folder = copy(stopped, tmp_path)
    text = (folder / "config.toml").read_text()
    assert old in text, text
    (folder / "config.toml").write_text(text.replace(old, new))
    refused(folder, key, "differs")


def test_an_edit_to_the_output_table_is_allowed(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    text = (folder / "config.toml").read_text()
    (folder / "config.toml").write_text(text.replace("plots = false", "plots = true"))
    status, err, _ = resume(folder)
    assert status == 0, err
    assert (folder / "legs.png").is_file() and not (folder / "checkpoint").exists()


def test_rounded_rows_are_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    path = folder / "timeseries.csv"
    head, *rows = path.read_text().splitlines()
    rounded = [",".join(f"{float(v):.6g}" for v in r.split(",")) for r in rows]
    path.write_text("\n".join([head, *rounded]) + "\n")
    refused(folder, "timeseries.csv", f"first {K} rows differ")


def test_missing_rows_are_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    path = folder / "timeseries.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[: K // 2]))
    refused(folder, "timeseries.csv", f"expected at least {K}")


def test_a_second_writer_of_one_folder_is_refused(stopped, tmp_path):
    """While a run holds the folder (its lock), a resume of it is refused and changes nothing."""
    folder = copy(stopped, tmp_path)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as the running homeo holds it
        refused(folder, "another homeo run is writing this run folder")
    finally:
        os.close(fd)
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    status, err, _ = resume(folder)  # the lock gone, the resume runs
    assert status == 0, err


def test_two_resumes_at_once_give_one_complete_run(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    cmd = [sys.executable, "-m", "sim.cli", "run", "--resume", str(folder)]
    procs = [
        subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=ROOT, env=env)
        for _ in range(2)
    ]
    outs = [(p.wait(), p.stderr.read()) for p in procs]
    ok = [s for s, _ in outs if s == 0]
    assert len(ok) == 1, outs  # the other found the folder locked or its checkpoint used up
    for s, err in outs:
        if s != 0:  # the loser: one line, either the lock or the checkpoint the winner used up
            assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    t = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)[:, 0]
    assert len(t) == 300 and np.all(np.diff(t) > 0)  # every step once, time never goes back


def test_a_failed_checkpoint_keeps_the_previous_one(stopped, tmp_path, monkeypatch):
    """Resumed, then interrupted again while the disk is full: the second checkpoint cannot be
    written, the run says so in one line, and the first checkpoint is still there and whole."""
    import sim.checkpoint as checkpoint

    folder = copy(stopped, tmp_path)
    before = (folder / "checkpoint/state.json").read_bytes()
    real = checkpoint.write_checkpoint

    def disk_full(folder, master, units, config):
        (Path(folder) / "checkpoint.tmp" / "units").mkdir(parents=True, exist_ok=True)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("sim.run.write_checkpoint", disk_full)
    step = Master.step

    def step_then_signal(self, row):
        step(self, row)
        if self.k == K + 50:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Master, "step", step_then_signal)
    with pytest.raises(HomeoError, match=r"cannot write the checkpoint .*No space left on device"):
        resume_run(folder, progress=False)
    monkeypatch.setattr(Master, "step", step)
    monkeypatch.setattr("sim.run.write_checkpoint", real)
    assert (folder / "checkpoint/state.json").read_bytes() == before
    status, err, _ = resume(folder)  # and it resumes from it
    assert status == 0, err


@contextlib.contextmanager
def small_tmpfs(path, size):
    """A tmpfs of `size` at `path` (root only); skipped where mounting is not allowed."""
    path.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode().strip()}); the in-process cases cover it")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def homeo_run(out, *extra):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim.cli",
            "run",
            "--set",
            "output.gif=false",
            "--set",
            "output.plots=false",
            "--out",
            str(out),
            *extra,
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
    )
    return r.returncode, r.stderr.strip().splitlines()


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root (CI runs as root)")
def test_a_full_disk_mid_run_is_one_line_and_the_rows_end_whole(tmp_path):
    """The disk fills while the run streams its rows (another program takes the space once the
    run has started): one line naming the folder and the cause, no traceback, and a time series
    that ends with the last whole block."""
    import time

    with small_tmpfs(tmp_path / "small", "48m") as out:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
        cmd = [sys.executable, "-m", "sim.cli", "run", "--set", "output.gif=false", "--out", str(out)]
        p = subprocess.Popen(
            [*cmd, "--duration", "600"],
            stderr=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            text=True,
            cwd=ROOT,
            env=env,
        )
        deadline = time.monotonic() + 60
        while not list(out.glob("homeokinesis/*/timeseries.csv")) and time.monotonic() < deadline:
            time.sleep(0.05)
        st = os.statvfs(out)
        with open(out / "filler", "wb") as f:  # leaves a few rows' worth free
            with contextlib.suppress(OSError):
                f.write(b"\0" * max(0, st.f_bavail * st.f_frsize - 4096))
        status, err = p.wait(), p.stderr.read().strip().splitlines()
        assert status != 0 and len(err) == 1 and "Traceback" not in err[0], err
        assert "No space left on device" in err[0] and "timeseries.csv" in err[0], err
        (folder,) = (out / "homeokinesis").iterdir()
        assert str(folder) in err[0]
        text = (folder / "timeseries.csv").read_bytes()
        assert text.endswith(b"\n")  # the last whole block, no half row
        lines = text.decode().splitlines()
        assert len(lines) > 50 and {len(line.split(",")) for line in lines} == {45}


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root (CI runs as root)")
def test_a_read_only_output_folder_is_one_line(tmp_path):
    with small_tmpfs(tmp_path / "ro", "1m") as out:
        subprocess.run(["mount", "-o", "remount,ro", str(out)], check=True)
        status, err = homeo_run(out, "--duration", "1")
        assert status != 0 and len(err) == 1 and "Traceback" not in err[0], err
        assert "read-only" in err[0].lower() and str(out) in err[0], err


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
def test_sigkill_during_resumes_then_resume_is_bit_identical(tmp_path, monkeypatch, fmi):
    """A resume killed with SIGKILL at several points (no checkpoint of its own, its CSV longer than
    the checkpoint's rows, perhaps a half-written checkpoint.tmp) resumes again from the checkpoint it
    started from, and the run ends bit-identical to one never interrupted (FMI 2.0 and 3.0)."""
    import time

    cfg = config(seed=5, duration=20.0)
    cfg["units"]["controller"]["fmu"] = str(ROOT / f"fmus/dist/{fmi}/Homeokinetic.fmu")
    full = tmp_path / "full"
    run_environment(cfg, full, progress=False)
    folder = interrupted(tmp_path / "run", monkeypatch, cfg)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    cmd = [sys.executable, "-m", "sim.cli", "run", "--resume", str(folder)]
    killed = 0
    for rows in (K + 60, K + 300, K + 600):  # kill each resume once the CSV holds this many rows
        p = subprocess.Popen(cmd, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL, cwd=ROOT, env=env)
        deadline = time.monotonic() + 60
        while p.poll() is None and time.monotonic() < deadline:
            if len((folder / "timeseries.csv").read_bytes().splitlines()) > rows:
                p.send_signal(signal.SIGKILL)
                killed += 1
                break
            time.sleep(0.005)
        p.wait()
        if not (folder / "checkpoint").exists():  # that resume had finished before the kill
            break
    assert killed >= 2  # at least two resumes died mid-run
    if (folder / "checkpoint").exists():
        status, err, _ = resume(folder)
        assert status == 0, err
    assert (folder / "timeseries.csv").read_bytes() == (full / "timeseries.csv").read_bytes()


@pytest.mark.parametrize("content", ["42", "[1, 2]", '{"k": 150}'], ids=["number", "list", "no-record"])
def test_a_state_json_without_its_record_is_refused(stopped, tmp_path, content):
    folder = copy(stopped, tmp_path)
    (folder / "checkpoint/state.json").write_text(content)
    refused(folder, "state.json", "no integrity record")


def test_a_checkpoint_that_is_a_file_is_refused(stopped, tmp_path):
    folder = copy(stopped, tmp_path)
    shutil.rmtree(folder / "checkpoint")
    (folder / "checkpoint").write_text("not a folder")
    refused(folder, "no checkpoint")
