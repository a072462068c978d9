"""The TripodPattern unit: the documented gait formula, tripods in anti-phase, the foot up while it
swings forward, direction, and independence from the master's h."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from homeo.fmu.build import DIST
from homeo.fmu.session import Session
from homeo.units.tripod_pattern import TRIPOD_A, TRIPOD_B

STEPS = 300


pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def expected(k, frequency=1.0, lift=1.0, swing=1.0, direction=1, dt=0.01):
    """After k steps: lift_i = A_l s_i cos φ, swing_i = direction A_s s_i sin φ, φ = 2π f dt k."""
    phi = 2 * np.pi * frequency * dt * k
    s = np.array([1.0 if i in TRIPOD_A else -1.0 for i in range(6)])
    y = np.empty(12)
    y[0::2] = lift * s * np.cos(phi)
    y[1::2] = direction * swing * s * np.sin(phi)
    return y


def run(version=2, steps=STEPS, h=0.01, **params):
    s = Session(DIST / f"fmi{version}" / "TripodPattern.fmu", params=params, h=h)
    y0 = s.get("y")
    noise = np.random.default_rng(0).standard_normal((steps, 12))  # inputs are ignored
    ys = np.array([s.step(x) for x in noise])
    s.close()
    return y0, ys


@pytest.mark.parametrize("version", [2, 3])
def test_outputs_follow_the_documented_formula(version):
    params = dict(frequency=1.5, amplitude_lift=0.4, amplitude_swing=0.7, direction=1, dt=0.01)
    y0, ys = run(version, **params)
    np.testing.assert_array_equal(y0, np.zeros(12))  # rest before the first step
    want = np.array([expected(k + 1, 1.5, 0.4, 0.7, 1, 0.01) for k in range(STEPS)])
    np.testing.assert_allclose(ys, want, rtol=0, atol=1e-12)


def test_tripods_in_anti_phase_and_foot_up_while_swinging_forward():
    _, ys = run()
    lift, swing = ys[:, 0::2], ys[:, 1::2]
    for i in TRIPOD_A:
        np.testing.assert_array_equal(ys[:, 2 * i : 2 * i + 2], ys[:, 0:2])
    for i in TRIPOD_B:
        np.testing.assert_array_equal(ys[:, 2 * i : 2 * i + 2], -ys[:, 0:2])
    forward = np.diff(swing, axis=0)[:-1] + np.diff(swing, axis=0)[1:]  # central difference at k = 1..
    up = lift[1:-1]
    clear = np.abs(up) > 0.05
    assert np.all(np.sign(up[clear]) == np.sign(forward[clear]))
    assert clear.sum() > 0.9 * clear.size


def test_direction_reverses_swing_only():
    _, fwd = run(direction=1)
    _, back = run(direction=-1)
    np.testing.assert_array_equal(back[:, 0::2], fwd[:, 0::2])
    np.testing.assert_array_equal(back[:, 1::2], -fwd[:, 1::2])


def test_a_step_of_n_dt_takes_n_model_steps():
    """The phase is a count of model steps of dt: h = 2·dt advances it by two per doStep (1 Hz
    stays 1 Hz at any h); the last bits of h do not matter; an h that is no multiple is refused."""
    _, a = run(h=0.01, steps=2 * STEPS)
    _, b = run(h=0.01 * (1 + 4e-16), steps=2 * STEPS)  # another master's h, different in the last bits
    _, c = run(h=0.02)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(c, a[1::2])
    s = Session(DIST / "fmi2" / "TripodPattern.fmu", h=0.015)
    with pytest.raises(FMICallException):
        s.step(np.zeros(12))
    assert "h = 0.015, expected a whole multiple of the step parameter dt = 0.01" in s.messages[-1][2]


def test_dt_is_fixed_after_initialization():
    s = Session(DIST / "fmi2" / "TripodPattern.fmu")
    saved = s.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        s.set("dt", 0.02)
    assert "dt is a fixed parameter" in s.messages[-1][2]
    s.fmu.setFMUstate(saved)  # out of the error state the refusal entered
    s.set("frequency", 2.0)  # tunable
    s.close()
