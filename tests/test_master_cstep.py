"""The master's compiled step (sim/cstep.c, issue 15) against its Python step: the same rows bit for
bit (FMI 2.0 and 3.0, with and without sensor noise, both rewards) and the same faults, with the
same messages, when the unit fails."""

import sys
from pathlib import Path

import numpy as np
import pytest

from sim import cstep
from sim.faults import UnitFault
from sim.hexapod import Hexapod
from sim.master import COLUMNS, Master
from sim.units import FmuUnit

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty_toolchain import build as build_faulty  # noqa: E402

H = 0.02
pytestmark = pytest.mark.skipif(cstep.library() is None, reason="the compiled step needs gcc")


def _rows(fmu, compiled, steps=120, noise=0.05, reward="forward_x", **parameters):
    hexapod = Hexapod()
    unit = FmuUnit("controller", fmu, parameters=parameters, seed=4, h=H)
    try:
        master = Master(
            hexapod, [(unit, "direct")], H, noise, np.random.default_rng(7), reward=reward, compiled=compiled
        )
        assert (master._cstep is not None) == compiled
        rows = np.full((steps, len(COLUMNS)), np.nan)
        error = None
        try:
            for i in range(steps):
                master.step(rows[i])
        except UnitFault as e:
            error = str(e)
        return rows, master, error
    finally:
        unit.close()
        hexapod.close()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("noise, reward", [(0.05, "forward_x"), (0.0, "heading")])
def test_compiled_step_gives_the_same_rows(built_units, version, noise, reward):
    fmu = next(
        b.path for b in built_units if b.path.name == "Homeokinetic.fmu" and f"fmi{version}" in str(b.path)
    )
    a, ma, _ = _rows(fmu, True, noise=noise, reward=reward)
    b, mb, _ = _rows(fmu, False, noise=noise, reward=reward)
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64))
    assert np.array_equal(ma._motors, mb._motors) and ma.k == mb.k and ma._noise_i == mb._noise_i


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def faulty(request, tmp_path_factory):
    return build_faulty(tmp_path_factory.mktemp(f"faulty{request.param}"), request.param)


@pytest.mark.parametrize(
    "parameters",
    [
        dict(nan_step=17.0, nan_index=5.0),
        dict(growth=1.5),
        dict(error_step=25.0),
    ],
    ids=["nan", "diverging learning", "error status"],
)
def test_compiled_step_fails_as_the_python_step(faulty, parameters):
    a, _, error_a = _rows(faulty, True, steps=60, **parameters)
    b, _, error_b = _rows(faulty, False, steps=60, **parameters)
    assert error_a is not None and error_a == error_b
    assert np.array_equal(a, b, equal_nan=True)  # the failing row as the Python step leaves it
