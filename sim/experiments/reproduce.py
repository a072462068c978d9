"""`homeo reproduce NAME`: run one registered experiment (`sim.experiments.registry`), write its
folder, describe it.

Each figure folder is `<out>/<name>/<stamp>/` with, like a run folder, `config.toml` (the resolved
configuration), `meta.json` (versions, the root seed, the backend and the sha256 of every FMU the
experiment ran, `sim.run.write_experiment_meta`) and `summary.json` (the numbers), plus the
figure. `fast=True` (or HOMEO_FAST=1) runs the short version of the same code.
"""

import dataclasses
import datetime
import json
import time
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fast import fast as fast_env
from sim.experiments.registry import experiment


def _folder(out, name):
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    folder = Path(out) / name / stamp
    folder.mkdir(parents=True, exist_ok=False)
    return folder


def _without_none(d):
    """A config dict without its None values (TOML has no null): nested dicts kept."""
    return {k: _without_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def write_config_and_meta(folder, name, config, seed, units, backends, fmus=None):
    """config.toml (the resolved `config`, a dataclass or a dict) and meta.json of the result folder
    of experiment `name`; `units` are the (rule, size) it ran, `backends` maps each rule to 'fmu' or
    'numpy' (only FMUs have a sha256 to record), `fmus` maps (rule, size) to an FMU used instead of
    homeo's."""
    from sim.backends import fmu_path
    from sim.config import to_toml
    from sim.run import write_experiment_meta

    resolved = config if isinstance(config, dict) else dataclasses.asdict(config)
    (Path(folder) / "config.toml").write_text(to_toml(_without_none(resolved)), encoding="utf-8")
    used = {
        f"{rule}{size}": (fmus or {}).get((rule, size)) or fmu_path(rule, size, size)
        for rule, size in units
        if backends[rule] == "fmu"
    }
    write_experiment_meta(folder, seed, used, experiment=name, backends=backends)


def task_settings(settings):
    """`--set` strings for fig2, fig3: `backend=fmu|numpy` (the driver and the learner), `driver=`,
    `learner=`, the task's other numbers (`LowDimConfig` fields), typed like the fields, and
    `actor_critic.NAME` for one of the actor-critic's parameters."""
    from sim.experiments.low_dim import LowDimConfig

    types = {
        f.name: type(f.default)
        for f in dataclasses.fields(LowDimConfig)
        if type(f.default) in (str, int, float)
    }
    out = {}
    for item in settings or ():
        key, sep, value = (s.strip() for s in item.partition("="))
        if sep and key.startswith("actor_critic."):
            out.setdefault("actor_critic", {}).update(actor_critic_setting(item, key, value))
            continue
        if not sep or key not in (*types, "backend"):
            raise HomeoError(
                f"--set {item!r}: expected KEY=VALUE with KEY one of {', '.join(['backend', *types])}"
            )
        if key == "backend":
            out.update(driver=value, learner=value)
            continue
        try:
            out[key] = types[key](value)
        except ValueError:
            raise HomeoError(f"--set {item!r}: expected a {types[key].__name__} for {key}") from None
    return out


def with_settings(task, settings):
    """The task `task` (a `LowDimConfig`) with the `--set` strings applied (`task_settings`); an
    `actor_critic.NAME` setting changes that parameter and keeps the task's others."""
    changes = task_settings(settings)
    if "actor_critic" in changes:
        changes["actor_critic"] = {**task.actor_critic, **changes["actor_critic"]}
    return dataclasses.replace(task, **changes)


def actor_critic_setting(item, key, value):
    """`actor_critic.NAME=VALUE`: one ActorCritic parameter (`homeo.actor_critic.PARAMS`), typed
    and range-checked like the rule's own parameters, e.g. `actor_critic.propagate_mode=1`."""
    from homeo.actor_critic import PARAMS
    from homeo.params import resolve_params

    name = key.removeprefix("actor_critic.")
    params = {p.name: p for p in PARAMS}
    if name not in params:
        raise HomeoError(f"--set {item!r}: expected actor_critic.NAME with NAME one of {', '.join(params)}")
    try:
        number = int(value) if params[name].integer else float(value)
    except ValueError:
        kind = "an integer" if params[name].integer else "a number"
        raise HomeoError(f"--set {item!r}: expected {kind} for {key}") from None
    resolve_params(PARAMS, {name: number}, f"--set {item!r}")  # the range check, one line
    return {name: number}


def write_low_dim_meta(folder, name, config, task, seed):
    """config.toml and meta.json of a low-dimensional experiment whose task is `task` (its driver
    and learner backends name the units used)."""
    backends = {"homeokinetic": task.driver, "actor_critic": task.learner}
    write_config_and_meta(folder, name, config, seed, experiment(name).units, backends)


def reproduce_fig2(out="runs", fast=False, seed=0, settings=()):
    from sim.experiments.fig2 import Fig2Config, describe, fig2, write_fig2

    config = Fig2Config.fast(seed=seed) if (fast or fast_env()) else Fig2Config(seed=seed)
    config = dataclasses.replace(config, task=with_settings(config.task, settings))
    start = time.perf_counter()
    result = fig2(config)
    folder = _folder(out, "fig2")
    summary, path = write_fig2(result, folder)
    write_low_dim_meta(folder, "fig2", config, config.task, seed)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


def reproduce_fig3(out="runs", fast=False, seeds=None, workers=2, scheduler=None, settings=()):
    from sim.experiments.fig3 import Fig3Config, describe, fig3, write_fig3

    kw = {"workers": workers, "scheduler": scheduler}
    if seeds is not None:
        if seeds < 2:
            raise HomeoError(f"--seeds: expected at least 2 seeds per condition, got {seeds}")
        kw["seeds"] = seeds
    config = Fig3Config.fast(**kw) if (fast or fast_env()) else Fig3Config(**kw)
    config = dataclasses.replace(config, task=with_settings(config.task, settings))
    start = time.perf_counter()
    result = fig3(config)
    folder = _folder(out, "fig3")
    summary, path = write_fig3(result, folder)
    write_low_dim_meta(folder, "fig3", config, config.task, config.task.root_seed)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; figure {path}"


def reproduce_pretraining(out="runs", fast=False, seeds=None, workers=2, scheduler=None, settings=()):
    """The pre-training study (sim.experiments.pretraining): R once, H per candidate, one table."""
    from sim.experiments.pretraining import PretrainingConfig, describe, run, summarise_study

    if scheduler:
        raise HomeoError(f"--scheduler {scheduler}: the pre-training study runs on local workers only")
    kw = {"workers": workers}
    if seeds is not None:
        kw["seeds"] = seeds
    chosen = [item for item in settings or () if item.partition("=")[0].strip() == "candidates"]
    settings = [item for item in settings or () if item not in chosen]
    if chosen:  # --set candidates=a,b,...: the candidates to run (sim.experiments.pretraining.CANDIDATES)
        kw["candidates"] = tuple(c.strip() for c in chosen[-1].partition("=")[2].split(",") if c.strip())
    config = PretrainingConfig.fast(**kw) if (fast or fast_env()) else PretrainingConfig(**kw)
    figure = dataclasses.replace(config.figure, task=with_settings(config.figure.task, settings))
    config = dataclasses.replace(config, figure=figure).check()
    start = time.perf_counter()
    config, runs = run(config)
    folder = _folder(out, "pretraining")
    summary = summarise_study(config, runs, folder)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    write_low_dim_meta(folder, "pretraining", config, config.figure.task, config.figure.task.root_seed)
    return f"{describe(summary)}\nwall {time.perf_counter() - start:.1f} s; summary {folder / 'summary.json'}"


LOW_DIM = {"fig2": reproduce_fig2, "fig3": reproduce_fig3, "pretraining": reproduce_pretraining}


def experiment_settings(exp, fast, config=None, seed=None, seeds=None, workers=1, settings=()):
    """The `Config` changes of a run of `exp`, later ones winning: `workers`, the experiment's own
    file (`exp.settings_file`), the user's experiment file `config`, `seed`, `seeds`, then the
    `--set` strings `settings`."""
    from sim.experiments.correlation import parse_settings, read_settings

    if seeds is not None and seeds < 1:
        raise HomeoError(f"--seeds: expected at least 1, got {seeds}")
    changes = {"workers": workers}
    for path in (exp.settings_file, config):
        if path is not None:
            changes.update(read_settings(path, fast))
    changes.update({k: v for k, v in (("seed", seed), ("seeds", seeds)) if v is not None})
    return {**changes, **parse_settings(settings)}


def reproduce_correlation(
    name, out="runs", fast=False, seed=None, seeds=None, workers=1, settings=(), config=None
):
    """Run figure `name` (fig4 … fig9, direction), write `<out>/<name>/<stamp>/` with the figure,
    config.toml, meta.json and summary.json; return (folder, summary dict, figure path).
    The settings come from the experiment's file, the user's experiment file `config`, `seed`,
    `seeds` and `settings` ("key=value" strings), in that order (`experiment_settings`)."""
    from sim.experiments.correlation import make_config, unit_fmu, write_summary

    exp = experiment(name)
    fast = fast or fast_env()
    changes = experiment_settings(exp, fast, config, seed, seeds, workers, settings)
    cfg = make_config(fast, **changes)
    result = exp.run(cfg)
    folder = _folder(out, name)  # only once there is something to write: a failed run leaves no folder
    path = exp.plot(result, folder)
    write_summary(folder, name, cfg, {"fast": bool(fast), **result["summary"]})
    backends = {rule: cfg.backend for rule, _ in exp.units}
    fmus = {(rule, size): unit_fmu(cfg, rule, size) for rule, size in exp.units}
    write_config_and_meta(folder, name, cfg, cfg.seed, exp.units, backends, fmus)
    return folder, result["summary"], path


def reproduce(name, out="runs", fast=False, seeds=None, workers=2, scheduler=None, settings=(), config=None):
    """`homeo reproduce NAME`: run the registered experiment, write its folder; the text to print."""
    exp = experiment(name)
    if exp.family == "low_dim" and config is not None:
        raise HomeoError(f"--config {config}: {name} takes no experiment file (fig4 … fig9 and direction do)")
    if exp.family == "low_dim":
        kw = {"out": out, "fast": fast, "settings": settings}
        if name in ("fig3", "pretraining"):
            kw.update(seeds=seeds, workers=workers, scheduler=scheduler)
        return LOW_DIM[name](**kw)
    folder, summary, path = reproduce_correlation(
        name, out=out, fast=fast, seeds=seeds, workers=workers, settings=settings, config=config
    )
    return f"{exp.describe(summary)}\nfigure {path}; summary {folder / 'summary.json'}"
