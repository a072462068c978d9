"""The numpy controller: its step against the CasADi step function, state round trips,
determinism, argument checks, and a long closed-loop run on the lag plant."""

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.homeokinetic import PARAMS, Homeokinetic
from homeo.symbolic import homeokinetic as sym
from sim.lag_plant import LagPlant, close_loop


def casadi_step(f, state, params, x, gate):
    out = f(
        state["C"],
        state["c"],
        state["D"],
        state["d"],
        state["x_prev"],
        state["y_prev"],
        x,
        *[params[k] for k in sym.STEP_PARAMS],
        gate,
    )
    C, c, D, d, y = (v.full() for v in out)
    return C, c.ravel(), D, d.ravel(), y.ravel()


@pytest.mark.parametrize("n,m", [(12, 12), (2, 2), (5, 3)])
def test_numpy_step_equals_casadi_step_function(n, m):
    rng = np.random.default_rng(n + m)
    ctrl = Homeokinetic(n, m, C_init_noise=0.1, seed=3)
    f = sym.controller_step(n, m)
    worst = 0.0
    for k in range(200):
        x = 0.6 * np.tanh(rng.standard_normal(n))
        before = ctrl.get_state()
        y = ctrl.step(x)
        C, c, D, d, y_cas = casadi_step(f, before, ctrl.params, x, 1.0 if k >= 1 else 0.0)
        for ours, theirs in ((ctrl.C, C), (ctrl.c, c), (ctrl.D, D), (ctrl.d, d), (y, y_cas)):
            worst = max(worst, np.max(np.abs(ours - theirs)) / max(1.0, np.max(np.abs(theirs))))
    assert worst < 1e-12


def test_state_round_trip_is_exact():
    rng = np.random.default_rng(0)
    xs = 0.5 * rng.standard_normal((400, 6))
    a = Homeokinetic(6, 6)
    for x in xs[:200]:
        a.step(x)
    saved = a.get_state()
    first = np.array([a.step(x) for x in xs[200:]])
    a.set_state(saved)
    second = np.array([a.step(x) for x in xs[200:]])
    assert np.array_equal(first, second)
    b = Homeokinetic(6, 6)
    b.set_state(saved)
    third = np.array([b.step(x) for x in xs[200:]])
    assert np.array_equal(first, third)


def test_same_seed_same_result_and_seed_matters():
    a = Homeokinetic(4, 4, C_init_noise=0.1, seed=5)
    b = Homeokinetic(4, 4, C_init_noise=0.1, seed=5)
    c = Homeokinetic(4, 4, C_init_noise=0.1, seed=6)
    assert np.array_equal(a.C, b.C)
    assert not np.array_equal(a.C, c.C)
    assert np.max(np.abs(a.C - np.eye(4))) <= 0.1


def test_step_no_learning_leaves_matrices_alone():
    ctrl = Homeokinetic(3, 3)
    ctrl.step(np.array([0.1, 0.2, 0.3]))
    before = ctrl.inspect()
    y = ctrl.step_no_learning(np.array([0.3, -0.2, 0.1]))
    np.testing.assert_array_equal(y, np.tanh(before["C"] @ [0.3, -0.2, 0.1] + before["c"]))
    for k, v in ctrl.inspect().items():
        assert np.array_equal(v, before[k])


def test_learning_changes_matrices():
    ctrl = Homeokinetic(3, 3)
    for x in ([0.1, 0.2, 0.3], [0.2, -0.1, 0.0], [0.0, 0.3, -0.2]):
        ctrl.step(np.array(x))
    assert not np.array_equal(ctrl.C, np.eye(3))
    assert not np.array_equal(ctrl.D, np.eye(3))


def test_long_closed_loop_stays_finite_and_bounded():
    """10⁵ steps on the 2-joint lag plant with sensor noise: no NaN/Inf, C bounded, and the
    controller has left the rest state (C grew from C₀ = I)."""
    ctrl = Homeokinetic(2, 2)
    xs, ys, Cs = close_loop(ctrl, LagPlant(n=2, seed=1), 100_000)
    assert np.all(np.isfinite(Cs)) and np.all(np.isfinite(ys))
    assert np.max(np.abs(Cs)) < 5.0
    assert np.mean(np.diag(ctrl.C)) > 1.05
    assert np.std(ys[-10_000:]) > 0.2


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda c: c.step(np.zeros(3)), "x: expected shape (4,), got (3,)"),
        (lambda c: c.step([0.0, np.nan, 0.0, 0.0]), "x: expected finite values"),
        (
            lambda c: c.set_state({**c.get_state(), "C": np.zeros((2, 2))}),
            "state['C']: expected shape (4, 4)",
        ),
    ],
)
def test_bad_arguments_name_the_argument(call, message):
    with pytest.raises(
        HomeoError,
        match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]"),
    ):
        call(Homeokinetic(4, 4))


def test_bad_parameters_name_the_parameter():
    with pytest.raises(HomeoError, match="eps_C"):
        Homeokinetic(2, 2, eps_C=-0.1)
    with pytest.raises(HomeoError, match="unknown parameter 'epsC'"):
        Homeokinetic(2, 2, epsC=0.1)
    with pytest.raises(HomeoError, match="learning: expected an integer"):
        Homeokinetic(2, 2, learning=0.5)


def test_bad_update_arguments():
    from homeo.homeokinetic import closed_form_update

    C, c, D, x, eta = np.eye(3, 2), np.zeros(3), np.eye(2, 3), np.zeros(2), np.zeros(3)
    with pytest.raises(HomeoError, match=r"D: expected shape \(2, 3\), got \(3, 2\)"):
        closed_form_update(C, c, D.T, x, eta)
    with pytest.raises(HomeoError, match=r"eta: expected finite"):
        closed_form_update(C, c, D, x, [0, np.inf, 0])


def test_every_parameter_is_described_and_bounded():
    for p in PARAMS:
        assert p.description and p.low <= p.default <= p.high
