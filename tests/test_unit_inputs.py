"""The master's fast paths into a unit: x and r written by one FMI call (`FmuUnit.set_inputs`), and
the learned locals read through a buffer prepared once (`LearnedCheck`). Both must give exactly
what the numpy rule computes and what FMPy's own getters return."""

import numpy as np
import pytest

from homeo.correlation import CorrelationLearner
from homeo.fmu.build import DIST
from sim.faults import LearnedCheck
from sim.units import FmuUnit

pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def signals(steps=400, seed=1):
    """Sensor, motor and reward sequences (reward of both signs, so that r matters)."""
    rng = np.random.default_rng(seed)
    y = np.tanh(
        np.sin(0.2 * np.arange(steps)[:, None] + np.arange(12)) + 0.2 * rng.standard_normal((steps, 12))
    )
    x = np.clip(np.roll(y, 2, axis=0) + 0.05 * rng.standard_normal((steps, 12)), -1, 1)
    return x, y, rng.standard_normal(steps)


@pytest.mark.parametrize("version", [2, 3])
def test_x_y_and_r_reach_the_unit_as_in_numpy(version, tmp_path):
    x, y, r = signals()
    unit = FmuUnit("corr", DIST / f"fmi{version}" / "CorrelationLearner.fmu", role="observer")
    ours = CorrelationLearner(12, 12)
    try:
        for k in range(len(x)):
            unit.set_inputs(x[k], y[k], r[k])
            unit.do_step(k * 0.02, 0.02)
            ours.step(x[k], y[k], r[k])
        assert np.array_equal(unit.read_local("W"), ours.W)
        assert np.max(np.abs(ours.W)) > 0.01  # something was learned: the comparison is not of zeros
    finally:
        unit.close()


@pytest.mark.parametrize("version", [2, 3])
def test_learned_check_reads_the_same_values_as_fmpy(version):
    x, y, r = signals(steps=50)
    unit = FmuUnit("corr", DIST / f"fmi{version}" / "CorrelationLearner.fmu", role="observer")
    try:
        for k in range(len(x)):
            unit.set_inputs(x[k], y[k], r[k])
            unit.do_step(k * 0.02, 0.02)
        check = LearnedCheck(unit)
        fast = unit.read(check._port).copy()
        if version == 3:
            slow = unit.fmu.getFloat64(check.refs, nValues=check.count)
        else:
            slow = unit.fmu.getReal(check.refs)
        assert check.count > 144 and np.array_equal(fast, np.asarray(slow))
        check(len(x), len(x) * 0.02)  # finite and bounded: no fault
    finally:
        unit.close()
