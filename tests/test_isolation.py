"""A foreign unit runs out of process (sim.isolation): its segfault, abort, exit or hang in native
code ends `homeo run` in one line naming the unit, the call and the step, with error.txt, every row
before it kept and a non-zero exit; SIGINT works while it hangs; homeo's own units stay in process
and an isolated unit computes exactly what it computes in process."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty import build_faulty_fmu  # noqa: E402

ROOT = Path(__file__).parent.parent

ENV = """name = "foreign"
duration = {duration}
seed = 3
control_interval = 0.02

[physics]
settle_time = 0.1

[output]
plots = false
gif = false

[units.controller]
fmu = "{fmu}"
isolation = "{isolation}"
timeout = {timeout}

[units.controller.parameters]
gain = 0.5
crash_step = {crash_step}
crash_kind = {crash_kind}
"""


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_faulty_fmu(tmp_path_factory.mktemp("unit"))


def environment(tmp_path, fmu, crash_kind=0, crash_step=60, isolation="auto", timeout=10.0, duration=2.0):
    path = tmp_path / "environment.toml"
    path.write_text(
        ENV.format(
            fmu=fmu,
            isolation=isolation,
            timeout=timeout,
            crash_step=crash_step,
            crash_kind=crash_kind,
            duration=duration,
        )
    )
    return path


def homeo(*args):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    cmd = [sys.executable, "-m", "sim.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)


def start_run(*args):
    """`homeo run ARGS` started in the background (stderr captured, as a user sees it)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HOMEO_PROGRESS": "0"}
    cmd = [sys.executable, "-m", "sim.cli", "run", *map(str, args)]
    return subprocess.Popen(
        cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=ROOT, env=env
    )


def wait_for_rows(out, pattern, lines):
    """Wait (at most 60 s) until a time series under `out` matching `pattern` has more than `lines`
    lines on disk."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        csv = list(out.glob(pattern))
        if csv and len(csv[0].read_text().splitlines()) > lines:
            return
        time.sleep(0.02)


def folder_of(out):
    (folder,) = (out / "foreign").iterdir()
    return folder


@pytest.mark.parametrize(
    "kind, why",
    [(1, "crashed (SIGSEGV)"), (2, "crashed (SIGABRT)"), (3, "exited with status 0")],
    ids=["segfault", "abort", "exit0"],
)
def test_a_crash_in_native_code_is_one_line_and_keeps_the_rows(tmp_path, fmu, kind, why):
    r = homeo("run", str(environment(tmp_path, fmu, crash_kind=kind)), "--out", str(tmp_path / "runs"))
    err = r.stderr.strip().splitlines()
    assert r.returncode not in (0, 139, 134) and len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "unit 'controller'" in err[0] and why in err[0] and "at step 60" in err[0], err
    assert "DoStep" in err[0], err
    folder = folder_of(tmp_path / "runs")
    rows = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == 60  # every step before the crash
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["complete"] is False and why in summary["error"]
    assert why in (folder / "error.txt").read_text()


def test_a_hang_becomes_one_line_after_the_timeout(tmp_path, fmu):
    start = time.monotonic()
    r = homeo(
        "run", str(environment(tmp_path, fmu, crash_kind=4, timeout=1.5)), "--out", str(tmp_path / "runs")
    )
    err = r.stderr.strip().splitlines()
    assert r.returncode != 0 and len(err) == 1 and "did not answer within 1.5 s" in err[0], r.stderr
    assert "at step 60" in err[0] and time.monotonic() - start < 30
    rows = np.loadtxt(folder_of(tmp_path / "runs") / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == 60


def test_sigint_while_the_unit_hangs_ends_the_run(tmp_path, fmu):
    path = environment(tmp_path, fmu, crash_kind=4, timeout=600.0)
    p = start_run(path, "--out", tmp_path / "runs")
    wait_for_rows(tmp_path / "runs", "foreign/*/timeseries.csv", 50)  # the rows before the hang
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    lines = err.strip().splitlines()
    assert p.returncode == 128 + signal.SIGINT and len(lines) == 1, err
    assert "stopped by SIGINT" in lines[0] and "unit 'controller'" in lines[0], err
    rows = np.loadtxt(folder_of(tmp_path / "runs") / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == 60


def test_isolated_and_in_process_runs_are_bit_identical(tmp_path, fmu):
    """The same foreign unit (no crash) in a child process and in this one: the same rows."""
    out = {}
    for isolation in ("process", "none"):
        path = environment(tmp_path, fmu, crash_step=-1, isolation=isolation)
        r = homeo("run", str(path), "--out", str(tmp_path / isolation))
        assert r.returncode == 0, r.stderr
        folder = folder_of(tmp_path / isolation)
        out[isolation] = (folder / "timeseries.csv").read_bytes()
        meta = json.loads((folder / "meta.json").read_text())
        assert meta["units"]["controller"]["isolation"] == isolation
    assert out["process"] == out["none"]


def test_homeos_own_unit_runs_in_process_under_auto(tmp_path):
    r = homeo(
        "run",
        "--duration",
        "0.5",
        "--set",
        "output.gif=false",
        "--set",
        "output.plots=false",
        "--out",
        str(tmp_path),
    )
    assert r.returncode == 0, r.stderr
    (folder,) = (tmp_path / "homeokinesis").iterdir()
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["units"]["controller"]["isolation"] == "none"


def test_a_foreign_unit_is_isolated_under_auto(tmp_path, fmu):
    r = homeo(
        "run", str(environment(tmp_path, fmu, crash_step=-1, duration=0.5)), "--out", str(tmp_path / "runs")
    )
    assert r.returncode == 0, r.stderr
    meta = json.loads((folder_of(tmp_path / "runs") / "meta.json").read_text())
    assert meta["units"]["controller"]["isolation"] == "process"


def test_an_isolated_unit_is_checkpointed_and_resumed_exactly(tmp_path, fmu):
    """SIGTERM mid-run with the unit in a child process: the checkpoint holds its state, and the
    resumed run equals the uninterrupted one byte for byte."""
    path = environment(tmp_path, fmu, crash_step=-1, isolation="process", duration=6.0)
    full = homeo("run", str(path), "--out", str(tmp_path / "full"))
    assert full.returncode == 0, full.stderr
    p = start_run(path, "--out", tmp_path / "cut")
    wait_for_rows(tmp_path / "cut", "foreign/*/timeseries.csv", 20)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    folder = folder_of(tmp_path / "cut")
    if p.returncode == 0:
        pytest.skip("the run ended before the signal arrived")
    assert p.returncode == 128 + signal.SIGTERM and (folder / "checkpoint").is_dir(), err
    r = homeo("run", "--resume", str(folder))
    assert r.returncode == 0, r.stderr
    assert (folder / "timeseries.csv").read_bytes() == (
        folder_of(tmp_path / "full") / "timeseries.csv"
    ).read_bytes()


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_a_binary_without_fmi2dostep_is_one_line(tmp_path, isolation):
    """The faulty unit compiled without its fmi2DoStep: refused before the run, naming the function."""
    import subprocess as sp
    import zipfile

    import fmpy
    from faulty import model_description

    source = (Path(__file__).parent / "units/faulty.c").read_text()
    (tmp_path / "nostep.c").write_text(source.replace("fmi2Status fmi2DoStep(", "fmi2Status unused_step("))
    headers = Path(fmpy.__file__).parent / "c-code"
    lib = tmp_path / "Faulty.so"
    sp.run(
        [
            "gcc",
            "-std=c99",
            "-shared",
            "-fPIC",
            f"-I{headers}",
            str(tmp_path / "nostep.c"),
            "-lm",
            "-o",
            str(lib),
        ],
        check=True,
    )
    fmu = tmp_path / "NoStep.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", model_description(12))
        z.write(lib, "binaries/linux64/Faulty.so")
    r = homeo(
        "run",
        str(environment(tmp_path, fmu, crash_step=-1, isolation=isolation)),
        "--out",
        str(tmp_path / "runs"),
    )
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "NoStep.fmu" in err[0] and "does not export fmi2DoStep" in err[0], err
    assert not (tmp_path / "runs").exists()  # refused before any folder was made


PLANT = ROOT / "fmus/dist/fmi2/CoupledPendulums.fmu"


def plant_environment(tmp_path, isolation, duration=4.0):
    text = (ROOT / "environments/pendulums.toml").read_text()
    text = text.replace(
        'fmu = "../fmus/dist/fmi2/CoupledPendulums.fmu"', f'fmu = "{PLANT}"\nisolation = "{isolation}"'
    )
    text = text.replace(
        'fmu = "../fmus/dist/fmi2/Homeokinetic2.fmu"', f'fmu = "{ROOT}/fmus/dist/fmi2/Homeokinetic2.fmu"'
    )
    path = tmp_path / f"plant_{isolation}.toml"
    path.write_text(text)
    return path


def test_an_isolated_plant_world_gives_the_same_rows(tmp_path):
    out = {}
    for isolation in ("process", "none"):
        r = homeo(
            "run",
            str(plant_environment(tmp_path, isolation)),
            "--duration",
            "4",
            "--out",
            str(tmp_path / isolation),
        )
        assert r.returncode == 0, r.stderr
        (folder,) = (tmp_path / isolation / "pendulums").iterdir()
        out[isolation] = (folder / "timeseries.csv").read_bytes()
        assert json.loads((folder / "meta.json").read_text())["world"]["isolation"] == isolation
    assert out["process"] == out["none"]


def test_a_plant_worlds_child_killed_mid_run_is_one_line(tmp_path):
    """The plant's process dies under it (SIGKILL from outside, as a crash would end it): one line
    naming the world and the step, the rows before it kept."""
    path = plant_environment(tmp_path, "process", duration=600.0)
    p = start_run(path, "--duration", "600", "--out", tmp_path / "runs")
    wait_for_rows(tmp_path / "runs", "pendulums/*/timeseries.csv", 0)
    children = Path(f"/proc/{p.pid}/task/{p.pid}/children").read_text().split()
    spawned = [c for c in children if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
    assert spawned, children
    for c in spawned:
        os.kill(int(c), signal.SIGKILL)
    _, err = p.communicate(timeout=60)
    lines = err.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert "unit 'world' crashed (SIGKILL)" in lines[0] and "at step" in lines[0], err
    (folder,) = (tmp_path / "runs" / "pendulums").iterdir()
    assert "crashed (SIGKILL)" in (folder / "error.txt").read_text()
