"""Progress lines (sim.progress): a long command shows what is running and an estimate of the
remaining time on stderr; --quiet silences it; without a terminal it is off unless asked; a
sweep's workers report through the parent; showing progress changes nothing a run computes."""

import copy
import fcntl
import os
import re
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest

from sim import progress
from sim.config import load_config
from sim.run import run_environment

ROOT = Path(__file__).resolve().parent.parent


def homeo(*args):
    env = {k: v for k, v in os.environ.items() if k != "HOMEO_PROGRESS"}
    env["OMP_NUM_THREADS"] = "1"
    cmd = [sys.executable, "-m", "sim.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)


def frames(stderr):
    """The successive states of the progress line (tqdm redraws it after a carriage return)."""
    return [f.strip() for f in re.split(r"[\r\n]", stderr) if f.strip()]


def test_reproduce_shows_its_progress_line(tmp_path):
    r = homeo("reproduce", "fig2", "--fast", "--progress", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    live = [f for f in frames(r.stderr) if f.startswith("reproduce fig2")]
    assert live and all(re.match(r"reproduce fig2: \d+ s simulated \[", f) for f in live), r.stderr
    assert "wall" in r.stdout and "reproduce fig2" not in r.stdout  # the result on stdout, clean


def test_a_commands_line_says_what_runs_and_when_the_loop_ends(capsys, monkeypatch):
    """Inside a command, loops add their simulated seconds to the command's line and say which
    units run, how far the loop is and, at its pace so far, when it ends."""
    monkeypatch.setattr(progress, "REDRAW_EVERY", 0.0)  # draw every new text (no waiting here)
    monkeypatch.setattr(progress, "FALLBACK_COLUMNS", 300)  # stderr is captured: no terminal width
    with progress.forced(True), progress.command("reproduce figX"):
        loop = progress.loop("Homeokinetic2 + actor_critic", 100.0, 20.0)
        for s in range(1, 11):
            loop.at(float(s), 100.0 + s)
        loop.close()
        again = progress.loop("LinearController", 0.0, 5.0)
        again.at(1.0, 1.0)
        again.close()
    shown = frames(capsys.readouterr().err)
    assert any(
        re.match(
            r"reproduce figX: 10 s simulated .*Homeokinetic2 \+ actor_critic 10/20 s \(t = 110 s, ends in", f
        )
        for f in shown
    ), shown
    assert any(re.match(r"reproduce figX: 11 s simulated .*LinearController 1/5 s", f) for f in shown), shown


def test_quiet_and_no_terminal_mean_no_progress_line(tmp_path):
    quiet = homeo("reproduce", "fig2", "--fast", "--quiet", "--out", str(tmp_path / "q"))
    default = homeo("reproduce", "fig2", "--fast", "--out", str(tmp_path / "d"))  # stderr is a pipe
    for r in (quiet, default):
        assert r.returncode == 0, r.stderr
        assert r.stderr == ""
        assert "wall" in r.stdout


def test_sweep_workers_report_through_the_parent(tmp_path):
    r = homeo("reproduce", "fig3", "--fast", "--workers", "2", "--progress", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    lines = [f for f in frames(r.stderr) if f.startswith("reproduce fig3 · tasks")]
    assert any(re.search(r"\b[RH] seed \d: \S+ \d+/\d+ s", f) for f in lines), r.stderr  # a worker's loop
    assert any("/4 [" in f and "<" in f for f in lines)  # tasks done of 4, with the remaining time
    redraws = {}
    for f in lines:
        redraws.setdefault(re.search(r"(\d)/4 \[", f).group(1), set()).add(f)
    assert any(len(v) >= 2 for v in redraws.values())  # redrawn while tasks run, not only as they end


def test_a_loop_without_a_line_draws_its_own_with_an_estimate(capsys):
    with progress.forced(True):
        loop = progress.loop("Homeokinetic", 0.0, 10.0)
        for s in range(1, 11):
            loop.at(float(s), float(s))
        loop.close()
    err = capsys.readouterr().err
    assert "Homeokinetic" in err and "/10 s simulated" in err


def test_progress_is_off_when_not_asked_and_stderr_is_a_pipe(monkeypatch):
    pytest.importorskip("ipykernel")  # imported (as by the notebook tests), yet this is no kernel
    monkeypatch.delenv("HOMEO_PROGRESS", raising=False)
    monkeypatch.setattr(sys, "stderr", open(os.devnull, "w"))  # not a terminal
    progress.configure(None)
    assert not progress.shown() and progress.loop("x", 0.0, 1.0) is None
    monkeypatch.setenv("HOMEO_PROGRESS", "1")
    assert progress.shown()
    with progress.forced(False):
        assert not progress.shown()


def test_showing_progress_changes_nothing_computed(tmp_path):
    cfg = copy.deepcopy(load_config(ROOT / "environment.toml", duration=3.0))
    cfg["output"].update(plots=False, gif=False)
    shown = run_environment(cfg, folder=tmp_path / "a", progress=True)
    hidden = run_environment(cfg, folder=tmp_path / "b", progress=False)
    assert np.array_equal(shown.rows, hidden.rows)
    assert (tmp_path / "a/timeseries.csv").read_bytes() == (tmp_path / "b/timeseries.csv").read_bytes()


def on_a_terminal(*args, size=(40, 120), fast=False):
    """`homeo ARGS` with stderr on a pseudo-terminal of `size` (rows, columns; (0, 0): one never
    sized, as `script` or an editor's terminal gives); returns (exit status, what it received)."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", *size, 0, 0))
    env = {k: v for k, v in os.environ.items() if k not in ("HOMEO_PROGRESS", "HOMEO_FAST")}
    env["OMP_NUM_THREADS"] = "1"
    if fast:
        env["HOMEO_FAST"] = "1"
    p = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", *args], stdout=subprocess.DEVNULL, stderr=slave, cwd=ROOT, env=env
    )
    os.close(slave)
    received = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the terminal's other end closed
            break
        if not chunk:
            break
        received += chunk
    os.close(master)
    return p.wait(), received.decode(errors="replace")


def test_on_a_terminal_the_line_is_shown_and_quiet_silences_it_in_the_workers_too(tmp_path):
    """The units appear on the line after its first redraw (half a second into the loop): 60
    simulated seconds are some seconds of wall time, several redraws, on a fast machine too."""
    out = str(tmp_path / "a")
    status, shown = on_a_terminal("run", "--duration", "60", "--set", "output.gif=false", "--out", out)
    assert status == 0 and "s simulated" in shown and "Homeokinetic" in shown, shown
    status, quiet = on_a_terminal(
        "reproduce", "fig3", "--fast", "--workers", "2", "--quiet", "--out", str(tmp_path / "b")
    )
    assert status == 0 and "simulated" not in quiet and "%|" not in quiet, quiet


@pytest.mark.parametrize(
    "args, shown_text",
    [
        (("run", "--duration", "20", "--set", "output.gif=false"), "s simulated"),
        (("run", "environments/pendulums.toml", "--duration", "20"), "s simulated"),
        (("reproduce", "fig2", "--fast"), "s simulated"),
        (("reproduce", "fig4", "--fast"), "s simulated"),
        (("reproduce", "fig8", "--fast"), "tasks:"),  # a sweep: its tasks, and what each worker runs
        (("reproduce", "fig3", "--fast"), "tasks:"),
        (("reproduce", "pretraining", "--fast"), "tasks:"),
        (("reproduce", "fig9", "--fast"), "s simulated"),
        (("demo", "--story", "--duration", "5"), "s simulated"),
    ],
    ids=[
        "run",
        "run-plant",
        "reproduce-fig2",
        "reproduce-fig4",
        "reproduce-fig8",
        "reproduce-fig3",
        "reproduce-pretraining",
        "reproduce-fig9",
        "demo-story",
    ],
)
def test_an_unsized_terminal_shows_the_line_too(tmp_path, args, shown_text):
    """A pseudo-terminal that reports 0 rows and 0 columns still gets the line (tqdm alone would
    draw nothing there: it reads the height as below one row)."""
    status, shown = on_a_terminal(*args, "--out", str(tmp_path), size=(0, 0), fast=args[0] == "demo")
    assert status == 0 and shown_text in shown, shown


def test_progress_is_off_in_a_kernel_no_server_started(monkeypatch):
    # `jupyter nbconvert --execute`, nbclient, myst-nb: the saved outputs would keep a frozen line
    monkeypatch.delenv("HOMEO_PROGRESS", raising=False)
    progress.configure(None)
    monkeypatch.setattr(progress, "_in_jupyter", lambda: True)
    for command, shown in (
        ("/work/.venv/bin/python /work/.venv/bin/jupyter-nbconvert --to notebook --execute x.ipynb", False),
        ("/usr/bin/python -m pytest tests/test_notebooks.py", False),
        ("/work/.venv/bin/python /work/.venv/bin/jupyter-lab --notebook-dir=.", True),
    ):
        monkeypatch.setattr(progress, "_parent_command", lambda c=command: c)
        assert progress.shown() is shown, command
    monkeypatch.setenv("HOMEO_PROGRESS", "1")
    assert progress.shown()
