"""Progress of long commands: one live line on stderr (tqdm) that says what is running — the
command, the task of a sweep (e.g. the seed), the units in the loop, the simulated time — and an
estimate of the remaining time.

Who does what:

- the command line decides whether the line is shown: `configure(True)` (`--progress`),
  `configure(False)` (`--quiet`) or `configure(None)`: shown when stderr is a terminal or the code
  runs in a Jupyter kernel that a Jupyter server started (JupyterLab, the notebook: there through
  `tqdm.auto`, the notebook display) — not in one that `jupyter nbconvert --execute`, nbclient,
  myst-nb or papermill started, whose saved outputs would keep a frozen line; the environment
  variable HOMEO_PROGRESS=0 or 1 sets the default (e.g. for a docs build);
- `bar(label, total, unit)` opens the line of a command, a benchmark or a sweep;
- the co-simulation master's loop (`sim.runner.drive`) opens `loop(...)` and reports once per
  simulated second: inside an open bar that updates what the line says; alone, it is its own bar
  counted in simulated seconds (so `homeo run` gets an estimate of the remaining time);
- a sweep's worker processes draw nothing: `worker_init(queue)` makes their loops send reports to
  the parent, which shows them (`show_report`).

Nothing here changes what a run computes; when nothing is shown the master does not call it.
"""

import os
import sys
import time
from contextlib import contextmanager

_show = None  # configure(): True, False or None (auto)
_open = []  # the bars open in this process, innermost last
_queue = None  # in a sweep's worker: where the reports go
_task = ""  # in a sweep's worker: the label of the task being computed
REPORT_EVERY = 0.5  # wall seconds between two reports sent by a worker
REDRAW_EVERY = 0.5  # wall seconds between two redraws for a new text alone
FALLBACK_COLUMNS = 100  # the line's width when stderr is no terminal or reports no width
FALLBACK_ROWS = 20  # the screen's height then (tqdm draws no line at all on a height it reads as < 1)


def configure(show=None):
    """Show progress (True), never (False) or when stderr is a terminal / in Jupyter (None)."""
    global _show
    _show = show


@contextmanager
def forced(show):
    """Inside: progress shown (True) or not (False) whatever was configured; None changes nothing."""
    global _show
    saved = _show
    if show is not None:
        _show = show
    try:
        yield
    finally:
        _show = saved


def shown():
    """Whether progress lines are drawn in this process."""
    if _queue is not None:
        return False
    if _show is not None:
        return _show
    env = os.environ.get("HOMEO_PROGRESS", "")
    if env in ("0", "1"):
        return env == "1"
    if _in_jupyter():
        return _started_by_a_server()
    return sys.stderr.isatty()


SERVERS = (
    "jupyter-lab",
    "jupyter-notebook",
    "jupyter-server",
    "jupyterlab",
    "jupyter_server",
    "notebook.app",
)


def _started_by_a_server():
    """Whether this kernel's parent process is a Jupyter server (someone is watching); True where
    the parent's command line cannot be read (no way to tell: shown, as in a terminal)."""
    command = _parent_command()
    return command is None or any(name in command for name in SERVERS)


def _parent_command():
    """The command line of this process's parent (from /proc), or None where it cannot be read."""
    try:
        with open(f"/proc/{os.getppid()}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return None


def _in_jupyter():
    """Whether this code runs in a Jupyter kernel (not merely a process that imported ipykernel)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def active():
    """Whether the master's loop should report at all (drawn here, or sent to a sweep's parent)."""
    return _queue is not None or shown()


def _size():
    """(columns, rows) of the terminal on stderr, (0, 0) when unknown (a pseudo-terminal never sized)."""
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
        return size.columns, size.lines
    except (AttributeError, OSError, ValueError):
        return 0, 0


class Bar:
    """One progress line (a tqdm bar), or nothing when progress is not shown."""

    def __init__(self, label, total=None, unit="it", simulated=False):
        self.label, self.tqdm, self.simulated = label, None, simulated
        self._drawn = time.monotonic()
        if not shown():
            return
        if _in_jupyter():
            from tqdm.auto import tqdm
        else:
            from tqdm import tqdm
        fmt = None
        if simulated and total is not None:
            fmt = "{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}<{remaining}]{postfix}"
        elif simulated:
            fmt = "{desc}: {n:.0f} s simulated [{elapsed}, {rate_fmt}]{postfix}"
            unit = "s"
        columns, rows = _size()
        self.tqdm = tqdm(
            total=total,
            desc=label,
            unit=unit,
            file=sys.stderr,
            mininterval=0.5,
            leave=False,
            dynamic_ncols=columns > 0,  # follow the terminal's width
            ncols=None if columns > 0 else FALLBACK_COLUMNS,
            nrows=None if rows > 0 else FALLBACK_ROWS,
            bar_format=fmt,
        )

    def advance(self, n=1):
        """Count `n` more units of work done."""
        if self.tqdm is not None:
            self.tqdm.update(n)

    def say(self, text):
        """What is running now, shown after the counts (redrawn at most twice a second, also
        between two counts: a sweep's line changes while its tasks run)."""
        if self.tqdm is not None:
            self.tqdm.set_postfix_str(text, refresh=False)
            now = time.monotonic()
            if now - self._drawn >= REDRAW_EVERY:
                self._drawn = now
                self.tqdm.refresh()

    def clear(self):
        """Erase the line from the terminal for now (the next count or text draws it again)."""
        if self.tqdm is not None:
            self.tqdm.clear()

    def close(self):
        if self.tqdm is not None:
            self.tqdm.close()
            self.tqdm = None


def _prefix():
    """The labels of the commands open around the caller ('reproduce fig8')."""
    return " · ".join(b.label for b in _open if isinstance(b, _Command))


def _with_prefix(label):
    prefix = _prefix()
    return f"{prefix} · {label}" if prefix else label


class _Command:
    """A running command: its label comes first on the lines opened inside it; its own line (in
    simulated seconds, opened by the first loop that finds no other line) closes with it."""

    tqdm = None

    def __init__(self, label):
        self.label, self.line = label, None

    def bar(self):
        if self.line is None:
            self.line = Bar(_prefix(), simulated=True)
        return self.line


@contextmanager
def bar(label, total=None, unit="it", simulated=False):
    """A progress line for `total` units of work (None: unknown, no estimate), open while inside;
    `simulated`: the work is counted in simulated seconds, which the loops inside add."""
    b = Bar(_with_prefix(label), total, unit, simulated)
    _open.append(b)
    try:
        yield b
    finally:
        _open.remove(b)
        b.close()


@contextmanager
def command(label):
    """Name the running command (e.g. 'reproduce fig8') on every line opened inside."""
    c = _Command(label)
    _open.append(c)
    try:
        yield
    finally:
        _open.remove(c)
        if c.line is not None:
            c.line.close()


class Loop:
    """The reports of one `sim.runner.drive`: `at(done, t)` once per simulated second, then `close()`.

    They go to the innermost open line (a command's own line is opened on first use); with no
    line open at all (a notebook calling a rollout), the loop draws its own line."""

    def __init__(self, label, t0, seconds):
        self.label, self.seconds = label, seconds
        self.done, self._last, self._start = 0.0, 0.0, time.monotonic()
        self.line, self.own, self.commands_line = None, False, False
        if _queue is None:
            if not _open:
                self.line, self.own = Bar(label, total=seconds, unit="s", simulated=True), True
            elif isinstance(_open[-1], _Command):
                self.line, self.commands_line = _open[-1].bar(), True
            else:
                self.line = _open[-1]

    def text(self, t):
        """What the line says about this loop: units, simulated seconds done of its length, and
        when the loop will end at its pace so far."""
        what = f"{self.label} {self.done:.0f}/{self.seconds:.0f} s (t = {t:.0f} s"
        if 0 < self.done < self.seconds and not self.own:
            left = (time.monotonic() - self._start) * (self.seconds - self.done) / self.done
            what += f", ends in {_clock(left)}"
        return what + ")"

    def at(self, done, t):
        """`done` simulated seconds of this loop are computed; the master's clock is at `t`."""
        step, self.done = done - self.done, done
        if self.line is not None:
            if self.line.simulated:
                self.line.advance(step)
            self.line.say(f"{_task}: {self.text(t)}" if _task else self.text(t))
        elif _queue is not None:
            now = time.monotonic()
            if now - self._last >= REPORT_EVERY:
                self._last = now
                _queue.put((_task, self.text(t)))

    def close(self):
        """The loop's own line closes; a command's line is cleared (until the next loop draws it
        again), so that what the command prints between its loops starts on a clean line."""
        if self.own:
            self.line.close()
        elif self.commands_line:
            self.line.clear()


def _clock(seconds):
    """12:05 (minutes:seconds), or 1:02:05 past an hour."""
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def loop(label, t0, seconds):
    """The reporter of a master loop of `seconds` simulated seconds from `t0`, or None (nothing
    shown anywhere: the loop then reports nothing)."""
    return Loop(label, t0, seconds) if active() else None


# -- sweeps: reports from worker processes ------------------------------------------------------


def worker_init(queue):
    """In a sweep's worker process: send the loops' reports to `queue` (the parent draws)."""
    global _queue
    _queue = queue


def run_task(fn, label, task):
    """fn(task) with its loops' reports labelled `label` (e.g. 'seed 3'), in a worker or here."""
    global _task
    saved, _task = _task, label
    try:
        return fn(task)
    finally:
        _task = saved


def show_report(b, queue, finished=()):
    """Show on bar `b` the latest report of every running task: those waiting in `queue` (sent by
    the workers) update `b.reports` (task label → text); the tasks in `finished` leave it."""
    reports = b.__dict__.setdefault("reports", {})
    while True:
        try:
            task, text = queue.get_nowait()
        except Exception:  # queue.Empty, or a queue closed with the pool
            break
        reports[task] = text
    for task in finished:
        reports.pop(task, None)
    if reports:
        b.say(" | ".join(f"{task}: {text}" for task, text in reports.items()))
