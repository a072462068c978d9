"""Sweeps of seeds and conditions on local worker processes or a Dask cluster.

`open_executor(workers, scheduler)` gives a `concurrent.futures.Executor`: a process pool of
`workers` local processes (the 'spawn' start method, OMP_NUM_THREADS=1 in every worker, so each
worker builds its own PyBullet client and uses one core), or, with `scheduler` = 'tcp://host:port',
the executor of a Dask distributed client connected to that scheduler. `run_sweep(fn, tasks, ...)`
maps a top-level function over the tasks and returns the results in task order.

Results do not depend on the number of workers: every task carries its own seed (the experiments
spawn their random streams from the task's seed, never from a worker's state), and the results are
collected by task index, not by completion order.
"""

import importlib
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager

from homeo.errors import HomeoError
from sim import progress


def _init_worker(queue=None):
    """One thread per worker; with `queue`, the worker's loops report their progress into it,
    without, they report nothing (a worker never draws on the terminal it shares)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    if queue is not None:
        progress.worker_init(queue)
    else:
        progress.configure(False)


@contextmanager
def open_executor(workers=1, scheduler=None):
    """A concurrent.futures-style executor: local processes, or a Dask cluster at `scheduler`."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise HomeoError(
                "--scheduler needs the 'distributed' package (pip install distributed)"
            ) from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise HomeoError(
                f"--scheduler {scheduler}: could not connect to a Dask scheduler ({e})"
            ) from None
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()
        return
    workers = int(workers)
    if workers < 1:
        raise HomeoError(f"--workers: expected an integer ≥ 1, got {workers}")
    saved = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the spawned workers before numpy loads
    context = multiprocessing.get_context("spawn")
    queue = context.Queue() if progress.shown() else None  # the workers' progress reports
    try:
        with ProcessPoolExecutor(
            max_workers=workers, mp_context=context, initializer=_init_worker, initargs=(queue,)
        ) as pool:
            pool.progress_queue = queue
            yield pool
    finally:
        if saved is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = saved


def run_sweep(fn, tasks, workers=1, scheduler=None, progress=None, labels=None):
    """[fn(task) for task in tasks], computed by `open_executor(workers, scheduler)`, in task order.

    `fn` must be a top-level (importable) function. `progress(done, total)` is called as tasks finish.
    `labels` name the tasks on the progress line (default 'task 1', 'task 2', …).
    """
    with open_executor(workers, scheduler) as ex:
        return _map(ex, fn, list(tasks), progress, labels)


def map_tasks(fn, tasks, workers=1, labels=None):
    """`run_sweep(fn, tasks, workers, labels=labels)`, or, with one worker, in this process."""
    tasks = list(tasks)
    if workers != 1:
        return run_sweep(fn, tasks, workers=workers, labels=labels)
    labels = labels or [f"task {i + 1}" for i in range(len(tasks))]
    results = []
    with progress.bar("tasks", total=len(tasks), unit="task") as line:
        for label, task in zip(labels, tasks):
            results.append(progress.run_task(fn, label, task))
            line.advance()
    return results


def _map(ex, fn, tasks, callback=None, labels=None):
    """fn over tasks on executor `ex`, results in task order; one progress line counts the tasks
    done and shows what the workers report (their loops' simulated time)."""
    results = [None] * len(tasks)
    labels = labels or [f"task {i + 1}" for i in range(len(tasks))]
    queue = getattr(ex, "progress_queue", None)
    with progress.bar("tasks", total=len(tasks), unit="task") as line:
        if queue is None:
            futures = {ex.submit(fn, task): i for i, task in enumerate(tasks)}
        else:
            futures = {ex.submit(progress.run_task, fn, labels[i], t): i for i, t in enumerate(tasks)}
        pending, done = set(futures), 0
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            if queue is not None:
                progress.show_report(line, queue, [labels[futures[f]] for f in finished])
            for fut in finished:
                results[futures[fut]] = fut.result()
                done += 1
                line.advance()
                if callback is not None:
                    callback(done, len(tasks))
    return results


def warm_up(module):
    """Import `module` in a worker (a sweep's first task pays no import cost after this)."""
    importlib.import_module(module)
    return os.getpid()


def throughput(fn, tasks, workers, scheduler=None):
    """(tasks per second, wall seconds) of mapping `fn` over `tasks` with `workers` processes.

    The pool is started and every worker has imported `fn`'s module before the clock starts, so the
    figure is the steady-state rate a long sweep sees."""
    tasks = list(tasks)
    with open_executor(workers, scheduler) as ex:
        _map(ex, warm_up, [fn.__module__] * (2 * int(workers)))
        start = time.perf_counter()
        _map(ex, fn, tasks)
        wall = time.perf_counter() - start
    return len(tasks) / wall, wall
