"""The settings keys: `[task] reward` reaches the master, the one table of keys in docs/environment.md
says what the schemas say, each experiment's declared keys are the ones its source reads, every
`[experiment]` key has a range, and the command line's last resort for a bug."""

import ast
import os
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError

ROOT = Path(__file__).resolve().parents[1]


def homeo_run(tmp_path, *extra):
    """`homeo run environment.toml` for 2 s without figures; the rows of its timeseries.csv."""
    out = tmp_path / "runs"
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "TMPDIR": str(tmp_path)}
    args = ["--duration", "2", "--set", "output.gif=false", "--set", "output.plots=false", "--out", str(out)]
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "run", str(ROOT / "environment.toml"), *args, *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    (csv,) = out.glob("*/*/timeseries.csv")
    return np.loadtxt(csv, delimiter=",", skiprows=1), (csv.parent / "config.toml").read_text()


def recomputed(rows, kind):
    """r of rows 1… recomputed from the recorded trunk poses with `sim.master.forward_reward`."""
    from sim.master import COLUMNS
    from sim.world import forward_reward

    pose = rows[:, [COLUMNS.index(c) for c in ("px", "py", "pz", "roll", "pitch", "yaw")]]
    return np.array([forward_reward(pose[k - 1], pose[k], 0.02, kind) for k in range(1, len(rows))])


def test_task_reward_heading_pays_along_the_heading(tmp_path):
    from sim.master import COLUMNS

    heading, config = homeo_run(tmp_path / "heading", "--set", "task.reward=heading")
    default, default_config = homeo_run(tmp_path / "default")
    r = COLUMNS.index("r")
    assert np.allclose(heading[1:, r], recomputed(heading, "heading"), rtol=0, atol=1e-12)
    assert np.allclose(default[1:, r], recomputed(default, "forward_x"), rtol=0, atol=1e-12)
    # the robot turns a little in 2 s: the two rewards differ, and only the reward does
    assert np.max(np.abs(heading[1:, r] - recomputed(heading, "forward_x"))) > 1e-4
    assert np.array_equal(np.delete(heading, r, axis=1), np.delete(default, r, axis=1))
    assert '[task]\nreward = "heading"' in config and '[task]\nreward = "forward_x"' in default_config


def test_a_plant_world_takes_no_task_table(tmp_path):
    from sim.config import load_config

    (tmp_path / "plant.fmu").write_bytes(b"only its existence is checked here")
    (tmp_path / "unit.fmu").write_bytes(b"only its existence is checked here")
    env = tmp_path / "environment.toml"
    env.write_text('[world]\nfmu = "plant.fmu"\n[units.controller]\nfmu = "unit.fmu"\n')
    assert "task" not in load_config(env)  # config.toml of a plant run has none: its resume reads it back
    with pytest.raises(HomeoError, match="task.reward: a .world. plant pays its own output r"):
        load_config(env, overrides=["task.reward=heading"])


# ---------------------------------------------------------------------------------------------
# The one table of keys
# ---------------------------------------------------------------------------------------------


def documented_keys():
    """The first column of the generated table in docs/environment.md."""
    from sim.keys_table import committed

    return [line.split("|")[1].strip().strip("`") for line in committed().splitlines()[2:]]


def accepted_keys():
    """Every key `homeo run` and `homeo reproduce` accept, from the schemas themselves."""
    from sim.config import SCHEMA, UNIT_KEYS, WORLD_KEYS
    from sim.experiments.correlation import FMU_KEYS, KEYS
    from sim.experiments.registry import EXPERIMENTS
    from sim.experiments.reproduce import low_dim_keys

    keys = set(SCHEMA) | {f"units.<name>.{k}" for k in UNIT_KEYS} | {f"world.{k}" for k in WORLD_KEYS}
    keys |= {"units.<name>.parameters.<p>", "world.parameters.<p>", "full.<key>"}
    for name, exp in EXPERIMENTS.items():
        if exp.family == "low_dim":
            k = low_dim_keys(name)
            keys |= {f"units.{u}.{k}" for u in k.units for k in ("fmu", "backend")}
            keys |= {f"units.{u}.parameters.<p>" for u in k.parameters}
            keys |= {f"experiment.{e}" for e in k.experiment}
        else:
            units = {FMU_KEYS[u].removeprefix("fmu_") for u in exp.units}
            keys |= {f"units.{u}.{k}" for u in units for k in ("fmu", "backend")}
            keys |= {f"units.{u}.parameters.<p>" for u in units if u in KEYS.parameters}
            keys |= {f"experiment.{e}" for e in exp.reads}
            assert set(exp.reads) <= set(KEYS.experiment), name
    return keys


def test_the_keys_table_is_what_the_schemas_say():
    from sim.keys_table import committed, table

    assert committed() == table(), "docs/environment.md: run `python -m sim.keys_table`"
    assert set(documented_keys()) == accepted_keys()


def test_every_schema_key_is_in_the_table_and_set_in_the_shipped_file():
    import tomllib

    from sim.config import SCHEMA, flatten

    assert set(SCHEMA) <= set(documented_keys())
    shipped = flatten(tomllib.loads((ROOT / "environment.toml").read_text()))
    assert {k for k in shipped if not k.startswith("units.")} <= set(SCHEMA)


# ---------------------------------------------------------------------------------------------
# Which keys each experiment reads, and their ranges
# ---------------------------------------------------------------------------------------------


def source_reads(module):
    """The `Config` fields read as `cfg.<field>` in the functions the figure module's `run` reaches
    (its own and sim.experiments.correlation's, followed by name), less the fields the module
    itself sets with `replace(cfg, field=…)` before passing the copy on, and the shared keys."""
    from sim.experiments.correlation import SHARED_FIELDS, UNIT_FIELDS, Config

    names = {f.name for f in fields(Config)}
    properties = {"robot_params": (), "physics_params": ()}

    def functions(path):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        return {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}

    own = functions(ROOT / "sim" / "experiments" / f"{module}.py")
    table = {**functions(ROOT / "sim" / "experiments" / "correlation.py"), **own}
    reads, seen, todo = set(), set(), ["run"]
    while todo:
        name = todo.pop()
        if name in seen or name not in table:
            continue
        seen.add(name)
        for n in ast.walk(table[name]):
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "cfg":
                if n.attr in names and n.attr not in properties:
                    reads.add(n.attr)
            elif isinstance(n, ast.Name) and n.id in table:
                todo.append(n.id)
    overridden = {
        k.arg
        for f in own.values()
        for n in ast.walk(f)
        if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "replace"
        if n.args and getattr(n.args[0], "id", None) == "cfg"
        for k in n.keywords
        if k.arg != "seed"
    }
    return reads - overridden - set(SHARED_FIELDS) - set(UNIT_FIELDS)


@pytest.mark.parametrize("name", ["fig4", "fig5", "fig8", "fig9", "direction", "exploration"])
def test_each_experiment_declares_the_keys_its_source_reads(name):
    from sim.experiments.registry import EXPERIMENTS

    exp = EXPERIMENTS[name]
    assert set(exp.reads) == source_reads(exp.module.rpartition(".")[2])


def test_the_issue_example_fig9_reads_no_eval_seconds():
    """fig9 has no closed-loop evaluation of a learned matrix: eval_seconds is refused, in range or not."""
    from sim.experiments.registry import EXPERIMENTS
    from sim.experiments.reproduce import experiment_settings

    assert "eval_seconds" not in EXPERIMENTS["fig9"].reads
    for value in ("60", "-5", "1e12"):
        with pytest.raises(HomeoError, match="eval_seconds: `homeo reproduce fig9` does not use this key"):
            experiment_settings(EXPERIMENTS["fig9"], True, settings=[f"eval_seconds={value}"])
    with pytest.raises(HomeoError, match=r"eval_seconds: expected a value in \(0, 100000\], got -5.0"):
        experiment_settings(EXPERIMENTS["fig4"], True, settings=["eval_seconds=-5"])


def test_every_experiment_key_has_a_spec_of_its_config_fields_type():
    """Each family's `[experiment]` keys are its config classes' fields, each with the spec of the
    field's type (the defaults of Config, LowDimConfig and the figures' configs), every spec used."""
    from sim.experiment_file import CORRELATION_KEYS, LOW_DIM_KEYS
    from sim.experiments.correlation import KEYS, Config
    from sim.experiments.reproduce import LOW_DIM_FIGURE_KEYS, low_dim_config, low_dim_keys
    from sim.experiments.story import STORY_KEYS

    used = set()
    for keys in (KEYS, STORY_KEYS):
        for key, spec in keys.experiment.items():
            default = 30.0 if key == "walk_seconds" else getattr(Config(), key)  # story_config's
            assert spec is CORRELATION_KEYS[key] and type(default) is spec.type, key
            used.add(key)
    assert used == set(CORRELATION_KEYS)
    used = set()
    for name in ("fig2", "fig3", "pretraining"):
        config = low_dim_config(name, False, {})
        task = config.figure.task if name == "pretraining" else config.task
        for key, spec in low_dim_keys(name).experiment.items():
            default = getattr(config if key in LOW_DIM_FIGURE_KEYS[name] else task, key)
            assert spec is LOW_DIM_KEYS[key] and type(default) is spec.type, (name, key)
            used.add(key)
    assert used == set(LOW_DIM_KEYS)


def test_the_row_width_of_the_memory_limit_is_the_masters():
    from sim.config import ROW_COLUMNS
    from sim.master import COLUMNS

    assert ROW_COLUMNS == len(COLUMNS)


def test_the_one_control_interval_check():
    from sim.config import check_interval as from_config
    from sim.hexapod import check_interval

    assert from_config is check_interval
    assert check_interval("t", 0.02, 0.01) == 2 and check_interval("t", 0.03, 0.01) == 3
    for h, dt in ((0.015, 0.01), (0.02, 5e-324), (0.02, 0.0), (0.005, 0.01), (1.0, 1e-5)):
        with pytest.raises(HomeoError, match="^t: control_interval: expected"):
            check_interval("t", h, dt)
    sources = {p: (ROOT / "sim" / p).read_text() for p in ("config.py", "world.py", "master.py", "env.py")}
    assert all("check_interval(" in sources[p] for p in ("config.py", "world.py", "env.py"))
    assert not any(
        "round(h / dt)" in t or "round(control_interval / physics.dt)" in t for t in sources.values()
    )


# ---------------------------------------------------------------------------------------------
# Output folders and the last resort (in process: root writes anywhere, disks are not full here)
# ---------------------------------------------------------------------------------------------


def test_a_read_only_or_full_output_folder_is_one_line(tmp_path, monkeypatch):
    from sim import config

    monkeypatch.setattr(config.os, "access", lambda path, mode: False)
    with pytest.raises(
        HomeoError, match=f"^--out: {tmp_path} is read-only; expected a folder that can be written$"
    ):
        config.check_output_dir(tmp_path, "--out")
    with pytest.raises(HomeoError, match=f"cannot be made: {tmp_path} is read-only"):
        config.check_output_dir(tmp_path / "new" / "runs", "--out")
    monkeypatch.undo()
    with pytest.raises(HomeoError, match=r"MiB free on its disk; the run needs about"):
        config.check_output_dir(tmp_path, "--out", need=2**62)
    assert config.check_output_dir(tmp_path / "new", "--out", need=1000) == tmp_path / "new"
    assert not (tmp_path / "new").exists()  # checked, not made


def test_an_unexpected_exception_is_one_line_naming_its_traceback(tmp_path, monkeypatch, capsys):
    import sim.cli as cli

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(cli.tempfile, "tempdir", None)

    def broken(args):
        raise ValueError("a value no check foresaw\nover two lines")

    monkeypatch.setattr(cli, "_fmu_docs", broken)
    assert cli.main(["fmu", "docs"]) == 70
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("homeo fmu: a bug in homeo: ValueError: a value no check foresaw over two lines;")
    (trace,) = tmp_path.glob("homeo-bug-*.txt")
    assert f"the traceback is in {trace}" in line and "Traceback" not in line
    assert "in broken" in trace.read_text() and "ValueError" in trace.read_text()

    folder = tmp_path / "run"
    folder.mkdir()

    def broken_run(args):
        args.folder = folder  # the run folder exists: the traceback goes there
        raise RecursionError("maximum recursion depth exceeded")

    monkeypatch.setattr(cli, "_fmu_docs", broken_run)
    assert cli.main(["fmu", "docs"]) == 70
    assert f"the traceback is in {folder / 'traceback.txt'}" in capsys.readouterr().err
    assert "RecursionError" in (folder / "traceback.txt").read_text()
