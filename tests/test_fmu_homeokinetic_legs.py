"""The HomeokineticLegs unit against the numpy rule (homeo.homeokinetic_legs), its FMU state, a
tunable parameter changed during a run, and the sizes and values it refuses (FMI 2.0 and 3.0,
driven through FMPy)."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.fmu.session import Session
from homeo.homeokinetic_legs import HomeokineticLegs, block_diagonal
from homeo.units import homeokinetic_legs
from sim.backends import make_unit

N = 12
PARAMS = {"C_init_noise": 0.3, "seed": 11, "eps_C": 0.2}  # a nonzero seed: leg l draws from seed + l
STEPS = 400

pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def path(version, name="HomeokineticLegs"):
    return DIST / f"fmi{version}" / f"{name}.fmu"


def rel_err(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b)))


def random_inputs(steps, seed=0, noise=0.05):
    """A random sensor sequence: a slow pattern with independent noise on every joint. (With much
    more noise C grows past 3 and the loop amplifies rounding: numpy and the CasADi step, which
    order their operations differently, then part beyond 1e-12, as the Homeokinetic2 unit does.)"""
    rng = np.random.default_rng(seed)
    k = np.arange(steps)[:, None]
    return np.clip(0.5 * np.sin(0.05 * k + np.arange(N)) + noise * rng.standard_normal((steps, N)), -1, 1)


def off_block(a):
    """The entries of a 12 × 12 matrix off the legs' 2 × 2 diagonal blocks."""
    return a * (1 - block_diagonal([np.ones((2, 2))] * (N // 2)))


@pytest.mark.parametrize("version", [2, 3])
def test_unit_equals_numpy_rule(version):
    """C₀ is bit-identical (each leg's own SplitMix64 stream, seed + l); then 400 steps of a random
    input sequence: outputs every step and C, c, D, d along the way agree to 1e-12, the off-block
    entries of C and D stay exactly 0, and every leg learned."""
    xs = random_inputs(STEPS)
    unit = Session(path(version), params=PARAMS)
    ctrl = HomeokineticLegs(N, N, **PARAMS)
    C0 = ctrl.inspect()["C"]
    np.testing.assert_array_equal(unit.get("C").reshape(N, N), C0)
    np.testing.assert_array_equal(unit.get("D").reshape(N, N), np.eye(N))
    assert not np.allclose(C0[0:2, 0:2], C0[2:4, 2:4])  # the legs' perturbations differ
    worst = 0.0
    for k, x in enumerate(xs):
        worst = max(worst, rel_err(unit.step(x), ctrl.step(x)))
        if k % 100 == 99:
            for name, ours in ctrl.inspect().items():
                worst = max(worst, rel_err(unit.get(name).reshape(ours.shape), ours))
    assert worst <= 1e-12
    C, D = unit.get("C").reshape(N, N), unit.get("D").reshape(N, N)
    assert not off_block(C).any() and not off_block(D).any()
    learned = [np.max(np.abs(leg.C - C0[i : i + 2, i : i + 2])) for i, leg in zip(range(0, N, 2), ctrl.legs)]
    assert min(learned) > 0.05  # every leg learned: the comparison is not of a constant
    if version == 3:
        assert len(unit.x_refs) == 1 and unit.n_x == N  # one array variable, 12 elements
    unit.close()


@pytest.mark.parametrize("version", [2, 3])
def test_unit_is_six_homeokinetic2_units_bit_for_bit(version):
    """Leg l of the unit is the 2 × 2 Homeokinetic2 unit with seed + l on joints (2l, 2l + 1), to
    the last bit, also where strong learning makes the comparison with numpy sensitive to rounding."""
    xs = random_inputs(STEPS, seed=1, noise=0.2)
    unit = Session(path(version), params=PARAMS)
    legs = [
        Session(
            path(version, "Homeokinetic2"),
            params={**PARAMS, "seed": PARAMS["seed"] + leg},
            instance_name=f"leg{leg}",
        )
        for leg in range(N // 2)
    ]
    for x in xs:
        y = unit.step(x)
        np.testing.assert_array_equal(
            y, np.concatenate([s.step(x[2 * i : 2 * i + 2]) for i, s in enumerate(legs)])
        )
    C = unit.get("C").reshape(N, N)
    for i, s in enumerate(legs):
        np.testing.assert_array_equal(C[2 * i : 2 * i + 2, 2 * i : 2 * i + 2].ravel(), s.get("C"))
        s.close()
    unit.close()


def test_fmi2_and_fmi3_builds_agree_bit_for_bit():
    xs = random_inputs(300, seed=2)
    a, b = Session(path(2), params=PARAMS), Session(path(3), params=PARAMS)
    np.testing.assert_array_equal(np.array([a.step(x) for x in xs]), np.array([b.step(x) for x in xs]))
    np.testing.assert_array_equal(a.get("C"), b.get("C"))
    a.close()
    b.close()


@pytest.mark.parametrize("version", [2, 3])
def test_state_saved_mid_run_restores_bit_identically(version):
    xs = random_inputs(600, seed=3)
    s = Session(path(version), params=PARAMS)
    get, set_, free = (
        (s.fmu.getFMUstate, s.fmu.setFMUstate, s.fmu.freeFMUstate)
        if version == 2
        else (s.fmu.getFMUState, s.fmu.setFMUState, s.fmu.freeFMUState)
    )
    for x in xs[:300]:
        s.step(x)
    state = get()
    first = np.array([s.step(x) for x in xs[300:]])
    C_first = s.get("C")
    set_(state)
    s.k = 300
    second = np.array([s.step(x) for x in xs[300:]])
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(C_first, s.get("C"))
    free(state)
    s.close()


def test_tunable_parameter_changes_take_effect_and_learning_off_freezes():
    xs = random_inputs(200, seed=4)
    s = Session(path(2), params=PARAMS)
    ctrl = HomeokineticLegs(N, N, **PARAMS)
    for k, x in enumerate(xs):
        if k == 100:
            for name, value in (("eps_C", 0.05), ("learning", 0)):
                s.set(name, value)
                ctrl.set_param(name, value)
            C_frozen = s.get("C")
        assert rel_err(s.step(x), ctrl.step(x)) <= 1e-12
    np.testing.assert_array_equal(s.get("C"), C_frozen)
    s.close()


@pytest.mark.parametrize("version", [2, 3])
def test_a_bad_parameter_is_refused_with_the_homeokinetic_units_line(version):
    """The same one-line reason as the 12 × 12 Homeokinetic unit, which has the same parameters."""
    reasons = []
    for name in ("Homeokinetic", "HomeokineticLegs"):
        s = Session(path(version, name))
        with pytest.raises(FMICallException):
            s.set("eps_C", -0.1)
        reasons.append(s.messages[-1][2])
        s.fmu.freeInstance()  # in the error state: free only
    assert reasons[0] == reasons[1] and "eps_C = -0.1, expected a value in [0, 10]" in reasons[1]
    assert "\n" not in reasons[1]


def test_wrong_sizes_are_one_line_errors():
    with pytest.raises(HomeoError, match="homeokinetic_legs: no unit is built for 2 × 2; expected 12 × 12"):
        make_unit("homeokinetic_legs", 2, 2)
    for n, m in ((3, 3), (12, 10)):
        with pytest.raises(HomeoError, match="expected n = m, an even number ≥ 2"):
            homeokinetic_legs.declare("Bad", n, m)


def test_master_unit_reads_the_learned_locals_like_numpy():
    """Through the master's interface (sim.backends.make_unit): read_local('C') of the FMU is the
    numpy rule's block-diagonal C."""
    fmu, ref = (make_unit("homeokinetic_legs", N, N, PARAMS, b) for b in ("fmu", "numpy"))
    try:
        for k, x in enumerate(random_inputs(200, seed=5)):
            for unit in (fmu, ref):
                unit.set_inputs(x)
                unit.do_step(k * 0.01, 0.01)
        for name in ("C", "c", "D", "d"):
            assert rel_err(fmu.read_local(name), ref.read_local(name)) <= 1e-12, name
    finally:
        fmu.close()


@pytest.mark.parametrize("version", [2, 3])
def test_C_max_bounds_every_leg_as_numpy_does(version):
    """With C_max binding (below the C the legs would reach), the unit and the numpy rule clip the
    same entries after the same steps: 400 steps agree to 1e-12, and C reaches the bound exactly."""
    params = {**PARAMS, "C_max": 1.05}
    xs = random_inputs(STEPS)
    unit = Session(path(version), params=params)
    ctrl = HomeokineticLegs(N, N, **params)
    free = HomeokineticLegs(N, N, **PARAMS)
    worst = 0.0
    for x in xs:
        worst = max(worst, rel_err(unit.step(x), ctrl.step(x)))
        free.step(x)
    C = unit.get("C").reshape(N, N)
    assert worst <= 1e-12 and rel_err(C, ctrl.inspect()["C"]) <= 1e-12
    assert np.max(np.abs(C)) == 1.05 and np.max(np.abs(free.inspect()["C"])) > 1.05  # the bound binds
    unit.close()
