"""The same FMI 2.0 unit in three importers — FMPy, Ecos (ecospy) and libcosim (libcosimpy) — gives
the same outputs; each third-party importer runs in its own process, so a crash cannot take the
test run down."""

import importlib.metadata
import sys

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.fmu import importers
from homeo.fmu.build import DIST
from homeo.fmu.check import test_inputs as fixed_inputs
from homeo.fmu.importers import run_in_subprocess
from homeo.fmu.session import Session

STEPS = 2000


pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def fmpy_outputs(fmu, xs):
    s = Session(fmu)
    ys = np.array([s.step(x) for x in xs])
    s.close()
    return ys


@pytest.mark.parametrize("importer", ["ecos", "libcosim"])
@pytest.mark.parametrize("name", ["Homeokinetic", "TripodPattern"])
def test_unit_gives_the_same_outputs_as_in_fmpy(importer, name):
    fmu = DIST / "fmi2" / f"{name}.fmu"
    xs = fixed_inputs(12, STEPS)
    expected = fmpy_outputs(fmu, xs)
    ys, log = run_in_subprocess(importer, fmu, xs)
    assert ys.shape == expected.shape
    assert np.max(np.abs(ys - expected)) <= 1e-12 * max(1.0, np.max(np.abs(expected)))
    assert np.std(expected[-500:]) > 0.01  # the outputs move: the comparison is not of constants
    assert "error" not in log.lower(), log


def test_ecos_needs_no_system_tbb():
    """libtbb.so.12 comes from the tbb wheel inside the virtual environment, not from the system."""
    lib = importers.load_tbb()
    assert lib._name.startswith(sys.prefix) and lib._name.endswith("libtbb.so.12")


def test_a_missing_tbb_wheel_is_one_line_naming_it(monkeypatch):
    def no_package(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "files", no_package)
    with pytest.raises(HomeoError) as e:
        importers.load_tbb()
    assert "libtbb.so.12" in str(e.value) and "tbb" in str(e.value) and "\n" not in str(e.value)
