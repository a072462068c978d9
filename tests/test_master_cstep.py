"""The master's compiled step (sim/cstep.c) against its Python step: the same rows bit for
bit (FMI 2.0 and 3.0, with and without sensor noise, both rewards; through the extension module and
through ctypes; rows the compiled code writes and rows it leaves to the master) and the same faults,
with the same messages, when the unit fails."""

import sys
from pathlib import Path

import numpy as np
import pytest

from sim import cstep
from sim.faults import UnitFault
from sim.hexapod import Hexapod
from sim.master import COLUMNS, Master
from sim.units import FmuUnit
from sim.world import HexapodWorld

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty_toolchain import build as build_faulty  # noqa: E402

H = 0.02
pytestmark = pytest.mark.skipif(cstep.library() is None, reason="the compiled step needs gcc")


@pytest.fixture(params=["extension", "ctypes"])
def path(request, monkeypatch):
    """The compiled step through the extension module or through the ctypes library."""
    if request.param == "extension" and cstep.extension() is None:
        pytest.skip("the extension module needs Python's headers")
    if request.param == "ctypes":
        monkeypatch.setenv(cstep.ENV, "ctypes")
    return request.param


def _rows(fmu, compiled, steps=120, noise=0.05, reward="forward_x", stride=1, **parameters):
    hexapod = Hexapod()
    unit = FmuUnit("controller", fmu, parameters=parameters, seed=4, h=H)
    try:
        master = Master(
            HexapodWorld(hexapod, reward),
            [(unit, "direct")],
            H,
            noise,
            np.random.default_rng(7),
            compiled=compiled,
        )
        assert (master._cstep is not None) == compiled
        rows = np.full((steps, stride * len(COLUMNS)), np.nan)[:, ::stride]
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


def _homeokinetic(built_units, version):
    return next(
        b.path for b in built_units if b.path.name == "Homeokinetic.fmu" and f"fmi{version}" in str(b.path)
    )


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("noise, reward", [(0.05, "forward_x"), (0.0, "heading")])
def test_compiled_step_gives_the_same_rows(built_units, path, version, noise, reward):
    fmu = _homeokinetic(built_units, version)
    a, ma, _ = _rows(fmu, True, noise=noise, reward=reward)
    b, mb, _ = _rows(fmu, False, noise=noise, reward=reward)
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64))
    assert ma.get_state() == mb.get_state()  # k, y_{k-1}, the noise drawn ahead, the reward's memory


def test_compiled_step_writes_a_strided_row_as_the_python_step(built_units, path):
    fmu = _homeokinetic(built_units, 2)
    a, _, _ = _rows(fmu, True, steps=60, stride=2)
    b, _, _ = _rows(fmu, False, steps=60, stride=2)
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64)) and not np.isnan(a).any()


def test_the_extension_checks_its_arguments(built_units):
    ext = cstep.extension()
    if ext is None:
        pytest.skip("the extension module needs Python's headers")
    hexapod = Hexapod()
    unit = FmuUnit("controller", _homeokinetic(built_units, 2), seed=4, h=H)
    try:
        master = Master(HexapodWorld(hexapod), [(unit, "direct")], H, 0.0)
        angles, pose, up = hexapod.state()
        call = master._cs_call
        with pytest.raises(TypeError, match="angles must be a float64 array"):
            call(np.zeros(len(COLUMNS)), angles[:6], pose, up, 0.0, 0.0, -1, True)
        with pytest.raises(TypeError, match="9 arguments"):
            call(np.zeros(len(COLUMNS)), angles)
        assert call(np.zeros(len(COLUMNS) - 1), angles, pose, up, 0.0, 0.0, -1, True) == -1
        assert call(np.zeros(len(COLUMNS)), angles, pose[:5], up, H, 0.0, -1, True) == -1
        # rows the compiled code does not write (-1): the master writes them
        assert call(np.zeros(len(COLUMNS), np.float32), angles, pose, up, 2 * H, 0.0, -1, True) == -1
        row = np.zeros(len(COLUMNS))
        assert call(row, angles, pose, up, 3 * H, 0.5, -1, True) == 0
        assert row[0] == 3 * H and row[37] == 0.5 and tuple(row[38:44]) == pose and row[44] == up
        assert np.array_equal(row[1:37], master._cstep.xqy)
    finally:
        unit.close()
        hexapod.close()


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
def test_compiled_step_fails_as_the_python_step(faulty, path, parameters):
    a, _, error_a = _rows(faulty, True, steps=60, **parameters)
    b, _, error_b = _rows(faulty, False, steps=60, **parameters)
    assert error_a is not None and error_a == error_b
    assert np.array_equal(a, b, equal_nan=True)  # the failing row as the Python step leaves it
