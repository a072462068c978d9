"""`homeo run` with bad input or a failing unit: one line on stderr naming the file, key, variable or
value and what was expected; exit status 2; no traceback; nothing written outside its folders."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty import build_faulty_fmu  # noqa: E402

GOOD = """name = "bad_input"
duration = 0.4
seed = 1
control_interval = 0.02

[physics]
settle_time = 0.1

[output]
plots = false
gif = false

[units.controller]
fmu = "{fmu}"
"""


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_faulty_fmu(tmp_path_factory.mktemp("unit"))


def homeo_run(tmp_path, text, *extra):
    env_file = tmp_path / "environment.toml"
    env_file.write_text(text)
    tmp = tmp_path / "tmp"  # the units' extraction folders go here
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(tmp), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "run", str(env_file), "--out", str(tmp_path / "runs"), *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    return r


def one_line_error(r, *fragments):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    # one error line; `homeo run` may also have announced its run folder before it started
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("writing ")]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def test_good_environment_runs(tmp_path, fmu):
    r = homeo_run(tmp_path, GOOD.format(fmu=fmu))
    assert r.returncode == 0, r.stderr


def test_toml_syntax_error_names_the_line(tmp_path, fmu):
    text = GOOD.format(fmu=fmu).replace("seed = 1", "seed = = 1")
    one_line_error(homeo_run(tmp_path, text), "environment.toml", "TOML syntax error", "line 3")


def test_unknown_key(tmp_path, fmu):
    text = GOOD.format(fmu=fmu).replace("settle_time = 0.1", "settle_tme = 0.1")
    one_line_error(homeo_run(tmp_path, text), "unknown key 'physics.settle_tme'", "physics.settle_time")


def test_wrong_type(tmp_path, fmu):
    text = GOOD.format(fmu=fmu).replace("duration = 0.4", 'duration = "long"')
    one_line_error(homeo_run(tmp_path, text), "duration: expected a number, got 'long'")


def test_value_out_of_range(tmp_path, fmu):
    text = GOOD.format(fmu=fmu).replace("[physics]", "[physics]\ndt = 0.5")
    one_line_error(homeo_run(tmp_path, text), "physics.dt: expected a value in", "got 0.5")


def test_missing_fmu_file(tmp_path, fmu):
    one_line_error(
        homeo_run(tmp_path, GOOD.format(fmu=tmp_path / "nothere.fmu")),
        "units.controller.fmu",
        "file not found",
        "nothere.fmu",
    )


def test_fmu_not_a_zip_is_refused_before_any_importer(tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"\x7fELF not an archive")
    one_line_error(homeo_run(tmp_path, GOOD.format(fmu=bad)), str(bad), "not a zip archive")


def test_fmu_with_escaping_entry_writes_nothing_outside(tmp_path, fmu):
    evil = tmp_path / "evil.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(evil, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item))
        dst.writestr("../escaped.txt", "outside")
        dst.writestr("../../escaped.txt", "outside")
    r = homeo_run(tmp_path, GOOD.format(fmu=evil))
    one_line_error(r, str(evil), "'../escaped.txt'", "refused")
    assert not (tmp_path / "escaped.txt").exists() and not (tmp_path / "tmp" / "escaped.txt").exists()
    assert list((tmp_path / "tmp").iterdir()) == []  # the extraction folder is gone, nothing beside it


def test_model_exchange_only_fmu(tmp_path, fmu):
    me = tmp_path / "me.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(me, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<CoSimulation", b"<ModelExchange").replace(
                    b"</CoSimulation>", b"</ModelExchange>"
                )
            dst.writestr(item, data)
    one_line_error(homeo_run(tmp_path, GOOD.format(fmu=me)), "Model Exchange only")


def test_unit_fault_mid_run_keeps_the_run_folder(tmp_path, fmu):
    text = GOOD.format(fmu=fmu) + "\n[units.controller.parameters]\nnan_step = 7\nnan_index = 2\n"
    line = one_line_error(homeo_run(tmp_path, text), "units.controller: output y[2] is nan at step 7")
    (folder,) = (tmp_path / "runs" / "bad_input").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["steps"] == 7 and summary["error"] in line
    assert len((folder / "timeseries.csv").read_text().splitlines()) == 1 + 7


def test_a_failed_experiment_leaves_no_empty_folder(tmp_path, monkeypatch):
    """A run that fails (here: fig4's run raising a HomeoError, as a failing unit does) writes nothing."""
    from homeo.errors import HomeoError
    from sim.experiments import fig4
    from sim.experiments.reproduce import reproduce

    def failing(cfg):
        raise HomeoError("unit linear_controller: fmi2DoStep failed at step 3")

    monkeypatch.setattr(fig4, "run", failing)
    with pytest.raises(HomeoError, match="fmi2DoStep failed"):
        reproduce("fig4", out=tmp_path, fast=True)
    assert list(tmp_path.rglob("*")) == []


def test_an_abbreviated_option_is_refused_not_guessed(tmp_path):
    """`homeo reproduce fig3 --seed 3` is an error naming `--seed` (argparse's prefix matching would
    have run `--seeds 3` silently), exit status 2, and nothing is run or written."""
    from sim.cli import main

    with pytest.raises(SystemExit) as e:
        main(["reproduce", "fig3", "--fast", "--seed", "3", "--out", str(tmp_path / "runs")])
    assert e.value.code == 2
    assert not (tmp_path / "runs").exists()
