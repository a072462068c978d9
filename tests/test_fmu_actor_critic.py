"""The ActorCritic unit against the numpy controller, step for step, through pre-training, the
switch (the phase parameter set from 0 to 1; the flipped commands negated or reflected, against V
or the pre-training advantage) and RL; FMI 2.0 and 3.0; its FMU state."""

import math
import shutil

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from homeo.actor_critic import ActorCritic, propagate
from homeo.fmu.build import DIST
from homeo.fmu.session import Session

STEPS = 1500


pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def path(version):
    return DIST / f"fmi{version}" / "ActorCritic2.fmu"


def rel_err(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b))))


def inputs(steps, seed=0):
    """A wandering 2-D state, a reward that changes sign (the first sensor) and a rotating driver."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * 0.01
    x = np.stack([0.8 * np.sin(1.7 * t), 0.8 * np.cos(1.1 * t + 0.3)], axis=1) + 0.05 * rng.standard_normal(
        (steps, 2)
    )
    M = np.array([[1.2, -0.7], [0.7, 1.15]])
    y_drv = np.tanh(x @ M.T)
    y_prev = np.vstack([np.zeros(2), y_drv[:-1]])
    return x, x[:, 0].copy(), y_prev


CASES = {
    "prototype": dict(width=1.0, seed=12345),
    "doya": dict(kappa=0.1, schedule=1, output=1, u_max=2.0, propagate_mode=1, tau_n=1.0, seed=7),
    "ramp": dict(
        width=1.0, seed=3, switch_ramp=5.0, switch_gain=1.3
    ),  # the probe ramps in over 5 of the 15 s of RL
    "visited": dict(width=1.0, seed=11, propagate_mode=2),  # V against its mean over visited states
    # the opposite motion: the flipped commands reflected about their centres (propagate_opposite 1)
    "reflect": dict(width=1.0, seed=11, propagate_mode=2, propagate_opposite=1),
    # the advantage along the pre-training trajectory (propagate_mode 3), negated or reflected
    "advantage": dict(width=1.0, seed=11, propagate_mode=3, advantage_tau=5.0),
    "advantage_reflect": dict(kappa=0.1, output=1, u_max=2.0, propagate_mode=3, propagate_opposite=1, seed=7),
    "reflect_doya": dict(
        kappa=0.1, schedule=1, output=1, u_max=2.0, propagate_mode=1, propagate_opposite=1, tau_n=1.0, seed=7
    ),
}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_unit_equals_numpy_through_pretraining_switch_and_rl(version, case):
    params = CASES[case]
    x, r, y_prev = inputs(2 * STEPS)
    ctrl = ActorCritic(2, 2, phase=0, **params)
    unit = Session(path(version), params={"phase": 0, **params})
    np.testing.assert_array_equal(unit.get("W_A").reshape(2, -1), ctrl.W_A)  # same SplitMix64 draws
    worst = 0.0
    for k in range(2 * STEPS):
        if k == STEPS:
            ctrl.set_param("phase", 1)
            unit.set("phase", 1)
            p = ctrl.params
            propagated, mask = propagate(
                ctrl.W_A,
                ctrl.w_V,
                ctrl.net,
                p["propagate_mode"],
                ctrl.visits,
                p["propagate_opposite"],
                p["u_max"],
                p["output"],
                ctrl.advantage,
            )
            assert rel_err(unit.get("advantage"), ctrl.advantage) <= 1e-13  # what the switch reads
        unit.set("r", r[k])
        unit.set("y_teacher", y_prev[k])
        worst = max(worst, rel_err(unit.step(x[k]), ctrl.step(x[k], y_prev[k], r[k])))
        if k == STEPS:  # the switch step's actor update credits no probe: W_A is the propagated actor
            expected = ctrl.params["switch_gain"] * propagated
            assert rel_err(unit.get("W_A").reshape(2, -1), expected) <= 1e-13
            assert np.array_equal(ctrl.W_A, expected) and 0 < mask.sum() < 49
            if p["propagate_mode"] == 3:  # the unit flipped where its own advantage is negative
                assert np.array_equal(mask, ctrl.advantage < 0) and unit.get("flipped") == mask.sum()
    assert worst <= 1e-13  # measured: ~1.5e-15 (rounding; the noise itself is bit-identical)
    for name, ours in ctrl.inspect().items():
        assert rel_err(np.reshape(unit.get(name), np.shape(ours)), ours) <= 1e-13, name
    assert unit.get("flipped") == ctrl.flipped and 0 < ctrl.flipped < 49  # the propagation acted
    np.testing.assert_array_equal(unit.get("n"), ctrl.noise)  # the probe noise is bit-identical
    assert np.max(np.abs(ctrl.w_V)) > 0.05 and ctrl.switched_at == STEPS  # it learned, it switched
    assert (ctrl.advantage < 0).any() and (ctrl.advantage > 0).any()  # pre-training left both signs
    unit.close()


def test_fmu_state_round_trip_continues_exactly():
    x, r, y_prev = inputs(600, seed=1)
    unit = Session(path(2), params={"phase": 1, "kappa": 0.1})
    for k in range(300):
        unit.set("r", r[k])
        unit.step(x[k])
    state = unit.fmu.getFMUState()
    k0 = unit.k

    def rest():
        out = []
        for k in range(300, 600):
            unit.set("r", r[k])
            out.append(unit.step(x[k]))
        return np.array(out)

    first = rest()
    unit.fmu.setFMUState(state)
    unit.k = k0
    second = rest()
    np.testing.assert_array_equal(first, second)
    unit.fmu.freeFMUState(state)
    unit.close()


def test_unit_refuses_inconsistent_kappa():
    unit = Session(path(3), params={"kappa": 0.5, "tau": 0.2})
    with pytest.raises(FMICallException):
        unit.step([0.0, 0.0])
    assert any("kappa" in text for _, _, text in unit.messages)
    assert math.isfinite(unit.get("V"))


@pytest.mark.parametrize(
    "name, value", [("propagate_opposite", 2), ("propagate_mode", 4), ("advantage_tau", 0.0)]
)
def test_unit_refuses_switch_settings_out_of_range(name, value):
    unit = Session(path(2))
    with pytest.raises(FMICallException):
        unit.set(name, value)
    assert any(name in text for _, _, text in unit.messages), unit.messages
    unit.fmu.freeInstance()  # in the error state: free only
    shutil.rmtree(unit.unzipdir, ignore_errors=True)
