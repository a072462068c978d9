"""The Sox rule (homeo.sox) against independent computations: CasADi's automatic gradient and
central finite differences of the sensor-space time-loop error E_λ, its reduction to the
motor-space rule, one learning step written out, state round trips, argument checks, and a smoke run
on the hexapod."""

import numpy as np
import pytest

from homeo import homeokinetic as hk
from homeo import sox
from homeo.errors import HomeoError
from homeo.gradcheck import relative_error
from homeo.sox import PARAMS, Sox
from homeo.symbolic import sox as sym

SHAPES = [(4, 4), (12, 12), (5, 3), (3, 5)]


def draw(n, m, rng, S_scale=0.2):
    """C = I + 0.3·N, A = I + 0.3·N, S = S_scale·N, small h, x, ξ; redrawn until L is well
    conditioned (cond ≤ 50)."""
    while True:
        C = np.eye(m, n) + 0.3 * rng.standard_normal((m, n))
        A = np.eye(n, m) + 0.3 * rng.standard_normal((n, m))
        S = S_scale * rng.standard_normal((n, n))
        h = 0.2 * rng.standard_normal(m)
        x = 0.5 * rng.standard_normal(n) / np.sqrt(n)
        if np.linalg.cond(sox.loop_response(C, h, A, S, x)) <= 50.0:
            return C, h, A, S, x, 0.1 * rng.standard_normal(n)


def casadi_update(f, *args):
    dC, dh = f(*args)
    return dC.full(), dh.full().ravel()


def plain_error(C, h, A, S, x, xi, lam, z_clip):
    """E_λ written out again from the definitions, for the finite differences."""
    gp = 1.0 - np.tanh(np.clip(C @ x + h, -z_clip, z_clip)) ** 2
    L = A @ np.diag(gp) @ C + S
    v = L.T @ np.linalg.inv(L @ L.T + lam * np.eye(len(x))) @ xi
    return v @ v


def central_differences(f, v, step=1e-4):
    """−½ ∂f/∂v by the stencil (−f₂ + 8f₁ − 8f₋₁ + f₋₂)/(12 step), entry by entry."""
    out = np.zeros_like(v)
    for i in np.ndindex(v.shape):
        e = np.zeros_like(v)
        e[i] = step
        out[i] = -0.5 * (-f(v + 2 * e) + 8 * f(v + e) - 8 * f(v - e) + f(v - 2 * e)) / (12 * step)
    return out


def saturate_some(C, h, x, z_clip):
    """h with the first two units beyond ±z_clip (and the others well inside)."""
    h = h.copy()
    z = C @ x + h
    h[0] += 1.5 * z_clip - z[0]
    h[1] += -1.5 * z_clip - z[1]
    return h


@pytest.mark.parametrize("n,m", SHAPES)
@pytest.mark.parametrize("lam", [0.0, 1e-3, 0.1])
def test_closed_form_is_minus_half_casadi_gradient(n, m, lam):
    rng = np.random.default_rng(10 * n + m)
    f = sym.exact_update(n, m)
    for _ in range(3):
        args = draw(n, m, rng)
        ours = sox.exact_update(*args, lam)
        auto = casadi_update(f, *args, lam)
        for a, b in zip(ours, auto):
            np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("n,m", SHAPES)
def test_z_clip_keeps_the_exact_gradient_of_the_clipped_error(n, m):
    C, h, A, S, x, xi = draw(n, m, np.random.default_rng(n + 7 * m))
    z_clip = 1.0
    h = saturate_some(C, h, x, z_clip)
    ours = sox.exact_update(C, h, A, S, x, xi, 1e-3, z_clip)
    auto = casadi_update(sym.exact_update(n, m, clipped=True), C, h, A, S, x, xi, 1e-3, z_clip)
    for a, b in zip(ours, auto):
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-12 * np.abs(b).max())
    dh = ours[1]
    assert dh[0] == 0.0 and dh[1] == 0.0 and np.all(dh[2:] != 0.0)
    # the clip matters: without it the gradient is a different one
    assert relative_error(sox.exact_update(C, h, A, S, x, xi, 1e-3), ours) > 1e-3


@pytest.mark.parametrize("n,m", SHAPES)
@pytest.mark.parametrize("lam,z_clip", [(1e-3, np.inf), (0.1, np.inf), (1e-3, 1.0)])
def test_closed_form_matches_finite_differences(n, m, lam, z_clip):
    C, h, A, S, x, xi = draw(n, m, np.random.default_rng(3 * n + m))
    if np.isfinite(z_clip):
        h = saturate_some(C, h, x, z_clip)
    ours = sox.exact_update(C, h, A, S, x, xi, lam, z_clip)
    fd_C = central_differences(lambda w: plain_error(w, h, A, S, x, xi, lam, z_clip), C)
    fd_h = central_differences(lambda w: plain_error(C, w, A, S, x, xi, lam, z_clip), h)
    assert relative_error(ours, (fd_C, fd_h)) < 1e-7


@pytest.mark.parametrize("n,m", [(5, 3), (12, 12)])
def test_time_loop_error_agrees_with_casadi_and_the_definition(n, m):
    C, h, A, S, x, xi = draw(n, m, np.random.default_rng(4))
    for lam in (0.0, 1e-2):
        E = sox.time_loop_error(C, h, A, S, x, xi, lam)
        assert E == pytest.approx(float(sym.time_loop_error(n, m)(C, h, A, S, x, xi, lam)), rel=1e-10)
        assert E == pytest.approx(plain_error(C, h, A, S, x, xi, lam, np.inf), rel=1e-10)
    assert sox.time_loop_error(C, h, A, S, x, xi, 1e-3, 0.5) == pytest.approx(
        float(sym.time_loop_error(n, m, clipped=True)(C, h, A, S, x, xi, 1e-3, 0.5)), rel=1e-10
    )


def test_sx_and_mx_derivations_agree():
    n, m = 5, 3
    args = draw(n, m, np.random.default_rng(8))
    a = casadi_update(sym.exact_update(n, m, "MX"), *args, 1e-3)
    b = casadi_update(sym.exact_update(n, m, "SX"), *args, 1e-3)
    assert relative_error(a, b) < 1e-12


@pytest.mark.parametrize("n", [2, 6, 12])
def test_without_the_sensor_term_the_error_is_that_of_the_plain_model(n):
    """S = 0, λ = 0: E = ‖(A G′ C)⁻¹ξ‖², written out with explicit inverses."""
    C, h, A, _, x, xi = draw(n, n, np.random.default_rng(n), S_scale=0.0)
    gp = 1.0 - np.tanh(C @ x + h) ** 2
    expected = np.linalg.inv(A @ np.diag(gp) @ C) @ xi
    E = sox.time_loop_error(C, h, A, np.zeros((n, n)), x, xi)
    assert E == pytest.approx(expected @ expected, rel=1e-10)


@pytest.mark.parametrize("n", [2, 6, 12])
def test_with_an_orthogonal_model_it_is_the_motor_space_rule(n):
    """S = 0, n = m, λ = 0, A orthogonal: ν = (CA)⁻¹(Aᵀξ ⊘ g′) = Aᵀv, so E_sensor = E_motor and the
    two rules give the same update (η = A⁻¹ξ = Aᵀξ held fixed is ξ held fixed)."""
    rng = np.random.default_rng(20 + n)
    C, h, _, _, x, xi = draw(n, n, rng, S_scale=0.0)
    A, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros((n, n))
    eta = A.T @ xi
    assert sox.time_loop_error(C, h, A, S, x, xi) == pytest.approx(
        hk.time_loop_error(C, h, A, x, eta), rel=1e-10
    )
    ours = sox.exact_update(C, h, A, S, x, xi, 0.0)
    assert relative_error(ours, hk.closed_form_update(C, h, A, x, eta)) < 1e-10
    # for a general A the errors differ: E_sensor = ‖Aν‖² ≠ ‖ν‖²
    A2 = A + 0.3 * rng.standard_normal((n, n))
    E_motor = hk.time_loop_error(C, h, A2, x, np.linalg.solve(A2, xi))
    assert abs(sox.time_loop_error(C, h, A2, S, x, xi) / E_motor - 1.0) > 1e-3


def test_one_step_applies_the_update_with_clips_and_the_lms_model():
    n, m = 5, 3
    rng = np.random.default_rng(1)
    params = dict(eps_C=0.5, eps_A=0.2, eps_S=0.3, xi_clip=0.05, dC_clip=0.002, dh_clip=0.004, dA_clip=0.01)
    ctrl = Sox(n, m, C_init_noise=0.2, seed=4, **params)
    for _ in range(5):
        ctrl.step(0.5 * rng.standard_normal(n))
    s = ctrl.get_state()
    p = ctrl.params
    x = 0.5 * rng.standard_normal(n)
    y = ctrl.step(x)

    xi = x - (s["A"] @ s["y_prev"] + s["S"] @ s["x_prev"] + s["b"])
    assert np.any(np.abs(xi) > p["xi_clip"])  # the ξ clip is active
    dC, dh = sox.exact_update(
        s["C"], s["h"], s["A"], s["S"], s["x_prev"], np.clip(xi, -0.05, 0.05), p["lam"], p["z_clip"]
    )
    expected = {
        "C": s["C"] + np.clip(0.5 * dC, -0.002, 0.002),
        "h": s["h"] + np.clip(0.5 * dh, -0.004, 0.004),
        "A": s["A"] + np.clip(0.2 * np.outer(xi, s["y_prev"]), -0.01, 0.01),
        "S": s["S"] + np.clip(0.3 * np.outer(xi, s["x_prev"]), -0.01, 0.01),
        "b": s["b"] + np.clip(0.2 * xi, -0.01, 0.01),
    }
    for name, value in ctrl.inspect().items():
        np.testing.assert_allclose(value, expected[name], rtol=1e-14, atol=1e-15, err_msg=name)
    np.testing.assert_allclose(y, np.tanh(expected["C"] @ x + expected["h"]), rtol=1e-14)
    np.testing.assert_array_equal(ctrl.x_prev, x)
    np.testing.assert_array_equal(ctrl.y_prev, y)


def test_initial_state_and_first_step():
    ctrl = Sox(4, 3, C_init=1.2)
    np.testing.assert_array_equal(ctrl.C, 1.2 * np.eye(3, 4))
    np.testing.assert_array_equal(ctrl.A, np.eye(4, 3))
    for name in ("h", "S", "b"):
        assert not np.any(getattr(ctrl, name))
    x = np.array([0.1, -0.2, 0.3, 0.0])
    y = ctrl.step(x)  # k = 0: no triple yet, no learning
    np.testing.assert_array_equal(y, np.tanh(1.2 * np.eye(3, 4) @ x))
    np.testing.assert_array_equal(ctrl.C, 1.2 * np.eye(3, 4))


def test_without_eps_S_the_sensor_term_stays_zero():
    ctrl = Sox(3, 3, eps_S=0.0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        ctrl.step(0.5 * rng.standard_normal(3))
    assert not np.any(ctrl.S)
    assert not np.array_equal(ctrl.A, np.eye(3)) and not np.array_equal(ctrl.C, np.eye(3))


def test_step_no_learning_leaves_matrices_alone():
    ctrl = Sox(3, 2)
    ctrl.step(np.array([0.1, 0.2, 0.3]))
    before = ctrl.inspect()
    x = np.array([0.3, -0.2, 0.1])
    np.testing.assert_array_equal(ctrl.step_no_learning(x), np.tanh(before["C"] @ x + before["h"]))
    for name, value in ctrl.inspect().items():
        assert np.array_equal(value, before[name])


def test_state_round_trip_gives_identical_future_outputs():
    rng = np.random.default_rng(0)
    xs = 0.5 * rng.standard_normal((300, 6))
    a = Sox(6, 4, C_init_noise=0.1, seed=2)
    for x in xs[:150]:
        a.step(x)
    saved = a.get_state()
    first = np.array([a.step(x) for x in xs[150:]])
    a.set_state(saved)
    second = np.array([a.step(x) for x in xs[150:]])
    b = Sox(6, 4)
    b.set_state(saved)
    third = np.array([b.step(x) for x in xs[150:]])
    assert np.array_equal(first, second) and np.array_equal(first, third)
    saved["C"][0, 0] = 99.0  # get_state hands out copies
    assert a.C[0, 0] != 99.0


def test_same_seed_same_C0_and_seed_matters():
    a, b = Sox(4, 4, C_init_noise=0.1, seed=5), Sox(4, 4, C_init_noise=0.1, seed=5)
    c = Sox(4, 4, C_init_noise=0.1, seed=6)
    assert np.array_equal(a.C, b.C) and not np.array_equal(a.C, c.C)
    assert np.array_equal(a.C, hk.Homeokinetic(4, 4, C_init_noise=0.1, seed=5).C)


def one_line_error(call):
    with pytest.raises(HomeoError) as e:
        call()
    assert "\n" not in str(e.value)
    return str(e.value)


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: Sox(4, 3).step(np.zeros(3)), "x: expected shape (4,), got (3,)"),
        (lambda: Sox(4, 3).step([0.0, np.nan, 0.0, 0.0]), "x: expected finite values"),
        (lambda: Sox(4, 3).set_state({**Sox(4, 3).get_state(), "S": np.zeros((3, 3))}), "state['S']"),
        (
            lambda: sox.exact_update(
                np.eye(3, 4), np.zeros(3), np.eye(4, 3), np.eye(3), np.zeros(4), np.zeros(4), 0.1
            ),
            "S: expected shape (4, 4), got (3, 3)",
        ),  # fmt: skip
        (
            lambda: sox.time_loop_error(
                np.eye(3, 4), np.zeros(3), np.eye(4, 3), np.eye(4), np.zeros(4), np.zeros(3)
            ),
            "xi: expected shape (4,)",
        ),  # fmt: skip
        (lambda: sox.exact_update(np.zeros(3), 0, 0, 0, 0, 0, 0.1), "C: expected a 2-D array"),
        (lambda: Sox(0, 3), "Sox: expected n_sensors, n_motors ≥ 1"),
        (lambda: Sox(2, 2, epsC=0.1), "Sox: unknown parameter 'epsC'"),
        (lambda: Sox(2, 2, eps_S=-0.1), "Sox parameter eps_S"),
        (lambda: Sox(2, 2, learning=0.5), "learning: expected an integer"),
        (lambda: Sox(2, 2).set_param("seed", 3), "only used at construction"),
        (lambda: Sox(2, 2).set_param("xi_clp", 3), "unknown parameter 'xi_clp'"),
    ],
)
def test_bad_arguments_are_one_line_errors_naming_the_culprit(call, message):
    assert message in one_line_error(call)


def test_every_parameter_is_described_and_bounded():
    for p in PARAMS:
        assert p.description and p.low <= p.default <= p.high


def test_registered_as_a_numpy_only_rule():
    from sim.backends import RULES

    assert RULES["sox"] == (Sox, {})


def test_smoke_run_on_the_hexapod_moves_the_joints():
    from sim.rollout import rollout

    ctrl = Sox(12, 12)
    rec = rollout(ctrl, 20.0, 0, noise=0.05, reward="heading")
    for a in (rec.x, rec.y, rec.r, rec.trunk, *ctrl.inspect().values()):
        assert np.all(np.isfinite(a))
    half = len(rec.t) // 2
    assert np.std(rec.x[half:]) > 0.05
