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
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager

from homeo.errors import HomeoError


def _init_worker():
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"


@contextmanager
def open_executor(workers=1, scheduler=None):
    """A concurrent.futures-style executor: local processes, or a Dask cluster at `scheduler`."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise HomeoError("--scheduler needs the 'distributed' package (pip install distributed)") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise HomeoError(f"--scheduler {scheduler}: could not connect to a Dask scheduler ({e})") from None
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
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=_init_worker) as pool:
            yield pool
    finally:
        if saved is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = saved


def run_sweep(fn, tasks, workers=1, scheduler=None, progress=None):
    """[fn(task) for task in tasks], computed by `open_executor(workers, scheduler)`, in task order.

    `fn` must be a top-level (importable) function. `progress(done, total)` is called as tasks finish.
    """
    with open_executor(workers, scheduler) as ex:
        return _map(ex, fn, list(tasks), progress)


def _map(ex, fn, tasks, progress=None):
    results = [None] * len(tasks)
    futures = {ex.submit(fn, task): i for i, task in enumerate(tasks)}
    for done, fut in enumerate(as_completed(futures), start=1):
        results[futures[fut]] = fut.result()
        if progress is not None:
            progress(done, len(tasks))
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
