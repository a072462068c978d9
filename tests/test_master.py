"""The master loop's order and bookkeeping, checked against independent records: what every unit
saw, when, and what the rows say (Python units with the unit interface)."""

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.homeokinetic import Homeokinetic
from sim.hexapod import Hexapod
from sim.master import COLUMNS, Master
from sim.runner import drive
from sim.units import NumpyUnit, PythonUnit
from sim.wiring import tripod_sign, wiring_matrices
from sim.world import HexapodWorld

H = 0.02


def block(rows, prefix):
    return rows[:, [i for i, c in enumerate(COLUMNS) if c[0] == prefix and c[1:].isdigit()]]


def test_loop_order_one_step_delay_and_observer_inputs():
    seen = []  # what the controller was given at each doStep: (t, x, r)
    watched = []  # what the observer was given: (x, y_in, r)
    rng = np.random.default_rng(0)
    commands = rng.uniform(-1, 1, (60, 12))

    def controller(t, x, r):
        seen.append((t, x.copy(), r))
        return commands[len(seen) - 1]

    ctrl = PythonUnit(controller, 12, 12, name="c")
    obs = PythonUnit(lambda t, x, r: np.zeros(0), 12, 0, name="o", role="observer")
    obs_fn = obs.fn
    obs.fn = lambda t, x, r: (watched.append((x.copy(), obs.y_in.copy(), r)), obs_fn(t, x, r))[1]
    hexapod = Hexapod()
    try:
        m = Master(
            HexapodWorld(hexapod),
            [(ctrl, "direct"), (obs, "direct")],
            H,
            noise_std=0.05,
            noise_rng=np.random.default_rng(1),
            t0=0.5,
        )
        rows = drive(m, 60)
    finally:
        hexapod.close()
    t = rows[:, 0]
    assert np.array_equal(t, 0.5 + np.arange(60) * H)  # t_k = t0 + k·h from the counter
    assert [s[0] for s in seen] == list(t)
    assert np.array_equal(np.array([s[1] for s in seen]), block(rows, "x"))
    # the command computed at step k is the one sent over [t_k, t_k + h]
    assert np.array_equal(block(rows, "y"), np.clip(commands, -1, 1))
    # sensors are the noise-free angles plus N(0, 0.05²) noise
    noise = block(rows, "x") - block(rows, "q")
    assert 0.03 < noise.std() < 0.07 and abs(noise.mean()) < 0.01
    # reward r_k = (p_x(t_k) − p_x(t_{k−1})) / h, from the recorded pose
    px = rows[:, COLUMNS.index("px")]
    np.testing.assert_allclose(rows[1:, COLUMNS.index("r")], np.diff(px) / H, rtol=0, atol=1e-12)
    assert rows[0, COLUMNS.index("r")] == 0.0
    # the observer saw x_k, the commands y_{k−1} that earned r_k, and r_k
    assert np.array_equal(np.array([w[0] for w in watched]), block(rows, "x"))
    y_prev = np.vstack([np.zeros(12), block(rows, "y")[:-1]])
    assert np.array_equal(np.array([w[1] for w in watched]), y_prev)
    assert [w[2] for w in watched] == list(rows[:, COLUMNS.index("r")])


def test_numpy_controller_in_the_loop_equals_a_replay():
    """The rows of a closed-loop run with the numpy rule: feeding the recorded x to a fresh
    controller reproduces the recorded y (the master gives the controller exactly the rows' x)."""
    hexapod = Hexapod()
    try:
        m = Master(
            HexapodWorld(hexapod),
            [(NumpyUnit(Homeokinetic(12, 12)), "direct")],
            H,
            noise_std=0.05,
            noise_rng=np.random.default_rng(2),
        )
        rows = drive(m, 300)
    finally:
        hexapod.close()
    fresh = Homeokinetic(12, 12)
    y = np.array([fresh.step(x) for x in block(rows, "x")])
    assert np.array_equal(np.clip(y, -1, 1), block(rows, "y"))


def test_virtual_leg_wiring_maps_one_pair_to_the_tripods():
    S, M = wiring_matrices("virtual_leg", 2, 2)
    sig = np.array([tripod_sign(leg) for leg in range(6)])
    y = M @ np.array([0.3, -0.7])
    assert np.array_equal(y[0::2], 0.3 * sig) and np.array_equal(y[1::2], -0.7 * sig)
    assert np.allclose(S @ y, [0.3, -0.7])  # the sign-corrected mean leg of a pure tripod command
    with pytest.raises(HomeoError, match="needs a 2 × 2 unit"):
        wiring_matrices("virtual_leg", 12, 12)
    with pytest.raises(HomeoError, match="12 inputs x and 12 outputs"):
        wiring_matrices("direct", 2, 2)


def test_control_interval_must_be_a_multiple_of_dt():
    hexapod = Hexapod()
    try:
        with pytest.raises(HomeoError, match="whole multiple"):
            Master(HexapodWorld(hexapod), [], 0.015)
    finally:
        hexapod.close()
