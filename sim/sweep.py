"""Sweeps: `map_tasks(fn, tasks, sweep)` runs a list of tasks (seeds, conditions, candidates) in this
process, on local worker processes or on a Dask cluster, and returns the results in task order. Every
experiment dispatches its tasks through it; `Sweep` says where (`--workers N`, `--scheduler ADDRESS`).

- `Sweep()`: in this process, one task after the other.
- `Sweep(workers=N)`: N spawned worker processes (never more than there are tasks), one task at a
  time each, started with OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1 (one core
  each, each builds its own PyBullet client). A worker that dies (a segfault, `os._exit`) ends the
  sweep with one line naming its task.
- `Sweep(scheduler="tcp://host:port")`: the Dask cluster at that address. The address is checked
  before connecting; the scheduler must answer within `connect_timeout` seconds; every worker must
  run the same homeo, Python sources, dependencies and FMUs (sha256 of every file of fmus/dist) and
  the same thread settings as a local worker (one thread, the variables above = 1), or it is refused;
  a cluster without any worker for `worker_timeout` seconds ends the sweep.

Whatever ends a sweep early, the finished tasks' results are written to `<folder>/partial.json`
(with `error.txt`) when `Sweep.folder` is set, and the message says where. Results do not depend on
where the tasks ran: every task carries its own seed and the results are collected by task index.
"""

import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import pickle
import re
import signal
import time
import traceback
from contextlib import contextmanager, nullcontext
from multiprocessing.connection import wait
from pathlib import Path

from homeo.errors import HomeoError
from sim import progress
from sim.results import jsonable, package_version, write_atomic

CONNECT_TIMEOUT = 10.0  # seconds for a Dask scheduler to answer
WORKER_TIMEOUT = 60.0  # seconds a Dask cluster may have no worker before the sweep ends
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
SCHEMES = ("tcp", "tls", "ws", "wss")  # Dask's network transports
PARTIAL = "partial.json"  # the finished tasks' results of a sweep that ended early
POLL = 0.5  # wall seconds between two looks at the workers
# The packages whose versions a Dask worker must share with this process.
PACKAGES = ("homeo", "numpy", "scipy", "pybullet", "fmpy", "dask", "distributed")


@dataclasses.dataclass(frozen=True)
class Sweep:
    """Where a sweep's tasks run: here (`workers` and `scheduler` None), on `workers` local
    processes, or on the Dask scheduler at `scheduler`; the Dask timeouts in seconds; `folder`: where
    the finished tasks' results go if the sweep ends early (created then; None: nowhere)."""

    workers: int | None = None
    scheduler: str | None = None
    connect_timeout: float = CONNECT_TIMEOUT
    worker_timeout: float = WORKER_TIMEOUT
    folder: Path | None = None

    def check(self):
        """This sweep, or a one-line `HomeoError` naming the option at fault."""
        if self.workers is not None and self.scheduler is not None:
            raise HomeoError(
                f"--workers {self.workers} and --scheduler {self.scheduler}: give one of them "
                "(on a Dask cluster the cluster's workers run the tasks)"
            )
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, int) or w < 1):
            raise HomeoError(f"--workers: expected an integer ≥ 1, got {w!r}")
        if self.scheduler is not None:
            check_address(self.scheduler)
        for flag, value in (
            ("--connect-timeout", self.connect_timeout),
            ("--worker-timeout", self.worker_timeout),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
                raise HomeoError(f"{flag}: expected a number of seconds > 0, got {value!r}")
        return self

    def describe(self):
        """What meta.json records of how the tasks ran."""
        return {"workers": self.workers, "scheduler": self.scheduler}


def check_address(address):
    """`address` if it is a Dask scheduler's address (tcp://HOST:PORT, or tls://, ws://, wss://),
    else a one-line `HomeoError` saying what is wrong with it."""
    expected = "expected tcp://HOST:PORT (or tls://, ws://, wss://), e.g. tcp://127.0.0.1:8786"
    text = str(address)
    scheme, sep, rest = text.partition("://")
    if not sep:
        raise HomeoError(f"--scheduler {text!r}: no scheme; {expected}")
    if scheme not in SCHEMES:
        raise HomeoError(f"--scheduler {text!r}: {scheme!r} is not a Dask transport; {expected}")
    m = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):([^:]*)", rest)
    if m is None:
        raise HomeoError(f"--scheduler {text!r}: no HOST:PORT after {scheme}://; {expected}")
    port = m.group(2)
    if not (port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        raise HomeoError(f"--scheduler {text!r}: port {port!r} is not a number in 1–65535; {expected}")
    return text


# ---------------------------------------------------------------------------------------------
# The one entry point
# ---------------------------------------------------------------------------------------------


def map_tasks(fn, tasks, sweep=None, labels=None):
    """[fn(task) for task in tasks], computed where `sweep` says, in task order.

    `fn` must be a top-level (importable) function on worker processes and on Dask. `labels` name
    the tasks on the progress line and in messages (default 'task 1', 'task 2', …). A sweep that
    ends early (a task's error, a dead worker, a lost cluster, Ctrl-C) raises a one-line
    `HomeoError`; the results of the tasks that finished are written to `sweep.folder`.
    """
    sweep = (sweep or Sweep()).check()
    run = _Run(fn, list(tasks), labels, sweep)
    alone = sweep.scheduler is None and sweep.workers is None and len(run.tasks) == 1
    try:  # one task here: its loops draw the command's own line, as without a sweep
        with (
            nullcontext(_NoLine())
            if alone
            else progress.bar("tasks", total=len(run.tasks), unit="task") as line
        ):
            run.line = line
            if sweep.scheduler is not None:
                _on_dask(run)
            elif sweep.workers is not None:
                with LocalPool(min(sweep.workers, max(1, len(run.tasks)))) as pool:
                    pool.run(run)
            else:
                _here(run)
    except KeyboardInterrupt:
        run.fail("interrupted", exit_status=130)
    return run.results


class _Run:
    """One sweep's tasks, their results so far, and how it ends when it ends early."""

    def __init__(self, fn, tasks, labels, sweep):
        self.fn, self.tasks, self.sweep = fn, tasks, sweep
        self.labels = list(labels) if labels else [f"task {i + 1}" for i in range(len(tasks))]
        self.results = [None] * len(tasks)
        self.finished = set()
        self.started = False  # whether a task was sent anywhere (else an ending keeps nothing)
        self.line = None

    def done(self, index, result):
        self.results[index] = result
        self.finished.add(index)
        self.line.advance()

    def failed_task(self, index, error):
        """Task `index` raised `error`: a `HomeoError` ends the sweep with its message (naming the
        task); any other exception is a bug: re-raised with its traceback after the finished
        results are kept."""
        if isinstance(error, HomeoError):
            self.fail(f"{self.labels[index]}: {error}", getattr(error, "exit_status", 2))
        kept = self.keep(f"{self.labels[index]}: {type(error).__name__}: {error}")
        error.add_note(f"in task {self.labels[index]!r}; {kept}")
        remote = getattr(error, "remote_traceback", None)
        if remote:
            error.add_note(f"the task's traceback in its worker:\n{remote}")
        raise error

    def fail(self, message, exit_status=1):
        """End the sweep: a one-line `HomeoError` with `message` and where the finished results are."""
        error = HomeoError(f"{message}; {self.keep(message)}" if self.started else message)
        error.exit_status = exit_status
        raise error from None

    def keep(self, message):
        """Write the finished tasks' results to `sweep.folder`/partial.json (and `message` to
        error.txt); the words that say so."""
        n, total = len(self.finished), len(self.tasks)
        if not self.finished:
            return f"no task of {total} had finished"
        if self.sweep.folder is None:
            return f"{n} of {total} tasks had finished"
        folder = Path(self.sweep.folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / PARTIAL
        partial = {
            "error": message,
            "tasks": total,
            "finished": [
                {"task": i, "label": self.labels[i], "result": jsonable(self.results[i])}
                for i in sorted(self.finished)
            ],
            "unfinished": [self.labels[i] for i in range(total) if i not in self.finished],
        }
        write_atomic(path, json.dumps(partial, indent=2) + "\n")
        write_atomic(folder / "error.txt", message + "\n")
        return f"{n} of {total} tasks had finished: their results are in {path}"


# ---------------------------------------------------------------------------------------------
# In this process
# ---------------------------------------------------------------------------------------------


def _here(run):
    run.started = True
    for i, task in enumerate(run.tasks):
        try:
            result = progress.run_task(run.fn, run.labels[i] if len(run.tasks) > 1 else "", task)
        except Exception as e:
            run.failed_task(i, e)
        run.done(i, result)


# ---------------------------------------------------------------------------------------------
# Local worker processes
# ---------------------------------------------------------------------------------------------


@contextmanager
def _thread_environment():
    """Inside: the thread variables are 1 in this process's environment (inherited by the workers
    started here before they load numpy); restored after."""
    saved = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update({k: "1" for k in THREAD_VARIABLES})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _worker_main(conn, queue):
    """A worker process: run the tasks the parent sends, one at a time, and send back each result
    (or the exception it raised) until told to stop. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if queue is not None:
        progress.worker_init(queue)
    else:
        progress.configure(False)
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if job is None:
            return
        index, fn, label, task = job
        try:
            reply = (index, True, progress.run_task(fn, label, task))
        except Exception as e:
            reply = (index, False, _portable(e))
        try:
            conn.send(reply)
        except Exception as e:  # a result that does not pickle
            conn.send((index, False, _portable(e)))


def _portable(error):
    """`error` with its traceback as text (`remote_traceback`), as something that pickles."""
    text = "".join(traceback.format_exception(error))
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:
        error = RuntimeError(f"{type(error).__name__}: {error}")
    error.remote_traceback = text
    return error


def _death(exitcode):
    """How a worker process ended, in words: 'signal SIGSEGV' or 'exit status 3'."""
    if exitcode is None:
        return "no exit status"
    if exitcode < 0:
        try:
            return f"signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"signal {-exitcode}"
    return f"exit status {exitcode}"


class LocalPool:
    """`workers` spawned worker processes (one task at a time each, one thread each), used as a
    context manager; `run` dispatches a sweep's tasks on them, `map` a plain list."""

    def __init__(self, workers):
        workers = int(workers)
        if workers < 1:
            raise HomeoError(f"--workers: expected an integer ≥ 1, got {workers}")
        context = multiprocessing.get_context("spawn")
        self.queue = context.Queue() if progress.shown() else None  # the workers' progress reports
        self.workers = []  # (process, connection)
        with _thread_environment():
            for _ in range(workers):
                here, there = context.Pipe()
                process = context.Process(target=_worker_main, args=(there, self.queue), name="homeo-worker")
                process.start()
                there.close()
                self.workers.append((process, here))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close(graceful=exc[0] is None)

    def close(self, graceful=True):
        """Stop the workers: told to (graceful) or terminated."""
        for process, conn in self.workers:
            if graceful and process.is_alive():
                try:
                    conn.send(None)
                except OSError:
                    pass
        for process, conn in self.workers:
            process.join(5.0 if graceful else 0.0)
            if process.is_alive():
                process.terminate()
                process.join(5.0)
            conn.close()
        self.workers = []

    def map(self, fn, tasks, labels=None):
        """[fn(task) for task in tasks] on the workers, in task order (no progress line)."""
        run = _Run(fn, list(tasks), labels, Sweep())
        run.line = _NoLine()
        self.run(run)
        return run.results

    def run(self, run):
        """The tasks of `run` on the workers; a worker that dies ends it (`_Run.fail`)."""
        pending = iter(range(len(run.tasks)))
        busy = {}  # worker number → task index

        def give(w):
            i = next(pending, None)
            if i is not None:
                self.workers[w][1].send((i, run.fn, run.labels[i], run.tasks[i]))
                busy[w] = i

        run.started = True
        for w in range(len(self.workers)):
            give(w)
        while busy:
            conns = {self.workers[w][1]: w for w in busy}
            sentinels = {self.workers[w][0].sentinel: w for w in busy}
            ready = wait([*conns, *sentinels], timeout=POLL)
            finished = []
            for w in sorted({conns.get(r, sentinels.get(r)) for r in ready}):
                process, conn = self.workers[w]
                i = busy.pop(w)
                try:
                    index, ok, value = conn.recv() if conn.poll() else (None, None, None)
                except (EOFError, OSError):
                    index = None
                if index is None:  # the process ended without an answer
                    process.join(1.0)
                    run.fail(
                        f"the worker process running task {run.labels[i]!r} died ({_death(process.exitcode)})"
                    )
                if not ok:
                    run.failed_task(i, value)
                finished.append(run.labels[i])
                run.done(i, value)
                give(w)
            if self.queue is not None:
                progress.show_report(run.line, self.queue, finished)


class _NoLine:
    """A progress line that draws nothing (`LocalPool.map`)."""

    def advance(self, n=1):
        pass

    def say(self, text):
        pass


def warm_up(module):
    """Import `module` in a worker (a sweep's first task pays no import cost after this)."""
    import importlib

    importlib.import_module(module)
    return os.getpid()


# ---------------------------------------------------------------------------------------------
# A Dask cluster
# ---------------------------------------------------------------------------------------------


def identity():
    """What a process running homeo's tasks must share with the client: the versions of `PACKAGES`
    and Python, the sha256 of homeo's Python sources and of every file of fmus/dist, the thread
    variables. Computed in each Dask worker (`client.run`) and here."""
    import platform

    import homeo
    import sim
    from homeo.fmu.build import DIST

    sources = hashlib.sha256()
    for package in (homeo, sim):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*.py")):
            sources.update(f"{package.__name__}/{path.relative_to(root).as_posix()}\0".encode())
            sources.update(hashlib.sha256(path.read_bytes()).digest())
    fmus = {
        path.relative_to(DIST).as_posix(): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(DIST.rglob("*"))
        if path.is_file()
    }
    return {
        "versions": {"python": platform.python_version(), **{p: package_version(p) for p in PACKAGES}},
        "sources": sources.hexdigest(),
        "fmus": fmus,
        "threads": {k: os.environ.get(k) for k in THREAD_VARIABLES},
    }


def mismatch(worker, theirs, ours):
    """Why the worker at `worker` (its `identity()` `theirs`) may not run this client's tasks, or None."""
    for name, mine in ours["versions"].items():
        if theirs["versions"].get(name) != mine:
            return f"worker {worker} runs {name} {theirs['versions'].get(name)}, this client {mine}"
    if theirs["sources"] != ours["sources"]:
        return (
            f"worker {worker} runs other homeo sources (sha256 of homeo/ and sim/ {theirs['sources'][:12]}…, "
            f"here {ours['sources'][:12]}…)"
        )
    for name in sorted(set(ours["fmus"]) | set(theirs["fmus"])):
        a, b = theirs["fmus"].get(name), ours["fmus"].get(name)
        if a != b:
            if a is None:
                return f"worker {worker} has no fmus/dist/{name}"
            if b is None:
                return f"worker {worker} has fmus/dist/{name}, which this client has not"
            return f"worker {worker} has another fmus/dist/{name} (sha256 {a[:12]}…, here {b[:12]}…)"
    for name, value in theirs["threads"].items():
        if value != "1":
            return (
                f"worker {worker} runs with {name}={value if value is not None else '(unset)'}, local "
                "workers with 1 (start workers with a nanny, the default of `dask worker`, or with "
                f"{'=1 '.join(THREAD_VARIABLES)}=1)"
            )
    return None


@contextmanager
def _quiet_dask():
    """Inside: distributed's log lines and warnings (e.g. its own version check, a reconnection)
    stay off stderr; what matters reaches the user as one line from here."""
    import logging
    import warnings

    logger = logging.getLogger("distributed")
    saved = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        logger.setLevel(saved)


def connect(sweep):
    """A Dask client connected to `sweep.scheduler`, or a one-line `HomeoError` after
    `sweep.connect_timeout` seconds."""
    try:
        from distributed import Client
    except ImportError:
        raise HomeoError("--scheduler needs the 'distributed' package (pip install distributed)") from None
    try:
        return Client(sweep.scheduler, timeout=f"{sweep.connect_timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise HomeoError(
            f"--scheduler {sweep.scheduler}: no Dask scheduler answered within {sweep.connect_timeout:g} s "
            f"(--connect-timeout)" + ("" if "timed out" in reason.lower() else f": {reason}")
        ) from None


class _Workers:
    """The workers of a cluster as the sweep sees them: each one is checked (`mismatch`) when it
    first appears; `since` is when the cluster last had none."""

    def __init__(self, client, sweep):
        self.client, self.sweep = client, sweep
        self.ours = identity()
        self.checked = set()
        self.since = time.monotonic()

    def look(self, fail):
        """Check new workers and the time without any; `fail(message, exit_status)` ends the sweep."""
        address = self.sweep.scheduler
        try:
            nthreads = self.client.nthreads()
        except (OSError, TimeoutError):
            nthreads = {}
        if nthreads:
            self.since = None
        elif self.since is None:
            self.since = time.monotonic()
        new = [w for w in nthreads if w not in self.checked]
        for w in new:
            if nthreads[w] != 1:
                fail(
                    f"--scheduler {address}: worker {w} runs {nthreads[w]} threads, a local worker one "
                    f"task at a time; refused (start workers with `dask worker {address} --nthreads 1`)",
                    2,
                )
        if new:
            found = self.client.run(identity, workers=new, on_error="return")
            for w, theirs in found.items():
                if isinstance(theirs, BaseException):
                    continue  # gone while asked: it runs nothing
                why = mismatch(w, theirs, self.ours)
                if why:
                    fail(f"--scheduler {address}: {why}; refused (a sweep's tasks run the same code)", 2)
                self.checked.add(w)
        if self.since is not None and time.monotonic() - self.since > self.sweep.worker_timeout:
            what = "had no worker" if self.checked else "got no worker"
            fail(
                f"--scheduler {address}: the cluster {what} for {self.sweep.worker_timeout:g} s "
                f"(--worker-timeout); the sweep stopped",
                1,
            )
        return bool(self.checked) and self.since is None


def _on_dask(run):
    """The tasks of `run` on the Dask cluster at `run.sweep.scheduler`. The results are gathered in
    the background (`as_completed`), so a result whose worker died before it was fetched does not
    block the look at the workers."""
    from distributed import KilledWorker, as_completed

    address = run.sweep.scheduler
    with _quiet_dask():
        client = connect(run.sweep)
        try:
            workers = _Workers(client, run.sweep)
            while not workers.look(run.fail):  # before the first task: a checked worker
                time.sleep(POLL)
            run.started = True
            futures = {
                client.submit(run.fn, task, pure=False, key=f"homeo-{i}-{os.urandom(6).hex()}"): i
                for i, task in enumerate(run.tasks)
            }
            ready = as_completed(list(futures), loop=client.loop, with_results=True, raise_errors=False)
            left, looked = len(futures), time.monotonic()
            while left:
                for fut, value in ready.next_batch(block=False):
                    left -= 1
                    i = futures[fut]
                    if fut.status == "error":  # value: (type, exception, traceback)
                        if isinstance(value[1], KilledWorker):
                            run.fail(
                                f"--scheduler {address}: task {run.labels[i]!r} ended every worker that ran it"
                            )
                        run.failed_task(i, value[1])
                    if fut.status != "finished":
                        run.fail(f"--scheduler {address}: task {run.labels[i]!r} was {fut.status}")
                    run.done(i, value)
                if left and time.monotonic() - looked >= POLL:
                    workers.look(run.fail)
                    looked = time.monotonic()
                elif left:
                    time.sleep(0.05)
        finally:
            client.close(timeout=max(1.0, run.sweep.connect_timeout))
