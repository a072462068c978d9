"""The actor-critic in numpy: NGnet basics, the TD error's fixed point, critic convergence on a
Markov chain against the exact value, the propagation rule (negated or reflected; against V or the
advantage), the probe noise, state round trips."""

import math

import numpy as np
import pytest

from homeo.actor_critic import (
    ActorCritic,
    NGnet,
    advantage_step,
    output_function,
    output_inverse,
    propagate,
    reflect,
    td_error,
)
from homeo.errors import HomeoError
from homeo.rng import SplitMix64


def test_ngnet_is_normalised_and_centred():
    net = NGnet(2, grid=5, low=-1.0, high=1.0)
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, size=(200, 2))
    b = net.basis(x)
    assert b.shape == (200, 25)
    assert np.allclose(b.sum(axis=1), 1.0, atol=1e-14) and np.all(b >= 0)
    # far outside the grid the normalisation stays finite and picks the nearest corner
    far = net.basis(np.array([40.0, -40.0]))
    assert np.isfinite(far).all() and np.argmax(far) == np.argmin(np.sum((net.centres - [1, -1]) ** 2, 1))
    # at a centre that basis function is the largest; the 2ρ² convention: a = exp(−d²/(2ρ²))
    k = 12
    assert np.argmax(net.basis(net.centres[k])) == k
    q = net._exponent(net.centres[k] + [net.spacing[0], 0.0])
    assert q[k] == pytest.approx(-0.5 / (1 / math.sqrt(2)) ** 2)


def test_ngnet_gradient_against_finite_differences():
    net = NGnet(3, grid=4, low=-1.0, high=2.0, width=0.8)
    rng = np.random.default_rng(1)
    w = rng.standard_normal(net.K)
    for _ in range(5):
        x = rng.uniform(-1.2, 2.2, 3)
        G = net.basis_gradient(x)
        h = 1e-6
        fd = np.stack([(net.basis(x + h * e) - net.basis(x - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        assert np.max(np.abs(G - fd)) < 1e-8 * max(1.0, np.max(np.abs(fd)))
        # ∂V/∂x = wᵀ ∂b/∂x, and ∂V/∂w = b (V is linear in w)
        dV = np.array([(net.basis(x + h * e) @ w - net.basis(x - h * e) @ w) / (2 * h) for e in np.eye(3)])
        assert np.allclose(w @ G, dV, atol=1e-7)
    assert np.allclose(G.sum(axis=0), 0.0, atol=1e-12)  # Σ_k b_k = 1 everywhere


def test_td_error_is_zero_on_the_exact_value_of_a_constant_reward():
    # V = rτ solves r − V/τ + V̇ = 0 exactly, also in the backward-Euler form
    assert td_error(0.3, 0.3 * 2.0, 0.3 * 2.0, 0.01, 2.0) == pytest.approx(0.0, abs=1e-13)
    assert td_error(1.0, 0.0, 0.0, 0.1, 1.0) == 1.0


@pytest.mark.parametrize("kappa", [0.0, 0.1])
def test_critic_learns_V_equal_r_tau_for_a_constant_reward(kappa):
    r, tau, dt = 0.4, 0.2, 0.01
    ac = ActorCritic(2, 2, tau=tau, dt=dt, kappa=kappa, eta_V=2.0 if kappa == 0 else 20.0, seed=3)

    def path(t):
        return np.stack([1.1 * np.sin(1.3 * t), 1.1 * np.sin(2.9 * t + 0.4)], axis=-1)

    for k in range(12000):  # 120 s of a Lissajous path over the plane: V must become rτ along it
        ac.step(path(k * dt), r=r)
    V = ac.value(path(np.arange(9000, 12000) * dt))  # the last 30 s of the path
    assert np.max(np.abs(V - r * tau)) < 0.03 * r * tau


@pytest.mark.parametrize("kappa", [0.0, 0.3])
def test_critic_converges_to_the_exact_value_of_a_markov_chain(kappa):
    """Five states on a line at the basis centres (narrow bases: tabular). The exact value of the
    discretised chain solves V = Δt r̄ + γ P V, γ = 1 − Δt/τ (δ = 0 in expectation)."""
    rng = np.random.default_rng(5)
    S, dt, tau = 5, 0.1, 1.0
    P = rng.uniform(0.1, 1.0, (S, S))
    P /= P.sum(axis=1, keepdims=True)
    reward = rng.uniform(-1, 1, S)  # r earned on leaving state s
    gamma = 1.0 - dt / tau
    V_exact = np.linalg.solve(np.eye(S) - gamma * P, dt * reward)
    ac = ActorCritic(
        1,
        1,
        grid=S,
        x_low=0.0,
        x_high=S - 1.0,
        width=0.15,
        dt=dt,
        tau=tau,
        kappa=kappa,
        eta_V=0.3 if kappa == 0 else 1.0,
        seed=1,
    )
    s, s_prev, trace = 0, 0, []
    for k in range(60000):
        r = reward[s_prev] if k else 0.0
        ac.step([float(s)], r=r)
        s_prev, s = s, rng.choice(S, p=P[s])
        if k >= 30000:
            trace.append(ac.value(ac.net.centres))
    V = np.mean(trace, axis=0)
    tol = 0.015 * np.max(np.abs(reward)) * tau  # values span ±|r|τ; the sampling noise is below this
    assert np.max(np.abs(V - V_exact)) < tol
    # the check discriminates: pairing r with the state entered (not left) would fail it
    V_wrong = np.linalg.solve(np.eye(S) - gamma * P, dt * P @ reward)
    assert np.max(np.abs(V_wrong - V_exact)) > 5 * tol


def test_propagation_keeps_where_V_positive_and_negates_where_negative():
    net = NGnet(2, grid=3)
    rng = np.random.default_rng(2)
    W = rng.standard_normal((2, net.K))
    w_V = np.linspace(-1, 1, net.K) + 0.05  # V < 0 on the first four centres
    V_at = net.basis(net.centres) @ w_V
    W2, flipped = propagate(W, w_V, net)
    assert np.array_equal(flipped, V_at < 0) and 0 < flipped.sum() < net.K
    assert np.array_equal(W2[:, ~flipped], W[:, ~flipped])
    assert np.array_equal(W2[:, flipped], -W[:, flipped])
    # a value that is positive everywhere changes nothing; mode 1 flips below the mean
    W3, f3 = propagate(W, np.abs(w_V) + 1.0, net)
    assert not f3.any() and np.array_equal(W3, W)
    _, f4 = propagate(W, np.abs(w_V) + 1.0, net, mode=1)
    assert 0 < f4.sum() < net.K
    # mode 2: against the mean of V weighted by the visits ν (hand-computed reference)
    visits = np.zeros(net.K)
    visits[[0, 8]] = [3.0, 1.0]  # V at centres 0 and 8, weighted 3 : 1
    ref = (3 * V_at[0] + V_at[8]) / 4
    W5, f5 = propagate(W, w_V, net, mode=2, visits=visits)
    assert np.array_equal(f5, V_at < ref) and np.array_equal(W5[:, f5], -W[:, f5])
    assert f5.sum() != flipped.sum()  # a different reference from mode 0's
    _, f6 = propagate(W, w_V, net, mode=2, visits=np.zeros(net.K))  # nothing visited: centre mean
    assert np.array_equal(f6, V_at < V_at.mean())


def test_reflection_sends_the_leg_the_other_way_from_where_it_is():
    """propagate_opposite 1 against a hand computation on a 5 × 5 grid over [−1, 1]²: at a flipped
    centre c the command u = tanh(w) becomes 2c − u (w' = artanh(2c − u)), clipped at 1 − 10⁻⁶;
    kept centres are unchanged. V is set at the centres through B w_V = V (B = b at the centres)."""
    net = NGnet(2, grid=5)
    k_in, k_edge, k_kept = 5 * 3 + 1, 5 * 4 + 3, 5 * 0 + 3  # centres (0.5, −0.5), (1, 0.5), (−1, 0.5)
    assert np.allclose(net.centres[[k_in, k_edge, k_kept]], [[0.5, -0.5], [1.0, 0.5], [-1.0, 0.5]])
    V_at = np.ones(net.K)
    V_at[[k_in, k_edge]] = -1.0
    w_V = np.linalg.solve(net.basis(net.centres), V_at)
    W = np.random.default_rng(4).standard_normal((2, net.K))
    W[:, k_in], W[:, k_edge] = [0.2, -0.3], [-0.4, 0.1]
    W2, flipped = propagate(W, w_V, net, opposite=1)
    assert np.flatnonzero(flipped).tolist() == [k_in, k_edge]
    # by hand: (0.5, −0.5) → (1 − tanh 0.2, −1 + tanh 0.3); (1, 0.5) → (2 + tanh 0.4 → clip, 1 − tanh 0.1)
    expected_in = [math.atanh(1.0 - math.tanh(0.2)), math.atanh(-1.0 + math.tanh(0.3))]
    expected_edge = [math.atanh(1.0 - 1e-6), math.atanh(1.0 - math.tanh(0.1))]
    np.testing.assert_allclose(W2[:, k_in], expected_in, rtol=1e-12)
    np.testing.assert_allclose(W2[:, k_edge], expected_edge, rtol=1e-12)
    assert expected_edge[0] == pytest.approx(7.254, abs=1e-3)  # the clip keeps it finite
    keep = ~flipped
    assert np.array_equal(W2[:, keep], W[:, keep])  # bit-identical where V ≥ ref
    # it is not the seed's negation (which sends the leg to −u, the mirror posture)
    W0, _ = propagate(W, w_V, net, opposite=0)
    assert np.allclose(W0[:, k_in], [-0.2, 0.3]) and not np.allclose(W0[:, k_in], W2[:, k_in])
    # Doya's output and u_max = 2: u = 2 s(w), w' = s⁻¹((2c − u)/2), s = (2/π) arctan(πv/2)
    s = lambda v: (2 / math.pi) * math.atan(math.pi * v / 2)  # noqa: E731
    s_inv = lambda v: (2 / math.pi) * math.tan(math.pi * v / 2)  # noqa: E731
    W3, _ = propagate(W, w_V, net, opposite=1, u_max=2.0, output=1)
    expected = [s_inv((1.0 - 2 * s(0.2)) / 2), s_inv((-1.0 - 2 * s(-0.3)) / 2)]
    np.testing.assert_allclose(W3[:, k_in], expected, rtol=1e-12)


def test_reflection_needs_a_command_per_sensor():
    with pytest.raises(HomeoError, match="propagate_opposite: 1 .* got 1 sensors, 2 motors"):
        ActorCritic(1, 2, propagate_opposite=1)
    with pytest.raises(HomeoError, match="propagate_opposite: expected a finite value in \\[0, 1\\], got 2"):
        ActorCritic(2, 2, propagate_opposite=2)
    with pytest.raises(HomeoError, match="expected as many motors as sensors"):
        propagate(np.zeros((2, 9)), -np.ones(9), NGnet(1, grid=9), opposite=1)


def test_the_switch_reflects_with_the_controllers_settings():
    """ActorCritic's switch applies propagate(…, opposite=1, u_max, output) to its own weights."""
    ac = ActorCritic(2, 2, phase=0, propagate_mode=1, propagate_opposite=1, u_max=1.5, output=1, seed=5)
    ac.w_V = np.random.default_rng(6).standard_normal(ac.net.K)
    W_before = ac.W_A.copy()
    flipped = ac.switch_to_rl()
    expected, mask = propagate(W_before, ac.w_V, ac.net, 1, ac.visits, 1, 1.5, 1)
    assert flipped == mask.sum() > 0 and np.array_equal(ac.W_A, expected)
    assert not np.allclose(ac.W_A[:, mask], -W_before[:, mask])


def test_pretraining_fits_the_teacher_then_switches_and_propagates():
    rng = np.random.default_rng(3)
    ac = ActorCritic(2, 2, phase=0, eps_H=0.05, switch_threshold=1e-3, switch_hold=2.0, auto_switch=1, seed=7)
    M = np.array([[0.8, -0.5], [0.5, 0.8]])
    y_prev = np.zeros(2)
    for _ in range(20000):  # a driver y = tanh(Mx) on random states; the observer fits z = Mx
        x = rng.uniform(-1, 1, 2)
        ac.step(x, y_prev, x[0])  # reward = first sensor: V changes sign across the plane
        y_prev = np.tanh(M @ x)
        if ac.params["phase"] == 1:
            break
    assert ac.params["phase"] == 1 and ac.switched_at > 0
    before = ac.get_state()["W_A"]
    assert ac.fit_error < 1e-3
    V = ac.value(ac.net.centres)
    assert ac.flipped == int(np.sum(V < 0)) and 0 < ac.flipped < ac.net.K
    # the fitted actor reproduces the driver where it was trained, up to the propagated signs
    x = np.array([0.3, -0.4])
    sign = np.where(V < 0, -1.0, 1.0)
    W_unflipped = before * sign
    assert np.allclose(ac.net.basis(x) @ W_unflipped.T, M @ x, atol=0.1)


def _basis_by_hand(x, width):
    """b(x) of a 3 × 3 grid over [−1, 1]² written out: centres (c1, c2), c2 fastest, ρ = width · 1."""
    centres = [(c1, c2) for c1 in (-1.0, 0.0, 1.0) for c2 in (-1.0, 0.0, 1.0)]
    a = [math.exp(-((x[0] - c1) ** 2 + (x[1] - c2) ** 2) / (2 * width**2)) for c1, c2 in centres]
    return np.array(a) / sum(a)


def test_advantage_is_the_weighted_mean_td_error_by_hand():
    """propagate_mode 3's advantage over four pre-training steps on a 3 × 3 net with a fixed critic
    (η_V = 0, w_V given): δ_t = r_t + [(1 − Δt/τ) V_t − V_{t−1}]/Δt with V_t = w_V · b(x_t), and
    a ← a + (Δt/τ_a) b(x_{t−1}) (δ_t − a), computed here from the written-out basis. The switch then
    negates exactly the columns with a_k < 0; in RL the advantage stays as it was."""
    dt, tau, tau_a, width = 0.01, 1.0, 0.05, 0.5
    xs = [(-0.4, 0.6), (0.2, -0.3), (0.5, 0.1), (0.0, -0.9)]
    rs = [0.3, -0.5, 1.2, 0.1]
    w_V = np.array([0.4, -0.2, 0.1, 0.8, -0.6, 0.3, -0.1, 0.5, -0.7])
    params = dict(grid=3, width=width, phase=0, eta_V=0.0, dt=dt, tau=tau, advantage_tau=tau_a, seed=3)
    ac = ActorCritic(2, 2, **params)
    ac.w_V = w_V.copy()
    a = np.zeros(9)
    for t, (x, r) in enumerate(zip(xs, rs)):
        ac.step(np.array(x), np.array([0.1, -0.2]), r)
        if t >= 1:
            V, V_prev = w_V @ _basis_by_hand(x, width), w_V @ _basis_by_hand(xs[t - 1], width)
            delta = r + ((1 - dt / tau) * V - V_prev) / dt
            a = a + (dt / tau_a) * _basis_by_hand(xs[t - 1], width) * (delta - a)
            assert ac.delta == pytest.approx(delta, rel=1e-12)
        np.testing.assert_allclose(ac.advantage, a, rtol=1e-12, atol=1e-300)
    assert (a < 0).any() and (a > 0).any() and np.all(a != 0)  # both signs: the switch has work
    np.testing.assert_array_equal(ac.inspect()["advantage"], ac.advantage)
    W_before = ac.W_A.copy()
    ac.set_param("propagate_mode", 3)
    assert ac.switch_to_rl() == int(np.sum(a < 0))
    assert np.array_equal(ac.W_A[:, a < 0], -W_before[:, a < 0])
    assert np.array_equal(ac.W_A[:, a >= 0], W_before[:, a >= 0])
    frozen = ac.advantage.copy()
    for x, r in zip(xs, rs):
        ac.step(np.array(x), None, r)
    assert np.array_equal(ac.advantage, frozen)


def test_advantage_credits_the_critics_delta_to_the_state_left():
    """With a learning critic: every pre-training step moves a by (Δt/τ_a) b(x_{t−1}) (δ_t − a), δ_t
    the TD error the critic learned from (w_V changed by η_V Δt δ_t b(x_{t−1})); crediting b(x_t)
    instead would not match. The first step (no x_{−1}) leaves a at 0."""
    rng = np.random.default_rng(8)
    ac = ActorCritic(2, 2, grid=3, width=0.5, phase=0, eta_V=1.0, advantage_tau=0.2, seed=4)
    xs, rs = rng.uniform(-1, 1, (40, 2)), rng.uniform(-1, 1, 40)
    ac.step(xs[0], np.zeros(2), rs[0])
    assert not ac.advantage.any()
    wrong = 0.0
    for t in range(1, 40):
        a_old, w_old = ac.advantage.copy(), ac.w_V.copy()
        ac.step(xs[t], rng.uniform(-0.5, 0.5, 2), rs[t])
        b_left, b_entered = _basis_by_hand(xs[t - 1], 0.5), _basis_by_hand(xs[t], 0.5)
        delta = float(np.mean((ac.w_V - w_old) / (0.01 * b_left)))  # from the critic's own step
        np.testing.assert_allclose(ac.w_V - w_old, 0.01 * delta * b_left, rtol=1e-9, atol=1e-15)
        assert delta == pytest.approx(ac.delta, rel=1e-9)
        want = a_old + 0.05 * b_left * (delta - a_old)
        np.testing.assert_allclose(ac.advantage, want, rtol=1e-9, atol=1e-15)
        wrong = max(wrong, float(np.max(np.abs(ac.advantage - (a_old + 0.05 * b_entered * (delta - a_old))))))
    assert wrong > 1e-3


def test_propagation_against_the_advantage():
    """Mode 3 flips where a_k < 0, whatever V; a_k = 0 (a centre never visited) keeps its command;
    with opposite 1 the flipped columns are reflected; without the advantage it is one line."""
    net = NGnet(2, grid=3)
    W = np.random.default_rng(5).standard_normal((2, net.K))
    a = np.array([0.2, -0.1, 0.0, -3.0, 1e-9, 0.0, -1e-12, 0.5, 0.0])
    for w_V in (np.ones(net.K), -np.ones(net.K)):  # V all positive, all negative: no difference
        W2, flipped = propagate(W, w_V, net, mode=3, advantage=a)
        assert np.flatnonzero(flipped).tolist() == [1, 3, 6]
        assert np.array_equal(W2[:, flipped], -W[:, flipped])
        assert np.array_equal(W2[:, ~flipped], W[:, ~flipped])
    W3, f3 = propagate(W, np.ones(net.K), net, mode=3, opposite=1, advantage=a)
    assert np.array_equal(f3, flipped)
    assert np.array_equal(W3[:, f3], reflect(W, net.centres)[:, f3]) and np.array_equal(W3[:, ~f3], W[:, ~f3])
    with pytest.raises(HomeoError, match="propagate_mode 3 needs the advantage"):
        propagate(W, np.ones(net.K), net, mode=3)
    with pytest.raises(HomeoError, match="advantage: expected shape"):
        propagate(W, np.ones(net.K), net, mode=3, advantage=np.zeros(4))
    assert np.array_equal(advantage_step(a, np.zeros(net.K), 5.0, 0.01, 1.0), a)  # no activation, no change


def test_with_td0_the_advantage_is_a_leaky_sum_of_the_critics_own_steps():
    """With κ = 0 the critic moves by Δw_k = η_V Δt δ_t b_k(x_{t−1}), so the advantage obeys, to
    rounding, a_k ← (1 − (Δt/τ_a) b_k(x_{t−1})) a_k + Δw_k/(η_V τ_a): it is the critic's recent
    change at c_k. For r ≥ 0 and w_V rising from 0 it stays positive: mode 3 flips nothing here."""
    rng = np.random.default_rng(0)
    ac = ActorCritic(2, 2, grid=7, width=1.0, phase=0, eta_V=2.0, advantage_tau=30.0, seed=1)
    t = np.arange(6000) * 0.01
    x = np.stack([0.7 * np.sin(1.3 * t), 0.7 * np.cos(0.9 * t)], 1) + 0.05 * rng.standard_normal((6000, 2))
    leaky, worst = np.zeros(ac.net.K), 0.0
    for k in range(len(t)):
        w_old, b_left = ac.w_V.copy(), ac.b_prev.copy()
        ac.step(x[k], np.tanh(x[k]), abs(x[k, 0]))
        if k >= 1:
            leaky = (1 - 0.01 / 30.0 * b_left) * leaky + (ac.w_V - w_old) / (2.0 * 30.0)
            worst = max(worst, float(np.max(np.abs(leaky - ac.advantage))))
    assert worst < 1e-14 and np.max(np.abs(ac.advantage)) > 1e-3
    assert np.all(ac.advantage > 0) and np.all(ac.w_V > 0)


def test_probe_noise_is_a_unit_variance_ou_process():
    ac = ActorCritic(1, 2, tau_n=0.1, dt=0.01, seed=11)
    ns = []
    for _ in range(40000):
        ac._advance_noise()
        ns.append(ac.noise.copy())
    ns = np.array(ns)[1000:]
    assert np.allclose(ns.var(axis=0), 1.0, atol=0.1)
    lag = 10  # one τ_n: correlation e^{−1}
    corr = np.mean([np.corrcoef(ns[:-lag, j], ns[lag:, j])[0, 1] for j in range(2)])
    assert corr == pytest.approx(math.exp(-1), abs=0.05)


def test_splitmix_gaussian_moments():
    g = SplitMix64(123)
    xs = np.array([g.normal() for _ in range(50000)])
    assert abs(xs.mean()) < 0.02 and abs(xs.var() - 1) < 0.03 and abs(np.mean(xs**4) - 3) < 0.15


def test_output_functions():
    v = np.linspace(-3, 3, 13)
    assert np.array_equal(output_function(v, 0), np.tanh(v))
    s = output_function(v, 1)
    assert np.all(np.abs(s) < 1) and (output_function(1e-8, 1) / 1e-8) == pytest.approx(1.0)
    for kind in (0, 1):
        assert np.allclose(output_inverse(output_function(v, kind), kind), v, atol=1e-9)


def test_state_round_trip_is_exact_and_same_seed_same_result():
    rng = np.random.default_rng(0)
    xs = rng.uniform(-1, 1, (600, 2))
    rs = rng.uniform(0, 1, 600)
    a = ActorCritic(2, 2, kappa=0.1, schedule=1, seed=9)
    for x, r in zip(xs[:300], rs[:300]):
        a.step(x, r=r)
    saved = a.get_state()
    first = np.array([a.step(x, r=r) for x, r in zip(xs[300:], rs[300:])])
    a.set_state(saved)
    second = np.array([a.step(x, r=r) for x, r in zip(xs[300:], rs[300:])])
    b = ActorCritic(2, 2, kappa=0.1, schedule=1, seed=9)
    b.set_state(saved)
    third = np.array([b.step(x, r=r) for x, r in zip(xs[300:], rs[300:])])
    assert np.array_equal(first, second) and np.array_equal(first, third)
    c = ActorCritic(2, 2, kappa=0.1, schedule=1, seed=10)
    assert not np.array_equal(c.W_A, ActorCritic(2, 2, seed=9).W_A)


def test_bad_input_is_a_clear_error():
    with pytest.raises(HomeoError, match="kappa"):
        ActorCritic(2, 2, kappa=5.0, tau=1.0)
    with pytest.raises(HomeoError, match="y_prev"):
        ActorCritic(2, 2, phase=0).step([0.0, 0.0], r=0.0)
    with pytest.raises(HomeoError, match="x: expected shape"):
        ActorCritic(2, 2).step([0.0], r=0.0)
    with pytest.raises(HomeoError, match="grid"):
        ActorCritic(2, 2).set_param("grid", 5)


def test_actor_climbs_the_reward_on_a_lag_plant():
    """The actor's sign and pairing: a first-order lag x ← x + (Δt/0.07)(u − x) with r = x (reward
    earned by the command just applied). The actor must learn u → +1; without actor learning
    (η_A = 0) x stays near the random actor's small output."""

    def run(eta_A, seed):
        ac = ActorCritic(1, 1, grid=7, width=1.0, seed=seed, eta_A=eta_A)
        x, r, xs = 0.0, 0.0, []
        for _ in range(4000):
            u = ac.step([x], r=r)[0]
            x = x + (0.01 / 0.07) * (u - x)
            r = x
            xs.append(x)
        return float(np.mean(xs[-1000:])), ac

    for seed in (1, 2):
        learned, ac = run(5.0, seed)
        frozen, _ = run(0.0, seed)
        assert learned > 0.8 and learned - frozen > 0.5
        assert ac.actor(np.array([[0.9]]))[0, 0] > 1.0  # where it ended up, the actor pushes up


def test_switch_ramp_applies_the_probe_gradually_and_credits_only_what_was_applied():
    """After a switch with switch_ramp = 0.5 s, the command's probe part is g σ n with g = (t − t_s)/0.5
    (0 at the switch, 1 from 0.5 s on), and the actor's update uses g n; without a ramp g = 1."""
    x, y = np.array([0.3, -0.2]), np.array([0.4, 0.1])
    for ramp in (0.0, 0.5):
        ac = ActorCritic(2, 2, phase=0, seed=5, sigma0=0.3, switch_ramp=ramp)
        for _ in range(20):
            ac.step(x, y, 0.1)
        ac.set_param("phase", 1)
        for j in range(80):
            u = ac.step(x, None, 0.1)
            g = 1.0 if ramp == 0 else min(1.0, j * 0.01 / ramp)
            assert ac.probe_gain() == pytest.approx(min(1.0, (j + 1) * 0.01 / ramp) if ramp else 1.0)
            A = ac.W_A @ ac.net.basis(x)  # the actor after this step's update, which the command used
            np.testing.assert_allclose(u, np.tanh(A + g * 0.3 * ac.noise), rtol=0, atol=1e-12)
            np.testing.assert_allclose(ac.noise_prev, g * ac.noise, rtol=0, atol=0)
