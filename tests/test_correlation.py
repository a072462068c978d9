"""The correlation learner (Eqs. 13–15) against independent computations, its options, its state,
and the closed-loop diagnostics on matrices whose answers are known."""

import numpy as np
import pytest

from homeo.correlation import (
    PARAMS,
    CorrelationLearner,
    correlation,
    leading_angle,
    leg_couplings,
    sign_agreement,
    sliding_average,
    spectral_radius,
    tripod_structure,
)
from homeo.errors import HomeoError
from homeo.linear_controller import (
    LinearController,
    closed_loop_matrix,
    designed_matrix,
    rotation,
    tripod_coupling,
)


def record(N=300, n=5, m=4, seed=0):
    rng = np.random.default_rng(seed)
    x = np.tanh(rng.standard_normal((N, n)))
    y = np.tanh(x[:, :m] @ rng.standard_normal((m, m)) + 0.3 * rng.standard_normal((N, m)))
    r = rng.standard_normal(N)
    return x, y, r


def pearson_block(x, y):
    """Rows sensors, columns motors of numpy's correlation matrix of [x, y]."""
    n = x.shape[1]
    return np.corrcoef(np.hstack([x, y]).T)[:n, n:]


def test_sliding_average_is_plain_mean_up_to_tau_then_exponential():
    a = np.arange(1.0, 11.0)
    avg = sliding_average(a, tau_W=4)
    np.testing.assert_allclose(avg[:4], np.cumsum(a[:4]) / np.arange(1, 5))
    expected = avg[3]
    for v in a[4:]:
        expected = 0.75 * expected + 0.25 * v
    assert avg[-1] == pytest.approx(expected, rel=1e-14)


def test_eq13_equals_numpy_corrcoef_when_tau_covers_the_window():
    x, y, _ = record()
    ours = correlation(x, y, tau_W=len(x))
    np.testing.assert_allclose(ours, pearson_block(x, y), rtol=0, atol=1e-12)
    learner = CorrelationLearner(5, 4, tau_W=len(x), reward_weighted=0, eps_W=1.0)
    for xk, yk in zip(x, y):
        learner.step(xk, yk, r=123.0)  # reward is ignored by Eq. 13
    np.testing.assert_allclose(learner.W, pearson_block(x, y), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(learner.W_bar, learner.W)  # ε_W = 1 copies W


def test_eq14_weighted_covariance_over_unweighted_spread():
    x, y, r = record(seed=1)
    rp = np.maximum(r, 0.0)
    xt, yt = x - x.mean(0), y - y.mean(0)
    expected = (rp[:, None, None] * xt[:, :, None] * yt[:, None, :]).mean(0) / np.outer(x.std(0), y.std(0))
    learner = CorrelationLearner(5, 4, tau_W=len(x))
    for xk, yk, rk in zip(x, y, r):
        learner.step(xk, yk, rk)
    np.testing.assert_allclose(learner.W, expected, atol=1e-12)
    np.testing.assert_allclose(correlation(x, y, len(x), rp), expected, atol=1e-12)
    assert np.max(np.abs(correlation(x, y, len(x), 10 * rp))) > 1.0  # not bounded by ±1, as printed


def test_rectification_negative_reward_contributes_nothing():
    x, y, r = record(seed=2)
    keep = r > 0
    # Eq. 14's numerator only sees the positive-reward samples, its spread all samples: compare the
    # learner on the full record with the numerator computed from the positive samples alone.
    learner = CorrelationLearner(5, 4, tau_W=len(x))
    for xk, yk, rk in zip(x, y, r):
        learner.step(xk, yk, rk)
    xt, yt = x - x.mean(0), y - y.mean(0)
    numerator = (r[keep, None, None] * xt[keep, :, None] * yt[keep, None, :]).sum(0) / len(x)
    np.testing.assert_allclose(learner.W, numerator / np.outer(x.std(0), y.std(0)), atol=1e-12)
    # Making the negative rewards more negative changes nothing; the signed option does change.
    rr = np.where(keep, r, 50 * r)
    other = CorrelationLearner(5, 4, tau_W=len(x))
    signed = CorrelationLearner(5, 4, tau_W=len(x), rectify=0)
    for xk, yk, rk in zip(x, y, rr):
        other.step(xk, yk, rk)
        signed.step(xk, yk, rk)
    np.testing.assert_array_equal(other.W, learner.W)
    assert np.max(np.abs(signed.W - learner.W)) > 0.1
    zero = CorrelationLearner(5, 4, tau_W=len(x))
    for xk, yk in zip(x, y):
        zero.step(xk, yk, -1.0)
    np.testing.assert_array_equal(zero.W, np.zeros((5, 4)))


def test_reward_one_gives_eq13_and_centring_removes_a_constant_reward():
    x, y, _ = record(seed=3)
    one = CorrelationLearner(5, 4, tau_W=50)
    eq13 = CorrelationLearner(5, 4, tau_W=50, reward_weighted=0)
    centred = CorrelationLearner(5, 4, tau_W=50, centre_reward=1)
    for xk, yk in zip(x, y):
        one.step(xk, yk, 1.0)
        eq13.step(xk, yk, 0.0)
        centred.step(xk, yk, 2.0)
    np.testing.assert_allclose(one.W, eq13.W, atol=1e-13)
    np.testing.assert_allclose(centred.W, 0.0, atol=1e-13)


def test_lag_pairs_x_t_minus_k_with_y_t():
    x, y, r = record(seed=4)
    k = 7
    learner = CorrelationLearner(5, 4, tau_W=len(x), lag=k)
    for xk, yk, rk in zip(x, y, r):
        learner.step(xk, yk, rk)
    assert learner.samples == len(x) - k
    expected = correlation(x[:-k], y[k:], len(x), np.maximum(r[k:], 0.0))
    np.testing.assert_allclose(learner.W, expected, atol=1e-12)


def test_eq15_smoothing_is_an_exponential_average_of_W():
    x, y, r = record(N=60, seed=5)
    eps = 0.05
    learner = CorrelationLearner(5, 4, tau_W=20, eps_W=eps)
    W_bar = np.zeros((5, 4))
    for xk, yk, rk in zip(x, y, r):
        learner.step(xk, yk, rk)
        W_bar = (1 - eps) * W_bar + eps * learner.W
    np.testing.assert_allclose(learner.W_bar, W_bar, atol=1e-14)


def test_state_round_trip_is_exact():
    x, y, r = record(N=400, seed=6)
    a = CorrelationLearner(5, 4, tau_W=30, lag=3, centre_reward=1, eps_W=0.01)
    for xk, yk, rk in zip(x[:200], y[:200], r[:200]):
        a.step(xk, yk, rk)
    saved = a.get_state()
    first = [a.step(xk, yk, rk) for xk, yk, rk in zip(x[200:], y[200:], r[200:])]
    b = CorrelationLearner(5, 4, lag=3)
    b.set_state(saved)
    second = [b.step(xk, yk, rk) for xk, yk, rk in zip(x[200:], y[200:], r[200:])]
    assert all(np.array_equal(u, v) for u, v in zip(first, second))
    assert np.array_equal(a.get_state()["moments"]["mrxy"], b.get_state()["moments"]["mrxy"])


def test_bad_input_names_the_culprit():
    with pytest.raises(HomeoError, match="tau_W"):
        CorrelationLearner(3, 3, tau_W=0)
    with pytest.raises(HomeoError, match="lag"):
        CorrelationLearner(3, 3).set_param("lag", 2)
    with pytest.raises(HomeoError, match="y: expected shape"):
        CorrelationLearner(3, 2).step(np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(HomeoError, match="zero"):
        closed_loop_matrix(np.zeros((4, 4)), 2.0)
    assert {p.name for p in PARAMS} >= {"tau_W", "eps_W", "lag", "centre_reward", "rectify"}


# ----------------------------------------------------------------------------------- diagnostics


def test_leading_angle_on_known_matrices():
    assert leading_angle(1.3 * rotation(0.7)) == pytest.approx(0.7, abs=1e-12)
    assert leading_angle(np.diag([0.5, 2.0, -1.0])) == pytest.approx(0.0, abs=1e-12)
    assert leading_angle(np.diag([0.5, -2.0])) == pytest.approx(np.pi, abs=1e-12)
    assert leading_angle(np.kron(np.eye(6), rotation(1.1))) == pytest.approx(1.1, abs=1e-12)
    # A symmetric matrix (a zero-lag correlation) has real eigenvalues only.
    A = np.random.default_rng(0).standard_normal((12, 12))
    assert leading_angle(A + A.T) in (0.0, pytest.approx(np.pi))


def test_designed_matrix_spectrum_and_tripod_structure():
    theta, c = 0.8, 0.5
    P = designed_matrix(theta, c)
    lam = np.linalg.eigvals(P)
    # T has eigenvalues 1 (once) and −1/5 (five times): P's are (1 + cλ_T) e^{±iθ}.
    np.testing.assert_allclose(np.sort(np.abs(lam)), np.sort([1 + c] * 2 + [1 - c / 5] * 10), atol=1e-12)
    assert spectral_radius(P) == pytest.approx(1 + c)
    assert leading_angle(P) == pytest.approx(theta)
    np.testing.assert_allclose(leg_couplings(P), np.eye(6) + c * tripod_coupling(), atol=1e-12)
    t = tripod_structure(P)
    assert t["is_tripod"] and t["agreement"] == 1.0
    assert t["same"] == pytest.approx(c / 5) and t["cross"] == pytest.approx(-c / 5)
    # Exchange the tripods' roles (negate the cross couplings' sign): no longer a tripod.
    flipped = tripod_structure(np.kron(np.eye(6) - c * tripod_coupling(), rotation(theta)))
    assert flipped["agreement"] == 0.0 and not flipped["is_tripod"]
    assert sign_agreement(P, P) == 1.0 and sign_agreement(-P, P) == 0.0


def test_linear_controller_blends_and_round_trips():
    rng = np.random.default_rng(1)
    P, H = designed_matrix(), rng.standard_normal((12, 12))
    x = rng.uniform(-1, 1, 12)
    ctrl = LinearController(12, 12, P=P, H=H, gamma=0.25)
    np.testing.assert_allclose(ctrl.step(x), np.tanh((0.75 * P + 0.25 * H) @ x), atol=1e-15)
    ctrl.set_param("gamma", 0.0)
    np.testing.assert_array_equal(ctrl.step(x), np.tanh(P @ x))
    other = LinearController(12, 12)
    other.set_state(ctrl.get_state())
    np.testing.assert_array_equal(other.step(x), ctrl.step(x))
    with pytest.raises(HomeoError, match="gamma"):
        ctrl.set_param("gamma", 1.5)
    H2 = closed_loop_matrix(P.T, 2.0)
    assert spectral_radius(H2) == pytest.approx(2.0)
    np.testing.assert_allclose(H2, 2.0 * P / 1.5)
