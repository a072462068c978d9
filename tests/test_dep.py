"""The DEP rule (homeo.dep) against computations that do not use its code: a hand-worked 1-D case,
the closed form of the exponential average the rule computes, and the normalisation's definition."""

import numpy as np
import pytest

from homeo.dep import DEP, model_update, normalise
from homeo.errors import HomeoError


def test_a_hand_worked_one_dimensional_case():
    # n = m = 1, θ = 1, u = 0.5, κ = 2, global norm (|C̃| → κ·sign C̃), no bias, A = 1.
    # x: 0, 1, 3, 4. Learning starts at k = 2 (ẋ_2 = 2, ẋ_1 = 1): C̃ = 0 + 0.5·(2·1 − 0) = 1 → C = 2.
    # k = 3: ẋ_3 = 1, ẋ_2 = 2: C̃ = 1 + 0.5·(1·2 − 1) = 1.5 → C = 2 again; y = tanh(2·4).
    dep = DEP(1, 1, urate=0.5, kappa=2.0, timedist=1)
    ys = [dep.step(np.array([v]))[0] for v in (0.0, 1.0, 3.0, 4.0)]
    assert dep.C_tilde[0, 0] == pytest.approx(1.5, abs=1e-15)
    assert dep.C[0, 0] == pytest.approx(2.0, rel=1e-12)
    assert ys[:2] == [0.0, 0.0]  # C̃₀ = 0: no feedback before the first update
    assert ys[2] == pytest.approx(np.tanh(2.0 * 3.0), rel=1e-12)
    assert ys[3] == pytest.approx(np.tanh(2.0 * 4.0), rel=1e-12)


def test_a_negative_velocity_correlation_gives_negative_feedback():
    # x alternates: ẋ_t = −ẋ_{t−1}, so C̃ < 0 (period-2 motion is anti-correlated, θ = 1)
    dep = DEP(1, 1, urate=0.2, kappa=1.5)
    for k in range(20):
        dep.step(np.array([0.1 * (-1) ** k]))
    assert dep.C_tilde[0, 0] < 0 and dep.C[0, 0] == pytest.approx(-1.5, rel=1e-9)


@pytest.mark.parametrize("theta", [1, 2, 4])
def test_the_recursion_is_the_exponentially_weighted_sum_of_velocity_products(theta):
    rng = np.random.default_rng(3)
    n, m, u, T = 5, 4, 0.07, 60
    xs = rng.uniform(-1, 1, size=(T, n))
    dep = DEP(n, m, urate=u, kappa=1.3, timedist=theta, norm=0)
    for x in xs:
        dep.step(x)
    # the closed form, from the sensor sequence alone (A = I: M ẋ = the first m components of ẋ)
    dx = np.diff(xs, axis=0)  # dx[j] = x_{j+1} − x_j
    starts = range(theta + 1, T)  # steps t at which the rule updated
    expected = np.zeros((m, n))
    for t in starts:
        expected = (1 - u) * expected + u * np.outer(dx[t - 1][:m], dx[t - theta - 1])
    weights_form = sum(
        u * (1 - u) ** (T - 1 - t) * np.outer(dx[t - 1][:m], dx[t - theta - 1]) for t in starts
    )
    np.testing.assert_allclose(expected, weights_form, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dep.C_tilde, weights_form, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("per_motor", [False, True])
def test_the_acting_matrix_is_normalised_and_drives_tanh(per_motor):
    rng = np.random.default_rng(5)
    n, m, kappa = 6, 3, 1.7
    dep = DEP(n, m, kappa=kappa, norm=int(per_motor), urate=0.3)
    for _ in range(10):
        x = rng.uniform(-1, 1, n)
        y = dep.step(x)
    CA = dep.C @ dep.A
    if per_motor:
        np.testing.assert_allclose(np.linalg.norm(CA, axis=1), kappa, rtol=1e-9)  # reg 1e-12 in the norm
    else:
        assert np.linalg.norm(CA) == pytest.approx(kappa, rel=1e-9)
    np.testing.assert_allclose(y, np.tanh(dep.C @ x + dep.h), rtol=1e-14)
    # from the definition: with A = I (n × m), C̃A is C̃'s first m columns
    C_tilde = dep.C_tilde
    part = C_tilde[:, :m]
    ref = (
        kappa * C_tilde / (np.linalg.norm(part, axis=1, keepdims=True) if per_motor else np.linalg.norm(part))
    )
    np.testing.assert_allclose(normalise(C_tilde, np.eye(n, m), kappa, per_motor), ref, rtol=1e-9)


def test_the_bias_law_pushes_the_mean_command_to_zero():
    dep = DEP(2, 2, eps_h=0.5)
    dep.C_tilde[:] = 0.0
    for _ in range(40):
        y = dep.step(np.array([0.3, -0.2]))
    # with C = 0 (no velocity: C̃ decays to 0), y = tanh(h) and h ← h − clip(0.5 y) − 0.001 h stays 0
    np.testing.assert_allclose(y, 0.0, atol=1e-12)
    dep.h[:] = [0.4, -0.4]
    y_prev = dep.step(np.array([0.3, -0.2]))  # y = tanh(h) with the bias just set
    h_before = dep.h.copy()
    dep.step(np.array([0.3, -0.2]))
    expected = h_before - np.clip(0.5 * y_prev, -0.05, 0.05) - 0.001 * h_before
    np.testing.assert_allclose(dep.h, expected, rtol=1e-12)


def test_the_inverse_model_lms_converges_to_a_linear_inverse():
    # ẏ = M* ẋ with M* known: repeated LMS steps drive Aᵀ towards M*
    rng = np.random.default_rng(7)
    M_star = np.array([[0.8, 0.3], [-0.2, 1.1]])
    A = np.eye(2)
    for _ in range(3000):
        dx = rng.normal(size=2) * 0.5
        A = model_update(A, dx, M_star @ dx, 0.05)
    np.testing.assert_allclose(A.T, M_star, atol=1e-6)


def test_state_round_trip_continues_bit_identically():
    rng = np.random.default_rng(9)
    xs = rng.uniform(-1, 1, size=(40, 4))
    a = DEP(4, 4, eps_A=0.01, eps_h=0.1, timedist=2)
    for x in xs[:20]:
        a.step(x)
    b = DEP(4, 4, eps_A=0.01, eps_h=0.1, timedist=2)
    b.set_state(a.get_state())
    for x in xs[20:]:
        assert np.array_equal(a.step(x), b.step(x))
    assert np.array_equal(a.C, b.C) and np.array_equal(a.A, b.A)


def test_bad_parameters_are_one_line_errors():
    with pytest.raises(HomeoError) as e:
        DEP(12, 12, kappa=-1.0)
    assert "kappa" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(HomeoError, match="unknown parameter 'kapa'"):
        DEP(12, 12, kapa=1.0)
    with pytest.raises(HomeoError, match="expected an integer"):
        DEP(12, 12, timedist=1.5)
