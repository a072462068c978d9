"""Hostile settings at the command line: files that are not TOML text, nesting too deep to parse,
values that would hang or exhaust memory, run names that leave the output folder, output folders that
cannot be written, experiment keys out of range or not read. Each case runs `homeo` as a subprocess
and must be refused before anything runs: exit status 2, exactly one line on stderr, no traceback,
and nothing written anywhere (no run folder, half-made or not, inside or outside --out)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_bad_input_cli import one_line_error  # noqa: E402  (the suite's one-line check)

ROOT = Path(__file__).resolve().parents[1]
FMU = ROOT / "fmus" / "dist" / "fmi2" / "Homeokinetic.fmu"
GOOD = f"""name = "hostile"
duration = 0.2
[physics]
settle_time = 0.1
[output]
plots = false
gif = false
[units.controller]
fmu = "{FMU}"
"""
DEEP = 3000


def tree(folder):
    """Every path under `folder` (files and folders), relative."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture
def homeo(tmp_path):
    """Run `homeo ARGS…` in tmp_path/work with --out tmp_path/work/out (unless `out=None`), TMPDIR
    inside tmp_path; assert the refusal (`one_line_error` with `fragments`, one stderr line) and
    that nothing under tmp_path changed; return the line."""
    work = tmp_path / "work"
    work.mkdir()
    (tmp_path / "tmp").mkdir()
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "TMPDIR": str(tmp_path / "tmp")}

    def run(*args, fragments=(), out=work / "out"):
        before = tree(tmp_path)
        extra = ["--out", str(out)] if out is not None else []
        r = subprocess.run(
            [sys.executable, "-m", "sim.cli", *map(str, args), *extra],
            capture_output=True,
            text=True,
            env=env,
            cwd=work,
            timeout=60,
        )
        line = one_line_error(r, *fragments)
        assert len(r.stderr.splitlines()) == 1, r.stderr
        assert tree(tmp_path) == before, "something was written"
        return line

    run.work = work
    return run


def environment(homeo, text=GOOD, name="environment.toml"):
    path = homeo.work / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# Files that are not an environment file
# ---------------------------------------------------------------------------------------------


def test_a_binary_environment_file(homeo):
    path = homeo.work / "environment.toml"
    path.write_bytes(b"\x7fELF\x02\x01\x01\x00\x00\x00" + bytes(range(256)))
    homeo("run", path, fragments=(str(path), "a binary file (a NUL byte at offset 7)", "TOML text"))


def test_a_latin1_environment_file(homeo):
    path = homeo.work / "environment.toml"
    path.write_bytes(GOOD.replace('"hostile"', '"Müller"').encode("latin-1"))
    homeo("run", path, fragments=("not UTF-8 text (byte 0xfc at offset 9)", "in UTF-8"))


def test_a_folder_as_environment_file(homeo):
    (homeo.work / "env.toml").mkdir()
    homeo("run", homeo.work / "env.toml", fragments=("env.toml: is a folder; expected an environment file",))


def test_a_fifo_as_environment_file_is_not_waited_on(homeo):
    os.mkfifo(homeo.work / "env.toml")
    homeo("run", homeo.work / "env.toml", fragments=("env.toml: is a FIFO; expected an environment file",))


def test_a_device_as_environment_file(homeo):
    homeo("run", "/dev/zero", fragments=("/dev/zero: is a device; expected an environment file",))


def test_a_missing_environment_file(homeo):
    homeo("run", homeo.work / "nope.toml", fragments=("nope.toml: environment file not found",))


def test_an_environment_file_of_20_mib(homeo):
    path = environment(homeo, GOOD + "#" * (20 * 2**20) + "\n")
    homeo("run", path, fragments=("larger than 16 MiB",))


# ---------------------------------------------------------------------------------------------
# Nesting and numbers TOML parses but Python cannot take
# ---------------------------------------------------------------------------------------------


def test_an_array_nested_3000_deep(homeo):
    path = environment(homeo, GOOD + "x = " + "[" * DEEP + "]" * DEEP + "\n")
    homeo("run", path, fragments=("nested too deeply to parse; expected at most 32 levels",))


def test_an_inline_table_nested_3000_deep(homeo):
    path = environment(homeo, GOOD.replace('name = "hostile"', "x = " + "{a = " * DEEP + "1" + "}" * DEEP))
    homeo("run", path, fragments=("nested too deeply to parse",))


def test_dotted_tables_40_deep(homeo):
    path = environment(homeo, GOOD + "[" + ".".join(["a"] * 40) + "]\nb = 1\n")
    homeo("run", path, fragments=("nested deeper than 32 levels",))


def test_a_set_value_nested_3000_deep(homeo):
    homeo(
        "run", environment(homeo), "--set", "x=" + "[" * DEEP, fragments=("--set x: tables or arrays nested",)
    )


def test_an_integer_of_5000_digits(homeo):
    path = environment(homeo, GOOD.replace('name = "hostile"', "seed = " + "9" * 5000))
    homeo("run", path, fragments=("TOML value out of range (Exceeds the limit (4300 digits)",))


# ---------------------------------------------------------------------------------------------
# Values that would hang or exhaust memory
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dt", ["5e-324", "1e-9"])
def test_a_time_step_that_would_hang(homeo, dt):
    homeo(
        "run",
        environment(homeo),
        "--set",
        f"physics.dt={dt}",
        fragments=("physics.dt: expected a value in [0.0001, 0.05]", "only looks hung", f"got {float(dt)!r}"),
    )


def test_a_duration_and_step_asking_for_terabytes(homeo):
    homeo(
        "run",
        environment(homeo),
        "--duration",
        "1e6",
        "--set",
        "control_interval=0.0001",
        "--set",
        "physics.dt=0.0001",
        fragments=("duration: 1000000.0 s is 1e+10 control steps", "3.35e+03 GiB of rows", "at most 4 GiB"),
    )


def test_gif_frames_asking_for_15_gib(homeo):
    text = GOOD.replace("gif = false", "gif = true\ngif_frames = 2000\ngif_width = 1920").replace(
        "duration = 0.2", "duration = 60.0"
    )
    homeo("run", environment(homeo, text), fragments=("output.gif_frames / output.gif_width", "4 GiB in all"))


# ---------------------------------------------------------------------------------------------
# Run names and output folders
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, fragment",
    [
        ('"../../x"', "got '../../x'"),
        ('"/tmp/absolute"', "got '/tmp/absolute'"),
        ('".."', "got '..'"),
        ('""', "got ''"),
        ('"a\\u0000b"', "expected text without NUL characters"),
        ('"' + "x" * 300 + '"', "expected at most 255 bytes (a folder name), got 300"),
    ],
)
def test_a_run_name_that_is_not_one_folder_name(homeo, name, fragment):
    homeo("run", environment(homeo), "--set", f"name={name}", fragments=("name: expected", fragment))


def test_out_is_a_file(homeo):
    (homeo.work / "results").write_text("notes\n")
    homeo(
        "run",
        environment(homeo),
        out=homeo.work / "results",
        fragments=("--out:", "is a file; expected a folder"),
    )


def test_out_below_a_file(homeo):
    (homeo.work / "results").write_text("notes\n")
    line = homeo(
        "run", environment(homeo), out=homeo.work / "results" / "runs", fragments=("has a file on the way",)
    )
    assert "expected a folder" in line


def test_output_dir_of_the_file_is_a_file(homeo):
    (homeo.work / "runs").write_text("notes\n")
    path = environment(homeo, GOOD.replace("[output]", '[output]\ndir = "runs"'))
    homeo("run", path, out=None, fragments=(f"{path}: output.dir: runs is a file",))


def test_an_fmu_path_that_is_a_folder(homeo):
    (homeo.work / "unit.fmu").mkdir()
    path = environment(homeo, GOOD.replace(str(FMU), "unit.fmu"))
    homeo("run", path, fragments=("units.controller.fmu: a folder, expected an FMU file",))


def test_an_fmu_path_too_long_for_the_system(homeo):
    path = environment(homeo, GOOD.replace(str(FMU), "x" * 300 + ".fmu"))
    homeo("run", path, fragments=("units.controller.fmu: unusable path", "File name too long"))


def test_a_reward_that_does_not_exist(homeo):
    homeo(
        "run",
        environment(homeo),
        "--set",
        "task.reward=north",
        fragments=("task.reward: expected one of 'forward_x', 'heading', got 'north'",),
    )


# ---------------------------------------------------------------------------------------------
# Experiment keys
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["-5", "1e12"])
def test_fig9_refuses_an_eval_seconds_it_never_uses(homeo, value):
    homeo(
        "reproduce",
        "fig9",
        "--fast",
        "--set",
        f"eval_seconds={value}",
        fragments=("eval_seconds: `homeo reproduce fig9` does not use this key",),
    )


@pytest.mark.parametrize("value, shown", [("-5", "-5.0"), ("1e12", "1000000000000.0"), ("nan", "nan")])
def test_fig4_refuses_an_eval_seconds_out_of_range(homeo, value, shown):
    homeo(
        "reproduce",
        "fig4",
        "--fast",
        "--set",
        f"eval_seconds={value}",
        fragments=("eval_seconds: expected a ", shown),
    )


def test_seeds_for_a_one_seed_figure(homeo):
    homeo(
        "reproduce",
        "fig4",
        "--fast",
        "--seeds",
        "3",
        fragments=("--seeds: experiment.seeds: `homeo reproduce fig4` does not use",),
    )


def test_seeds_for_fig2_which_runs_one_seed(homeo):
    homeo(
        "reproduce",
        "fig2",
        "--fast",
        "--seeds",
        "3",
        fragments=("--seeds 3: `homeo reproduce fig2` runs one seed",),
    )


def test_the_fmu_of_a_unit_the_experiment_does_not_run(homeo):
    homeo(
        "reproduce",
        "fig9",
        "--fast",
        "--set",
        f"units.homeokinetic.fmu={FMU}",
        fragments=("units.homeokinetic.fmu: `homeo reproduce fig9` does not use this key",),
    )


def test_a_lag_beyond_the_learners_window(homeo):
    homeo(
        "reproduce",
        "fig4",
        "--fast",
        "--set",
        "lag_candidates=3,200",
        fragments=("lag_candidates[1]: expected a value in [0, 100], got 200",),
    )


def test_a_phase_whose_rows_exceed_the_memory_limit(homeo):
    homeo(
        "reproduce",
        "fig3",
        "--set",
        "control_interval=0.0001",
        "--set",
        "physics.dt=0.0001",
        fragments=("fig3: experiment.duration: 2400.0 s is 2.4e+07 control steps", "expected at most 4 GiB"),
    )


def test_an_experiment_file_that_is_binary(homeo):
    path = homeo.work / "mine.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    homeo("reproduce", "fig9", "--fast", "--config", path, fragments=("a binary file", "experiment file"))


def test_an_experiment_file_that_is_a_fifo(homeo):
    os.mkfifo(homeo.work / "mine.toml")
    homeo("reproduce", "fig9", "--fast", "--config", homeo.work / "mine.toml", fragments=("is a FIFO",))


def test_reproduce_into_a_file(homeo):
    (homeo.work / "results").write_text("notes\n")
    homeo("reproduce", "fig9", "--fast", out=homeo.work / "results", fragments=("--out:", "is a file"))
