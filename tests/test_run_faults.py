"""A unit that fails mid-run (error status, NaN/Inf output, diverging learning) stops the run with
one line naming the unit, the step and the variable; the run folder keeps every row up to that
step, the summary and the error. Real FMUs (the deliberately faulty test unit) on the real hexapod."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.config import load_config
from sim.faults import UnitFault
from sim.run import run_environment

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty import build_faulty_fmu  # noqa: E402

H = 0.02


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return build_faulty_fmu(tmp_path_factory.mktemp("faulty"))


def environment(tmp_path, fmu, duration=1.0, **parameters):
    params = "\n".join(f"{k} = {v!r}" for k, v in parameters.items())
    text = f"""name = "faulty"
duration = {duration}
seed = 3
control_interval = {H}

[physics]
settle_time = 0.2

[output]
plots = false
gif = false

[units.controller]
fmu = "{fmu}"
role = "controller"
wiring = "direct"

[units.controller.parameters]
{params}
"""
    path = tmp_path / "environment.toml"
    path.write_text(text)
    return load_config(path)


def run_until_fault(tmp_path, fmu, duration=1.0, **parameters):
    folder = tmp_path / "run"
    with pytest.raises(UnitFault) as e:
        run_environment(environment(tmp_path, fmu, duration, **parameters), folder, progress=False)
    return e.value, folder


def kept_rows(folder):
    return np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)


def assert_folder_keeps_rows_and_error(folder, fault, steps):
    rows = kept_rows(folder)
    assert rows.shape[0] == steps  # every completed control step, none after the fault
    np.testing.assert_allclose(rows[:, 0], H * np.arange(steps), rtol=0, atol=1e-12)
    assert np.all(np.isfinite(rows))
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["steps"] == steps and summary["complete"] is False
    assert summary["error"] == str(fault)
    assert (folder / "error.txt").read_text().strip() == str(fault)


def test_clean_run_completes(tmp_path, faulty_fmu):
    folder = tmp_path / "run"
    result = run_environment(environment(tmp_path, faulty_fmu), folder, progress=False)
    assert result.summary["complete"] and "error" not in result.summary
    assert not (folder / "error.txt").exists()
    # y = x: row k holds the sensors x_k the unit saw and the command y_k it answered
    rows = kept_rows(folder)
    assert rows.shape == (50, 45)
    np.testing.assert_array_equal(rows[:, 25:37], rows[:, 1:13])


def test_nan_output_names_unit_step_and_variable(tmp_path, faulty_fmu):
    fault, folder = run_until_fault(tmp_path, faulty_fmu, nan_step=17, nan_index=5)
    assert (fault.unit, fault.step, fault.variable) == ("controller", 17, "output y[5]")
    assert "units.controller: output y[5] is nan at step 17 (t = 0.34 s)" in str(fault)
    assert_folder_keeps_rows_and_error(folder, fault, 17)


def test_inf_output(tmp_path, faulty_fmu):
    fault, folder = run_until_fault(tmp_path, faulty_fmu, nan_step=3, nan_index=12, use_inf=1)
    assert "output y[12] is inf at step 3" in str(fault)
    assert_folder_keeps_rows_and_error(folder, fault, 3)


def test_error_status_names_the_call_and_quotes_the_unit(tmp_path, faulty_fmu):
    fault, folder = run_until_fault(tmp_path, faulty_fmu, error_step=25)
    assert (fault.step, fault.variable) == (25, "fmi2DoStep")
    assert "returned status error (the unit said: error: fmi2DoStep: deliberate failure)" in str(fault)
    assert_folder_keeps_rows_and_error(folder, fault, 25)


def test_diverging_learning_names_the_variable(tmp_path, faulty_fmu):
    # w = 1.5^(k+1) after step k; the master checks learned locals once per simulated second
    # (k = 0, 50, 100, …): w = 1.5 at k = 0 is fine, 1.5^51 ≈ 1e9 at k = 50 is beyond 1e6.
    check_every = int(round(1.0 / H))
    fault, folder = run_until_fault(tmp_path, faulty_fmu, duration=2.0, growth=1.5)
    assert (fault.step, fault.variable) == (check_every, "learned w")
    assert f"learned w is {1.5 ** (check_every + 1):.3g}, beyond ±1e+06: learning diverged" in str(fault)
    assert_folder_keeps_rows_and_error(folder, fault, check_every)


# The same faults from a unit built with the project's own toolchain, FMI 2.0 and FMI 3.0.
from faulty_toolchain import build as build_toolchain_unit  # noqa: E402


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def toolchain_fmu(request, tmp_path_factory):
    return build_toolchain_unit(tmp_path_factory.mktemp(f"faulty{request.param}"), request.param)


def test_toolchain_unit_nan_output(tmp_path, toolchain_fmu):
    fault, folder = run_until_fault(tmp_path, toolchain_fmu, nan_step=9, nan_index=4)
    assert str(fault).startswith("units.controller: output y[4] is nan at step 9 (t = 0.18 s)")
    assert_folder_keeps_rows_and_error(folder, fault, 9)


def test_toolchain_unit_error_status_quotes_the_reason(tmp_path, toolchain_fmu):
    fault, folder = run_until_fault(tmp_path, toolchain_fmu, error_step=12)
    function = "fmi2DoStep" if "fmi2" in str(toolchain_fmu) else "fmi3DoStep"
    assert fault.variable == function and fault.step == 12
    assert "deliberate failure at step 12" in str(fault)
    assert_folder_keeps_rows_and_error(folder, fault, 12)


def test_toolchain_unit_diverging_learning(tmp_path, toolchain_fmu):
    check_every = int(round(1.0 / H))
    fault, folder = run_until_fault(tmp_path, toolchain_fmu, duration=2.0, growth=1.5)
    assert (fault.step, fault.variable) == (check_every, "learned w")
    assert_folder_keeps_rows_and_error(folder, fault, check_every)
