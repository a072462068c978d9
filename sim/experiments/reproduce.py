"""`homeo reproduce NAME`: run one registered experiment (`sim.experiments.registry`), write its
folder, describe it.

Every experiment's settings are an experiment file (`sim/experiments/<name>.toml`, read by
`sim.experiment_file`: the environment schema's shared keys, `[units.<unit>]`, `[experiment]`,
`[full]`), then `--config FILE`, `--seeds` and `--set KEY=VALUE` (canonical dotted keys or the
family's shorthands). Each figure folder is `<out>/<name>/<UTC stamp>_s<seed>/` (sim.results) with, like a run folder,
`config.toml` (the resolved experiment file, which `--config` reads back), `meta.json` (versions, the root seed, the backend and the sha256 of every FMU the
experiment ran, `sim.results.write_meta`) and `summary.json` (the numbers), plus the
figure. `fast=True` (or HOMEO_FAST=1) runs the short version of the same code.

Every experiment's tasks go through `sim.sweep.map_tasks` with the `Sweep` of `--workers`,
`--scheduler` and the Dask timeouts (`sweep_settings`): an experiment that sweeps several tasks
spreads them, one that runs a single task runs it here, on a worker process or on the cluster.
"""

import dataclasses
import datetime
import time
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fast import fast as fast_env
from sim.experiments.registry import experiment
from sim.results import STAMP, fmu_record, new_folder, write_config, write_meta, write_summary

DEFAULT_WORKERS = 2  # local processes of an experiment that sweeps, when neither option is given


def _folder(out, name, seed):
    """The experiment's result folder `<out>/<name>/<UTC stamp>_s<seed>/` (sim.results)."""
    return new_folder(out, name, seed)


def sweep_settings(name, workers=None, scheduler=None, connect_timeout=None, worker_timeout=None):
    """The `sim.sweep.Sweep` of a run of experiment `name`: `--workers`, `--scheduler` and the Dask
    timeouts as given. With neither option an experiment that sweeps several tasks runs them on
    DEFAULT_WORKERS local processes, one that runs a single task runs it in this process."""
    from sim.sweep import Sweep

    if scheduler is None:
        for flag, value in (("--connect-timeout", connect_timeout), ("--worker-timeout", worker_timeout)):
            if value is not None:
                raise HomeoError(f"{flag} {value:g}: a timeout of a Dask cluster, only with --scheduler")
    if workers is None and scheduler is None and experiment(name).sweeps:
        workers = DEFAULT_WORKERS
    given = (("connect_timeout", connect_timeout), ("worker_timeout", worker_timeout))
    return Sweep(workers, scheduler, **{k: v for k, v in given if v is not None}).check()


def _keeping(sweep, out, name, seed):
    """`sweep` (None: this process) that keeps the finished tasks of a sweep ending early in the
    folder the run would have written, `<out>/<name>/<UTC stamp of its start>_s<seed>/`."""
    from sim.sweep import Sweep

    stamp = datetime.datetime.now(datetime.timezone.utc).strftime(STAMP)
    return dataclasses.replace(sweep or Sweep(), folder=Path(out) / name / f"{stamp}_s{seed}")


def _without_none(d):
    """A config dict without its None values (TOML has no null): nested dicts kept."""
    return {k: _without_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def write_config_and_meta(folder, name, config, seed, units, backends, fmus=None, sweep=None):
    """config.toml (the resolved `config`, a dataclass or a dict) and meta.json of the result folder
    of experiment `name`; `units` are the (rule, size) it ran, `backends` maps each to 'fmu' or
    'numpy' (only FMUs have a sha256 to record), `fmus` maps (rule, size) to an FMU used instead of
    homeo's, `sweep` (a `sim.sweep.Sweep`) where its tasks ran."""
    from sim.backends import fmu_path
    from sim.config import to_toml

    resolved = config if isinstance(config, dict) else dataclasses.asdict(config)
    write_config(folder, to_toml(_without_none(resolved)))
    used = {
        f"{rule}{size}": (fmus or {}).get((rule, size)) or fmu_path(rule, size, size)
        for rule, size in units
        if backends[(rule, size)] == "fmu"
    }
    where = {"sweep": sweep.describe()} if sweep is not None else {}
    write_meta(
        folder,
        seed,
        {n: fmu_record(p) for n, p in used.items()},
        experiment=name,
        backends={f"{rule}{size}": b for (rule, size), b in backends.items()},
        **where,
    )


# ---------------------------------------------------------------------------------------------
# Settings: the experiment's file, the user's file, --seed/--seeds, --set (sim.experiment_file)
# ---------------------------------------------------------------------------------------------


def canonical_settings(exp, keys, fast, config=None, seeds=None, settings=(), seed=None):
    """The canonical settings of a run of `exp` (`sim.config.read_settings`), later ones winning:
    the experiment's own file (`exp.settings_file`), the user's experiment file `config`, `seed`,
    `seeds`, then the `--set` strings `settings` (canonical keys or the family's shorthands)."""
    from sim.config import read_settings

    options = (("--seed", "seed", seed), ("--seeds", "experiment.seeds", seeds))
    return read_settings((exp.settings_file, config), keys, fast, options, settings)


# The low-dimensional experiments: [experiment] holds the task's keys (LowDimConfig's) and the
# figure's own; `seed` is Fig. 2's run seed and the root seed of Fig. 3 and of the study.
LOW_DIM_FIGURE_KEYS = {
    "fig2": ("grid", "trail"),
    "fig3": ("seeds", "final", "smooth", "threshold_frac", "threshold_speed"),
    "pretraining": ("seeds", "candidates", "span"),
}


def low_dim_keys(name):
    """The experiment-file keys of low-dimensional experiment `name` (`sim.experiment_file.Keys`)."""
    from sim.experiment_file import LOW_DIM_KEYS, Keys
    from sim.experiments.low_dim import PARAMETERS, task_keys

    experiment = {k: LOW_DIM_KEYS[k] for k in (*task_keys(), *LOW_DIM_FIGURE_KEYS[name])}
    aliases = {"backend": ("units.homeokinetic.backend", "units.actor_critic.backend")}
    if name != "fig2":
        experiment.pop("root_seed")
        aliases["root_seed"] = "seed"
    return Keys(experiment, ("homeokinetic", "actor_critic"), PARAMETERS, aliases)


def low_dim_config(name, fast, settings):
    """The figure config of low-dimensional experiment `name` (Fig2Config, Fig3Config or
    PretrainingConfig: the fast or the full one) with the canonical `settings` applied."""
    from sim.config import check_memory
    from sim.experiment_file import LOW_DIM_KEYS, section
    from sim.experiments.low_dim import with_task_settings

    if name == "fig2":
        from sim.experiments.fig2 import Fig2Config as Figure
    elif name == "fig3":
        from sim.experiments.fig3 import Fig3Config as Figure
    else:
        from sim.experiments.pretraining import PretrainingConfig as Figure
    config = Figure.fast() if fast else Figure()
    own = {k: v for k, v in section(settings, "experiment.").items() if k in LOW_DIM_FIGURE_KEYS[name]}
    if "seed" in settings:
        own["seed" if name == "fig2" else "root_seed"] = settings["seed"]
    root = own.pop("root_seed", None)
    task = with_task_settings(config.figure.task if name == "pretraining" else config.task, settings)
    if root is not None:
        task = dataclasses.replace(task, root_seed=root)
    check_memory(
        name, {**dataclasses.asdict(task), **own}, LOW_DIM_KEYS, task.control_interval, "experiment."
    )
    if name == "pretraining":
        return dataclasses.replace(config, figure=dataclasses.replace(config.figure, task=task), **own)
    return dataclasses.replace(config, task=task, **own)


def low_dim_file(name, config):
    """The resolved experiment file (tables for config.toml) of low-dimensional `config`: what
    `--config` reads back to run the same experiment."""
    from sim.experiments.low_dim import task_tables

    task = config.figure.task if name == "pretraining" else config.task
    shared, units, experiment = task_tables(task)
    root = experiment.pop("root_seed")
    seed = config.seed if name == "fig2" else root
    if name == "fig2":
        experiment["root_seed"] = root
    for key in LOW_DIM_FIGURE_KEYS[name]:
        experiment[key] = getattr(config, key)
    return {"seed": seed, **shared, "units": units, "experiment": experiment}


def write_low_dim_meta(folder, name, config, task, seed, sweep=None):
    """config.toml (the resolved experiment file) and meta.json of a low-dimensional experiment
    whose task is `task` (its units' backends name the FMUs used), run on `sweep`."""
    backends = {(rule, size): task.backends[rule] for rule, size in experiment(name).units}
    fmus = {("homeokinetic", 2): task.homeokinetic_fmu, ("actor_critic", 2): task.actor_critic_fmu}
    write_config_and_meta(
        folder, name, low_dim_file(name, config), seed, experiment(name).units, backends, fmus, sweep
    )


def reproduce_fig2(out="runs", fast=False, settings=None, sweep=None):
    """Fig. 2: one task (the pre-training run), dispatched where `sweep` says."""
    from sim.experiments.fig2 import describe, fig2, write_fig2
    from sim.sweep import map_tasks

    config = low_dim_config("fig2", fast, settings)
    start = time.perf_counter()
    sweep = _keeping(sweep, out, "fig2", config.seed)
    result = map_tasks(fig2, [config], sweep, labels=["fig2"])[0]
    folder = _folder(out, "fig2", config.seed)
    summary, path = write_fig2(result, folder)
    write_low_dim_meta(folder, "fig2", config, config.task, config.seed, sweep)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


def reproduce_fig3(out="runs", fast=False, settings=None, sweep=None):
    from sim.experiments.fig3 import describe, fig3, write_fig3

    config = low_dim_config("fig3", fast, settings)
    if config.seeds < 2:
        raise HomeoError(f"--seeds: expected at least 2 seeds per condition, got {config.seeds}")
    start = time.perf_counter()
    sweep = _keeping(sweep, out, "fig3", config.task.root_seed)
    result = fig3(config, sweep)
    folder = _folder(out, "fig3", config.task.root_seed)
    summary, path = write_fig3(result, folder)
    write_low_dim_meta(folder, "fig3", config, config.task, config.task.root_seed, sweep)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


def reproduce_pretraining(out="runs", fast=False, settings=None, sweep=None):
    """The pre-training study (sim.experiments.pretraining): R once, H per candidate, one table."""
    from sim.experiments.pretraining import describe, run, summarise_study

    config = low_dim_config("pretraining", fast, settings).check()
    start = time.perf_counter()
    sweep = _keeping(sweep, out, "pretraining", config.figure.task.root_seed)
    config, runs = run(config, sweep)
    folder = _folder(out, "pretraining", config.figure.task.root_seed)
    summary = summarise_study(config, runs, folder)
    write_summary(folder, summary)
    write_low_dim_meta(folder, "pretraining", config, config.figure.task, config.figure.task.root_seed, sweep)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; summary {folder / 'summary.json'}"


LOW_DIM = {"fig2": reproduce_fig2, "fig3": reproduce_fig3, "pretraining": reproduce_pretraining}


def experiment_settings(exp, fast, config=None, seed=None, seeds=None, settings=()):
    """The `Config` changes (`sim.experiments.correlation.make_config`) of a run of correlation
    experiment `exp`: the canonical settings of `canonical_settings`."""
    from sim.experiments.correlation import FMU_KEYS, KEYS, config_changes

    if seeds is not None and seeds < 1:
        raise HomeoError(f"--seeds: expected at least 1, got {seeds}")
    units = tuple(FMU_KEYS[u].removeprefix("fmu_") for u in exp.units)
    found = canonical_settings(
        exp, KEYS.only(exp.name, exp.reads, units), fast, config, seeds, settings, seed
    )
    return config_changes(found)


def reproduce_correlation(
    name, out="runs", fast=False, seed=None, seeds=None, settings=(), config=None, sweep=None
):
    """Run figure `name` (fig4 … fig9, direction, exploration) where `sweep` (a `sim.sweep.Sweep`;
    None: here) says, write `<out>/<name>/<UTC stamp>_s<seed>/` with the figure, config.toml (the resolved
    experiment file), meta.json and summary.json; return (folder, summary dict, figure path). The
    settings come from the experiment's file, the user's experiment file `config`, `seed`, `seeds`
    and `settings` ("key=value" strings), in that order (`experiment_settings`)."""
    from sim.config import check_memory
    from sim.experiment_file import CORRELATION_KEYS
    from sim.experiments.correlation import (
        experiment_file,
        make_config,
        unit_backend,
        unit_fmu,
        write_summary,
    )
    from sim.sweep import map_tasks

    exp = experiment(name)
    fast = fast or fast_env()
    changes = experiment_settings(exp, fast, config, seed, seeds, settings)
    cfg = make_config(fast, **changes)
    check_memory(name, dataclasses.asdict(cfg), CORRELATION_KEYS, cfg.control_interval, "experiment.")
    sweep = _keeping(sweep, out, name, cfg.seed)
    result = exp.run(cfg, sweep) if exp.sweeps else map_tasks(exp.run, [cfg], sweep, labels=[name])[0]
    folder = _folder(out, name, cfg.seed)  # only now: a failed run leaves no folder (but partial.json)
    path = exp.plot(result, folder)
    write_summary(folder, name, cfg, {"fast": bool(fast), **result["summary"]})
    backends = {(rule, size): unit_backend(cfg, rule, size) for rule, size in exp.units}
    fmus = {(rule, size): unit_fmu(cfg, rule, size) for rule, size in exp.units}
    resolved = experiment_file(cfg, exp.units)
    if exp.reads is not None:  # config.toml holds what the experiment read: --config reads it back
        resolved["experiment"] = {k: v for k, v in resolved["experiment"].items() if k in exp.reads}
    write_config_and_meta(folder, name, resolved, cfg.seed, exp.units, backends, fmus, sweep)
    return folder, result["summary"], path


def reproduce(
    name,
    out="runs",
    fast=False,
    seeds=None,
    workers=None,
    scheduler=None,
    settings=(),
    config=None,
    connect_timeout=None,
    worker_timeout=None,
):
    """`homeo reproduce NAME`: run the registered experiment, write its folder; the text to print.
    Every experiment reads its own file, then `config` (an experiment file), `seeds`, then the
    `--set` strings `settings` (`canonical_settings`); its tasks run where `workers`, `scheduler`
    and the Dask timeouts say (`sweep_settings`)."""
    exp = experiment(name)
    sweep = sweep_settings(name, workers, scheduler, connect_timeout, worker_timeout)
    if exp.family == "low_dim":
        fast = fast or fast_env()
        if seeds is not None and name == "fig2":
            raise HomeoError(
                f"--seeds {seeds}: `homeo reproduce fig2` runs one seed (`--set seed=N` chooses it); "
                "fig3 and pretraining take --seeds"
            )
        if seeds is not None and seeds < 2:
            raise HomeoError(f"--seeds: expected at least 2 seeds per condition, got {seeds}")
        found = canonical_settings(exp, low_dim_keys(name), fast, config, seeds, settings)
        return LOW_DIM[name](out=out, fast=fast, settings=found, sweep=sweep)
    folder, summary, path = reproduce_correlation(
        name, out=out, fast=fast, seeds=seeds, settings=settings, config=config, sweep=sweep
    )
    return f"{exp.describe(summary)}\nfigure {path}; summary {folder / 'summary.json'}"
