"""Sweeps: every experiment dispatches through `sim.sweep.map_tasks`, and what ends a sweep early is one
line. An unreachable or malformed scheduler, a worker with other code, FMUs or thread settings, a
cluster that loses its workers, a local worker process that dies: each is one line on stderr (or one
`HomeoError`), and the finished tasks' results are kept in the folder. The clusters are real
(`distributed.LocalCluster`, `dask worker` processes), the dying workers really die."""

import ctypes
import functools
import json
import math
import multiprocessing
import operator
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import distributed
import pytest

from homeo.errors import HomeoError, check_scalar
from sim.cli import main
from sim.sweep import THREAD_VARIABLES, Sweep, map_tasks

ROOT = Path(__file__).resolve().parents[1]
SWEEPING = ("fig2", "fig3", "fig8", "direction", "pretraining", "exploration")


def homeo(*args, env=None, timeout=300):
    """`python -m sim.cli ARGS` in a fresh process (no progress line)."""
    return subprocess.run(
        [sys.executable, "-m", "sim.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT), "HOMEO_PROGRESS": "0", **(env or {})},
        timeout=timeout,
    )


def one_line(stderr):
    """The single line of `stderr` (asserted: one line, no traceback)."""
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    return stderr.strip()


@pytest.mark.parametrize("name", SWEEPING)
def test_an_unreachable_scheduler_is_one_line_before_anything_runs(name, tmp_path):
    start = time.monotonic()
    r = homeo(
        "reproduce", name, "--fast", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1",
        "--out", str(tmp_path / "runs"),
    )  # fmt: skip
    line = one_line(r.stderr)
    assert r.returncode == 2 and r.stdout == ""
    assert line == (
        "homeo reproduce: --scheduler tcp://127.0.0.1:1: no Dask scheduler answered within 1 s (--connect-timeout)"
    )
    assert not (tmp_path / "runs").exists()  # nothing ran, nothing written
    assert time.monotonic() - start < 30


@pytest.mark.parametrize(
    "address, why",
    [
        ("http://127.0.0.1:8786", "'http' is not a Dask transport"),
        ("tcp://", "no HOST:PORT after tcp://"),
        ("tcp://host:notaport", "port 'notaport' is not a number in 1–65535"),
        ("tcp://host:99999", "port '99999' is not a number in 1–65535"),
        ("garbage", "no scheme"),
    ],
)
def test_a_malformed_address_is_one_line(address, why, capsys):
    assert main(["reproduce", "fig8", "--fast", "--scheduler", address]) == 2
    line = one_line(capsys.readouterr().err)
    assert line == (
        f"homeo reproduce: --scheduler {address!r}: {why}; expected tcp://HOST:PORT (or tls://, ws://, "
        "wss://), e.g. tcp://127.0.0.1:8786"
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["--workers", "0"], "--workers: expected an integer ≥ 1, got 0"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "give one of them"),
        (
            ["--connect-timeout", "1"],
            "--connect-timeout 1: a timeout of a Dask cluster, only with --scheduler",
        ),
        (["--worker-timeout", "5"], "--worker-timeout 5: a timeout of a Dask cluster, only with --scheduler"),
        (
            ["--scheduler", "tcp://127.0.0.1:1", "--worker-timeout", "0"],
            "--worker-timeout: expected a number",
        ),
    ],
)
def test_options_that_cannot_apply_are_refused_not_ignored(args, message, capsys):
    assert main(["reproduce", "fig2", "--fast", *args]) == 2
    assert message in one_line(capsys.readouterr().err)


def test_a_single_task_experiment_runs_its_task_on_the_cluster(tmp_path):
    """fig2 is one task: with --scheduler it runs on the cluster, with --workers 1 on a worker
    process, and the summary is the one computed here."""
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        on_dask = homeo(
            "reproduce",
            "fig2",
            "--fast",
            "--scheduler",
            cluster.scheduler_address,
            "--out",
            str(tmp_path / "d"),
        )
    here = homeo("reproduce", "fig2", "--fast", "--out", str(tmp_path / "h"))
    worker = homeo("reproduce", "fig2", "--fast", "--workers", "1", "--out", str(tmp_path / "w"))
    summaries = []
    for r, where in ((on_dask, "d"), (here, "h"), (worker, "w")):
        assert r.returncode == 0, r.stderr
        [folder] = (tmp_path / where / "fig2").iterdir()
        summaries.append(json.loads((folder / "summary.json").read_text()))
        sweep = json.loads((folder / "meta.json").read_text())["sweep"]
        assert (
            sweep
            == {
                "d": {"workers": None, "scheduler": cluster.scheduler_address},
                "h": {"workers": None, "scheduler": None},
                "w": {"workers": 1, "scheduler": None},
            }[where]
        )
    assert summaries[0] == summaries[1] == summaries[2]


def test_workers_get_one_thread_here_and_on_the_cluster():
    local = map_tasks(os.getenv, THREAD_VARIABLES, Sweep(workers=2))
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = map_tasks(os.getenv, THREAD_VARIABLES, Sweep(scheduler=cluster.scheduler_address))
    assert local == dask == ["1", "1", "1"]


def test_a_worker_running_several_threads_is_refused():
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None
    ) as cluster:
        with pytest.raises(
            HomeoError, match=r"runs 2 threads, a local worker one task at a time; refused"
        ) as e:
            map_tasks(math.sqrt, [4.0], Sweep(scheduler=cluster.scheduler_address))
    assert "\n" not in str(e.value)


def _worker(address, pythonpath, env=()):
    """A `dask worker` process (no nanny, one thread) importing homeo from `pythonpath`."""
    clean = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    return subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-nanny",
         "--no-dashboard"],
        env={**clean, "PYTHONPATH": str(pythonpath), **dict(env)},
        cwd=pythonpath,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _copy_of_homeo(folder):
    """homeo/, sim/ and fmus/dist copied into `folder` (a checkout a worker imports from)."""
    skip = shutil.ignore_patterns("__pycache__")
    for part in ("homeo", "sim"):
        shutil.copytree(ROOT / part, folder / part, ignore=skip)
    shutil.copytree(ROOT / "fmus" / "dist", folder / "fmus" / "dist")
    return folder


ONE_THREAD = {k: "1" for k in THREAD_VARIABLES}


def _other_fmu(folder):
    with open(folder / "fmus" / "dist" / "fmi2" / "LinearController.fmu", "ab") as f:
        f.write(b"\0")  # still a zip archive: the bytes differ, not the unit
    return (
        ONE_THREAD,
        r"has another fmus/dist/fmi2/LinearController\.fmu \(sha256 [0-9a-f]{12}…, here [0-9a-f]{12}…\)",
    )


def _other_version(folder):
    info = folder / "homeo-9.9.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: homeo\nVersion: 9.9\n")
    return ONE_THREAD, r"runs homeo 9\.9, this client 0\.1\.0"


def _other_sources(folder):
    with open(folder / "sim" / "sweep.py", "a") as f:
        f.write("# edited on the worker\n")
    return ONE_THREAD, r"runs other homeo sources \(sha256 of homeo/ and sim/"


def _no_thread_settings(folder):
    return {}, r"runs with OMP_NUM_THREADS=\(unset\), local workers with 1"


@pytest.mark.parametrize("differ", [_other_fmu, _other_version, _other_sources, _no_thread_settings])
def test_a_worker_with_other_code_units_or_threads_is_refused(differ, tmp_path):
    env, message = differ(_copy_of_homeo(tmp_path))
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:
        worker = _worker(cluster.scheduler_address, tmp_path, env)
        try:
            with pytest.raises(HomeoError) as e:
                map_tasks(math.sqrt, [4.0], Sweep(scheduler=cluster.scheduler_address, worker_timeout=60))
        finally:
            worker.kill()
            worker.wait()
    text = str(e.value)
    assert "\n" not in text and text.startswith(f"--scheduler {cluster.scheduler_address}: worker tcp://")
    assert text.endswith("; refused (a sweep's tasks run the same code)")
    assert re.search(message, text), text


def test_a_cluster_that_loses_its_workers_ends_the_sweep_after_the_timeout(tmp_path):
    """A worker is killed while it runs the second task: the sweep stops `worker_timeout` seconds
    later with one line, and the first task's result is in partial.json."""
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:
        worker = _worker(cluster.scheduler_address, ROOT, ONE_THREAD)
        deadline = time.monotonic() + 60
        while not cluster.scheduler.workers and time.monotonic() < deadline:
            time.sleep(0.05)  # the worker is there before the sweep starts: the timeout is short
        killed, stop = {}, threading.Event()

        def kill_when_the_second_task_runs():
            """SIGKILL the worker 2 s into the second task (the first one's result is fetched by then)."""
            tasks, since = cluster.scheduler.tasks, None
            while not stop.is_set():
                states = {
                    str(k).split("-")[1]: t.state
                    for k, t in list(tasks.items())
                    if str(k).startswith("homeo-")
                }
                if states.get("0") == "memory" and states.get("1") == "processing":
                    since = since or time.monotonic()
                    if time.monotonic() - since > 2.0:
                        worker.send_signal(signal.SIGKILL)
                        killed["at"] = time.monotonic()
                        return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_when_the_second_task_runs, daemon=True)
        killer.start()
        sweep = Sweep(scheduler=cluster.scheduler_address, worker_timeout=1.0, folder=tmp_path / "run")
        try:
            with pytest.raises(HomeoError) as e:
                map_tasks(time.sleep, [0.0, 120.0, 120.0], sweep, labels=["a", "b", "c"])
        finally:
            stop.set()
            worker.kill()
            worker.wait()
            killer.join()
    ended = time.monotonic()
    assert str(e.value) == (
        f"--scheduler {cluster.scheduler_address}: the cluster had no worker for 1 s (--worker-timeout); the "
        f"sweep stopped; 1 of 3 tasks had finished: their results are in {tmp_path / 'run' / 'partial.json'}"
    )
    assert e.value.exit_status == 1 and "at" in killed and 1.0 <= ended - killed["at"] < 15
    partial = json.loads((tmp_path / "run" / "partial.json").read_text())
    assert partial["finished"] == [{"task": 0, "label": "a", "result": None}]
    assert partial["unfinished"] == ["b", "c"]
    assert (tmp_path / "run" / "error.txt").read_text().startswith("--scheduler ")


@pytest.mark.parametrize(
    "death, how",
    [
        (functools.partial(os._exit, 3), "exit status 3"),
        (functools.partial(ctypes.string_at, 0), "signal SIGSEGV"),
    ],
)
def test_a_local_worker_that_dies_ends_the_sweep_naming_its_task(death, how, tmp_path):
    """Three tasks on one worker process: the first finishes, the second kills its process (os._exit,
    a segfault): one line naming it, the first result kept in partial.json, no worker left."""
    tasks = [functools.partial(math.sqrt, 4.0), death, functools.partial(math.sqrt, 9.0)]
    with pytest.raises(HomeoError) as e:
        map_tasks(operator.call, tasks, Sweep(workers=1, folder=tmp_path / "run"), labels=["a", "b", "c"])
    partial = tmp_path / "run" / "partial.json"
    assert str(e.value) == (
        f"the worker process running task 'b' died ({how}); 1 of 3 tasks had finished: their results are "
        f"in {partial}"
    )
    assert e.value.exit_status == 1
    saved = json.loads(partial.read_text())
    assert saved["finished"] == [{"task": 0, "label": "a", "result": 2.0}] and saved["unfinished"] == [
        "b",
        "c",
    ]
    assert multiprocessing.active_children() == []


def test_a_task_error_names_its_task_and_keeps_the_others(tmp_path):
    """A task that raises a HomeoError ends the sweep with its message, naming the task; the result
    of the task before it is kept."""
    tasks = [functools.partial(math.sqrt, 4.0), functools.partial(check_scalar, "gain", "high")]
    with pytest.raises(HomeoError) as e:
        map_tasks(operator.call, tasks, Sweep(workers=1, folder=tmp_path / "run"), labels=["a", "b"])
    assert str(e.value) == (
        f"b: gain: expected a number, got 'high'; 1 of 2 tasks had finished: their results are in "
        f"{tmp_path / 'run' / 'partial.json'}"
    )
    assert json.loads((tmp_path / "run" / "partial.json").read_text())["unfinished"] == ["b"]


def test_an_interrupted_experiment_keeps_its_finished_seeds_in_its_folder(tmp_path):
    """Ctrl-C once the first of three fig8 seeds is done (the progress line counts it): exit 130, and
    the run's folder `<out>/fig8/<stamp>_s0/` holds that seed's result in partial.json."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "reproduce", "fig8", "--fast", "--seeds", "3", "--workers", "1",
         "--progress", "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    seen, deadline = b"", time.monotonic() + 240
    while b"1/3 [" not in seen and proc.poll() is None and time.monotonic() < deadline:
        seen += os.read(proc.stderr.fileno(), 4096)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    [folder] = (tmp_path / "fig8").iterdir()
    partial = folder / "partial.json"
    assert proc.returncode == 130, err.decode()[-2000:]
    last = err.decode().strip().splitlines()[-1].split("\r")[-1]
    assert last == f"homeo reproduce: interrupted; 1 of 3 tasks had finished: their results are in {partial}"
    assert re.fullmatch(r"\d{8}T\d{6}Z_s0", folder.name)
    saved = json.loads(partial.read_text())
    assert [t["label"] for t in saved["finished"]] == ["seed 0"] and saved["unfinished"] == [
        "seed 1",
        "seed 2",
    ]
    assert saved["finished"][0]["result"]["summary"]["designed"]["mean_speed"] != 0
    assert (folder / "error.txt").read_text() == "interrupted\n"
