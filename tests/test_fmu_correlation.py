"""The CorrelationLearner and LinearController units against the numpy rules (FMI 2.0 and 3.0,
driven through FMPy), their FMU state, γ tuned during a run, and the LinearController unit driving
the hexapod through the master."""

import numpy as np
import pytest

from homeo.correlation import CorrelationLearner
from homeo.fmu.build import DIST
from homeo.fmu.session import Session
from homeo.linear_controller import LinearController, designed_matrix, normalise
from sim.rollout import rollout
from sim.units import FmuUnit

pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def path(version, name):
    return DIST / f"fmi{version}" / f"{name}.fmu"


def signals(steps=1500, seed=0):
    """Correlated sensor/motor sequences with a reward of both signs (a rotating pattern + noise)."""
    rng = np.random.default_rng(seed)
    phase = 0.15 * np.arange(steps)[:, None] + np.linspace(0, np.pi, 12)[None, :]
    y = np.tanh(np.sin(phase) + 0.3 * rng.standard_normal((steps, 12)))
    x = np.clip(np.roll(y, 3, axis=0) + 0.05 * rng.standard_normal((steps, 12)), -1, 1)
    r = np.sin(0.01 * np.arange(steps)) + 0.3 * rng.standard_normal(steps)
    return x, y, r


OPTIONS = [
    dict(),
    dict(lag=10, tau_W=200.0, eps_W=1e-2),
    dict(lag=3, centre_reward=1, rectify=0, tau_W=50.0),
    dict(reward_weighted=0, eps_W=0.5),
    dict(lag=4, reward_window=25, tau_W=200.0, eps_W=1e-2),
    dict(centre_reward=2, rectify=0, reward_window=7, tau_W=300.0),
]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("options", OPTIONS)
def test_correlation_unit_equals_numpy(version, options):
    x, y, r = signals()
    unit = Session(path(version, "CorrelationLearner"), params=options)
    ours = CorrelationLearner(12, 12, **options)
    worst = 0.0
    for k in range(len(x)):
        unit.set("y", y[k])
        unit.set("r", r[k])
        unit.step(x[k])
        ours.step(x[k], y[k], r[k])
        assert unit.get("rho") == ours.rho
        if k % 100 == 0 or k == len(x) - 1:
            worst = max(
                worst,
                np.max(np.abs(unit.get("W_bar").reshape(12, 12) - ours.W_bar)),
                np.max(np.abs(unit.get("W").reshape(12, 12) - ours.W)),
                np.max(np.abs(unit.get("W_best").reshape(12, 12) - ours.W_best)),
            )
    assert worst <= 1e-13
    assert np.max(np.abs(ours.W)) > 0.05  # something was learned
    assert np.max(np.abs(ours.W_best)) > 0.0 or options.get("tau_W", 500.0) > len(x)
    unit.close()


@pytest.mark.parametrize("version", [2, 3])
def test_correlation_unit_state_round_trip(version):
    x, y, r = signals(600, seed=1)
    s = Session(
        path(version, "CorrelationLearner"),
        params={"lag": 5, "centre_reward": 1, "reward_window": 9, "tau_W": 100.0},
    )
    get, set_, free = (
        (s.fmu.getFMUstate, s.fmu.setFMUstate, s.fmu.freeFMUstate)
        if version == 2
        else (s.fmu.getFMUState, s.fmu.setFMUState, s.fmu.freeFMUState)
    )

    def run(lo, hi):
        for k in range(lo, hi):
            s.set("y", y[k])
            s.set("r", r[k])
            s.step(x[k])
        return np.concatenate([s.get("W_bar"), s.get("W_best")])

    run(0, 300)
    state = get()
    first = run(300, 600)
    set_(state)
    s.k = 300
    second = run(300, 600)
    free(state)
    np.testing.assert_array_equal(first, second)
    s.close()


@pytest.mark.parametrize("version", [2, 3])
def test_linear_controller_unit_equals_numpy_with_gamma_and_H_changed_during_the_run(version):
    rng = np.random.default_rng(2)
    P = normalise(designed_matrix(), 2.0)
    H1, H2 = rng.standard_normal((12, 12)), rng.standard_normal((12, 12))
    unit = Session(path(version, "LinearController"), params={"P": P, "H": H1, "gamma": 0.0})
    ours = LinearController(12, 12, P=P, H=H1, gamma=0.0)
    worst = 0.0
    for k in range(400):
        if k % 50 == 0:
            g = k / 400
            unit.set("gamma", g)
            ours.set_param("gamma", g)
        if k == 200:
            unit.set("H", H2)
            ours.set_matrices(H=H2)
        x = rng.uniform(-1, 1, 12)
        worst = max(worst, np.max(np.abs(unit.step(x) - ours.step(x))))
    assert worst <= 1e-15
    unit.close()


def test_linear_controller_unit_walks_the_hexapod_like_numpy():
    P = normalise(designed_matrix(0.8, 0.5), 2.0)
    params = {f"P[{i + 1},{j + 1}]": float(P[i, j]) for i in range(12) for j in range(12)}
    unit = FmuUnit("controller", path(2, "LinearController"), parameters={**params, "gamma": 0.0})
    try:
        fmu = rollout(unit, 20.0, 5)
    finally:
        unit.close()
    ours = rollout(LinearController(12, 12, P=P, gamma=0.0), 20.0, 5)
    assert fmu.mean_speed(5.0) > 0.5
    # Same loop, same noise: the first steps agree to rounding (C's and BLAS's sums differ in the
    # last bits, which contact dynamics then amplify into different start-ups of the same gait),
    # and both walk at the designed matrix's speed (1.1–1.25 m/s over these 15 s).
    np.testing.assert_allclose(fmu.x[:5], ours.x[:5], atol=1e-14)
    assert ours.mean_speed(5.0) > 0.8
    assert abs(fmu.mean_speed(5.0) - ours.mean_speed(5.0)) < 0.25
