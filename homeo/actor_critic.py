"""Continuous-time actor-critic (Doya 2000) with homeokinetic pre-training, in readable numpy.

Seed Eqs. 1–5; derivation, discretisation and the choices the papers leave open are in
docs/theory/actor_critic.md. Shapes: x ∈ ℝⁿ sensors, u ∈ ℝᵐ motor commands, K basis functions.

Normalised Gaussian network (NGnet, Eq. 2), on a fixed grid of centres c_k:

    a_k(x) = exp(−Σ_i (x_i − c_ki)² / (2 ρ_i²)),   b_k = a_k / Σ_l a_l,   ρ_i = width · spacing_i

(the predecessor paper's 2ρ_i² convention; width = 1/√2 is Doya's s_k = 1/spacing).

One control step t, after x_t and the reward r_t earned over (t−1, t] are observed:

    V_t = w_V · b(x_t)                                    the critic (Eq. 2)
    δ_t = r_t + [(1 − Δt/τ) V_t − V_{t−1}] / Δt            TD error r − V/τ + V̇, backward Euler (Eq. 4)
    w_V += η_V Δt δ_t b(x_{t−1})                           critic, TD(0) (Eq. 5)
        or  e = (1 − Δt/κ) e + Δt b(x_{t−1}),  w_V += η_V Δt δ_t e     eligibility trace, κ > 0
    W_A += η_A Δt δ_t g_{t−1} n_{t−1} b(x_{t−1})ᵀ           actor (Eq. 3), RL phase (g below)
    W_A += ε_H (z_{t−1} − W_A b(x_{t−1})) b(x_{t−1})ᵀ         actor fitted to a teacher, pre-training
    a += (Δt/τ_a) b(x_{t−1}) ⊙ (δ_t − a)                      pre-training: advantage per centre (mode 3)
    n_t = a n_{t−1} + √(1 − a²) ξ_t,  a = e^{−Δt/τ_n}       probe noise: exact OU step, unit variance
    u_t = u_max s(W_A b(x_t) + g σ n_t)                    the command (Eq. 1), RL phase; g = 1, or
                                                           min(1, (t − t_s)/switch_ramp) after a switch at t_s
    u_t = u_max s(W_A b(x_t))                              pre-training: what the actor would do
    W_A ← κ_A P(W_A)                                       the switch: propagation P, then the gain κ_A
                                                           (`propagate`: a flipped column k becomes
                                                           −W_A[:, k], or `reflect`: s⁻¹((2c_k − u_k)/u_max))

In pre-training another controller (the homeokinetic one) drives and this one observes: at step t it
is given the command y_{t−1} that the driver sent after seeing x_{t−1} (the master's observer
convention) and fits A(x_{t−1}) to z_{t−1} = s⁻¹(y_{t−1}/u_max), the driver's pre-activation
(`fit_target` 0; the prototype found this better), or to y_{t−1} itself (`fit_target` 1, the
seed's wording).

with s = tanh or Doya's (2/π) arctan(πx/2), σ = σ₀ or Doya's schedule σ₀ min[1, max[0, (V₁ − V)/(V₁ − V₀)]].
All rates are continuous-time rates multiplied by Δt, except ε_H, which is per step like the
homeokinetic rates. ξ_t comes from SplitMix64 (homeo.rng), so a C unit can draw the same numbers.
"""

import math

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.params import Param, resolve_params
from homeo.rng import SplitMix64

# ---------------------------------------------------------------------------------------------
# Normalised Gaussian network (Eq. 2)
# ---------------------------------------------------------------------------------------------


class NGnet:
    """Normalised Gaussian basis functions on a regular grid over [low, high]ⁿ.

    `centres` has shape (K, n) with K = gridⁿ, the last sensor varying fastest (numpy 'ij' order).
    ρ_i = width · spacing_i; a_k = exp(−Σ_i (x_i − c_ki)²/(2ρ_i²)); b = a / Σ a.
    """

    def __init__(self, n, grid=7, low=-1.0, high=1.0, width=1.0 / math.sqrt(2.0)):
        if int(n) < 1 or int(grid) < 2 or not high > low or not width > 0:
            raise HomeoError(
                f"NGnet: expected n ≥ 1, grid ≥ 2, high > low, width > 0; "
                f"got n={n}, grid={grid}, low={low}, high={high}, width={width}"
            )
        self.n, self.grid = int(n), int(grid)
        axis = np.linspace(low, high, self.grid)
        mesh = np.meshgrid(*([axis] * self.n), indexing="ij")
        self.centres = np.stack([m.ravel() for m in mesh], axis=1)
        self.spacing = np.full(self.n, (high - low) / (self.grid - 1))
        self.rho = width * self.spacing
        self.K = len(self.centres)

    def _exponent(self, x):
        """q_k = −Σ_i (x_i − c_ki)²/(2ρ_i²) for x of shape (n,) or (N, n)."""
        d = (np.asarray(x, dtype=float)[..., None, :] - self.centres) / self.rho
        return -0.5 * np.sum(d * d, axis=-1)

    def basis(self, x):
        """b(x), shape (K,) or (N, K). Computed as exp(q − max q)/Σ exp(q − max q): the same ratio,
        but finite far outside the grid where every a_k underflows."""
        q = self._exponent(x)
        a = np.exp(q - np.max(q, axis=-1, keepdims=True))
        return a / np.sum(a, axis=-1, keepdims=True)

    def basis_gradient(self, x):
        """∂b_k/∂x_i = b_k (g_ki − Σ_l b_l g_li), g_ki = −(x_i − c_ki)/ρ_i²; shape (K, n) for x (n,)."""
        x = np.asarray(x, dtype=float)
        b = self.basis(x)
        g = -(x - self.centres) / self.rho**2
        return b[:, None] * (g - b @ g)


def output_function(v, kind):
    """s(v): kind 0 is tanh, kind 1 is Doya's (2/π) arctan(πv/2); both map ℝ onto (−1, 1), slope 1 at 0."""
    if kind == 0:
        return np.tanh(v)
    return (2.0 / math.pi) * np.arctan(0.5 * math.pi * np.asarray(v, dtype=float))


def output_inverse(v, kind):
    """s⁻¹(v) for |v| < 1: artanh (kind 0) or (2/π) tan(πv/2) (kind 1)."""
    if kind == 0:
        return np.arctanh(v)
    return (2.0 / math.pi) * np.tan(0.5 * math.pi * np.asarray(v, dtype=float))


def td_error(r, V, V_prev, dt, tau):
    """δ = r − V/τ + V̇ by backward Euler: r + [(1 − Δt/τ) V_t − V_{t−1}]/Δt (Eq. 4)."""
    return r + ((1.0 - dt / tau) * V - V_prev) / dt


def noise_amplitude(V, sigma0, V0, V1):
    """Doya's schedule σ = σ₀ min[1, max[0, (V₁ − V)/(V₁ − V₀)]]: explore less where V is high."""
    return sigma0 * min(1.0, max(0.0, (V1 - V) / (V1 - V0)))


def propagate(W_A, w_V, net, mode=0, visits=None, opposite=0, u_max=1.0, output=0, advantage=None):
    """The seed's propagation of a pre-trained actor (Fig. 2 d): returns (W_A', flipped mask).

    At each basis centre c_k the actor keeps its (homeokinetic) command where V(c_k) ≥ ref and
    takes the opposite where V(c_k) < ref. The reference:

    - mode 0: ref = 0 (the seed's rule);
    - mode 1: ref = the mean of V over the centres;
    - mode 2: ref = the mean of V over the states visited in pre-training,
      Σ_k ν_k V(c_k) / Σ_k ν_k with ν_k = Σ_t b_k(x_t) (`visits`; the centre mean if nothing was visited).

    Mode 3 asks about the behaviour instead of the state: column k is flipped where a_k < 0, the
    advantage along the pre-training trajectory (`advantage`, `advantage_step`: the activation-weighted
    mean of the TD error δ, Eq. 4, at that centre), i.e. where the driver's behaviour earned less
    than the critic expected; a centre never visited has a_k = 0 and keeps its command.

    Modes 1–3 are variants for rewards that never go negative, where mode 0 changes nothing.
    "The opposite" of column k (`opposite`; the command at the centre is read in the NGnet's own
    coordinates, A(c_k) ≈ W_A[:, k] to the extent b(c_k) is concentrated on k):

    - opposite 0: the opposite command, W_A[:, k] ← −W_A[:, k] (the seed's rule);
    - opposite 1: the opposite motion, `reflect`: the command reflected about the state c_k where it
      is given (needs as many motors as sensors; `u_max`, `output` are the controller's).
    """
    if mode == 3:
        if advantage is None:
            raise HomeoError("propagate: propagate_mode 3 needs the advantage a (one per centre), got None")
        flipped = check_array("advantage", advantage, (net.K,)) < 0.0
    else:
        V = net.basis(net.centres) @ w_V
        if mode == 0:
            ref = 0.0
        elif mode == 2 and visits is not None and float(np.sum(visits)) > 0:
            ref = float(np.dot(visits, V) / np.sum(visits))
        else:
            ref = float(np.mean(V))
        flipped = V < ref
    if opposite == 0:
        return W_A * np.where(flipped, -1.0, 1.0), flipped
    return np.where(flipped, reflect(W_A, net.centres, u_max, output), W_A), flipped


def advantage_step(a, b_prev, delta, dt, tau_a):
    """One step of the advantage per centre, a_k ← a_k + (Δt/τ_a) b_k(x_{t−1}) (δ_t − a_k): the
    exponential mean of the TD error δ_t (Eq. 4), weighted by how much centre k is credited with it
    (b(x_{t−1}), the basis the critic's own step uses, Eq. 5). a_k < 0: the behaviour near c_k earned
    less than V predicted (propagate_mode 3)."""
    return a + (dt / tau_a) * b_prev * (delta - a)


def reflect(W_A, centres, u_max=1.0, output=0):
    """Every column of W_A (m × K) reflected about its centre (`centres`, K × n, n = m):

        W_A'[:, k] = s⁻¹(clip((2 c_k − u_k)/u_max, ±(1 − 10⁻⁶))),   u_k = u_max s(W_A[:, k]).

    Under position servos a command is where the leg is sent, so the behaviour at state c is the
    displacement u − c the command asks for; its opposite is c − (u − c) = 2c − u: the leg moves the
    other way from where it is, instead of being sent to the mirror posture −u. This needs the state
    and the command in one set of units, the command that holds the leg at c being y = c. It holds
    for the virtual leg (sim/wiring.py, sim/hexapod.py): sensor = joint angle / limit, and a command
    y gives the set-point y · limit, so a leg held by y = c reads x = c (per joint, and for the
    sign-corrected mean leg, (1/6) Σ_l σ_l σ_l c = c). Linearised, where the fitted field asks for
    u − x ∝ (C − I) x (spiralling out) the reflected one asks for −(C − I) x (spiralling in). The clip
    keeps s⁻¹ finite, as in `ActorCritic.teacher`: at the edge of the grid, c = ±1, 2c − u lies
    beyond the range for any |u| < 1 and becomes the saturated command toward that edge.
    """
    W_A, centres = np.asarray(W_A, dtype=float), np.asarray(centres, dtype=float)
    if W_A.shape[0] != centres.shape[1] or W_A.shape[1] != centres.shape[0] or not u_max > 0:
        raise HomeoError(
            f"propagate_opposite 1 (reflect): expected as many motors as sensors and u_max > 0, got "
            f"{W_A.shape[0]} motors, {centres.shape[1]} sensors, u_max = {u_max}"
        )
    u = u_max * output_function(W_A, output)
    v = np.clip((2.0 * centres.T - u) / u_max, -1.0 + 1e-6, 1.0 - 1e-6)
    return output_inverse(v, output)


# ---------------------------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------------------------

PARAMS = (
    Param("dt", 0.01, 1e-6, 10.0, "control step Δt in seconds; every continuous rate is multiplied by it"),
    Param("tau", 1.0, 1e-3, 1e4, "discount time constant τ of the value V = ∫ e^{−s/τ} r ds (Doya: 1)"),
    Param(
        "kappa",
        0.0,
        0.0,
        1e4,
        "eligibility-trace time constant κ (Doya: 0.1); 0 selects TD(0); else Δt ≤ κ ≤ τ",
    ),
    Param("eta_V", 1.0, 0.0, 1e3, "critic learning rate η_V (Doya: 1), per second"),
    Param("eta_A", 5.0, 0.0, 1e3, "actor learning rate η_A (Doya: 5), per second"),
    Param("sigma0", 0.5, 0.0, 10.0, "probe-noise amplitude σ₀ (Doya and predecessor: 0.5)"),
    Param(
        "tau_n",
        0.1,
        1e-6,
        1e3,
        "probe-noise time constant τ_n (Doya: 1 s; predecessor: correlation length 0.1)",
    ),
    Param("schedule", 0, 0, 1, "1: Doya's σ schedule from V, V₀, V₁; 0: constant σ = σ₀", integer=True),
    Param("V0", -1.0, -1e6, 1e6, "schedule: value at and below which σ = σ₀ (Doya 0, predecessor −1)"),
    Param("V1", 1.0, -1e6, 1e6, "schedule: value at and above which σ = 0 (Doya and predecessor: 1)"),
    Param("output", 0, 0, 1, "output function s: 0 tanh, 1 Doya's (2/π)·arctan(πv/2)", integer=True),
    Param("u_max", 1.0, 0.0, 1e3, "command scale: u = u_max·s(·) (Doya's pendulum: 5)"),
    Param(
        "grid", 7, 2, 31, "basis centres per sensor axis (K = gridⁿ; Doya and predecessor: 15)", integer=True
    ),
    Param("x_low", -1.0, -1e6, 1e6, "lower end of the grid on every sensor axis"),
    Param("x_high", 1.0, -1e6, 1e6, "upper end of the grid on every sensor axis"),
    Param(
        "width",
        1.0 / math.sqrt(2.0),
        1e-3,
        100.0,
        "basis width ρ_i in units of the grid spacing, a = exp(−Σ(x−c)²/(2ρ²)); 1/√2 = Doya's",
    ),
    Param("actor_init", 0.1, 0.0, 10.0, "standard deviation of the initial actor weights (SplitMix64)"),
    Param("phase", 1, 0, 1, "0: pre-training (teacher drives, actor fitted); 1: RL", integer=True),
    Param("eps_H", 0.02, 0.0, 1.0, "pre-training: actor fit rate ε_H per step on ½‖z − A(x)‖²"),
    Param(
        "fit_target",
        0,
        0,
        1,
        "pre-training: fit A to 0 the driver's pre-activation s⁻¹(y/u_max), 1 the command y",
        integer=True,
    ),
    Param("fit_tau", 1.0, 1e-6, 1e4, "pre-training: time constant (s) of the low-passed fit error"),
    Param(
        "advantage_tau",
        60.0,
        1e-6,
        1e4,
        "pre-training: time constant τ_a of the advantage a, the mean TD error per centre (mode 3)",
    ),
    Param(
        "switch_threshold",
        0.05,
        0.0,
        1e6,
        "pre-training: the fit error counts as small below this (per motor, ½‖z − A‖²/m)",
    ),
    Param("switch_hold", 30.0, 0.0, 1e6, "pre-training: seconds the fit error must stay small to switch"),
    Param(
        "auto_switch",
        0,
        0,
        1,
        "1: when the switch rule fires, propagate and start RL by itself; 0: leave it to the caller",
        integer=True,
    ),
    Param(
        "propagate_mode",
        0,
        0,
        3,
        "propagation: flip where 0 V < 0 (the seed), 1 V < its mean over the centres, 2 over the "
        "visited states, 3 the advantage a < 0",
        integer=True,
    ),
    Param(
        "propagate_opposite",
        0,
        0,
        1,
        "the opposite at a flipped centre: 0 the command negated (the seed), 1 the motion reflected, 2c − u",
        integer=True,
    ),
    Param(
        "switch_gain",
        1.0,
        0.0,
        100.0,
        "at the switch the propagated actor is scaled by this gain κ_A: W_A ← κ_A W_A (1: as fitted)",
    ),
    Param(
        "switch_ramp",
        0.0,
        0.0,
        1e6,
        "seconds after the switch over which the probe (and so the actor's update) ramps in: g = min(1, t/ramp)",
    ),
    Param(
        "seed",
        0,
        0,
        2**31 - 1,
        "seed of the initial actor weights and the probe noise (SplitMix64)",
        integer=True,
    ),
)

_CONSTRUCTION_ONLY = ("grid", "x_low", "x_high", "width", "actor_init", "seed")


class ActorCritic:
    """Doya's actor-critic with NGnet critic and actor (controller contract).

    `step(x, y_prev=None, r=0.0) -> u` learns (the module docstring's steps; the step contract
    every rule shares); `step_no_learning(x)` returns the deterministic command u_max s(A(x)). In
    phase 0 the caller passes `y_prev`, the command the driving controller sent at the previous step.
    `td(r, V, V_prev, dt, tau) -> δ`, when given, replaces `td_error` (a learner's own Eq. 4 in the
    loop, lesson 06).
    """

    def __init__(self, n_sensors, n_motors, td=None, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(f"ActorCritic: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}")
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = self._resolve(params)
        self.td = td_error if td is None else td
        p = self.params
        self.net = NGnet(self.n, p["grid"], p["x_low"], p["x_high"], p["width"])
        self.rng = SplitMix64(p["seed"])
        K = self.net.K
        self.W_A = np.array([p["actor_init"] * self.rng.normal() for _ in range(self.m * K)]).reshape(
            self.m, K
        )
        self.w_V = np.zeros(K)
        self.e = np.zeros(K)
        self.visits = np.zeros(K)
        self.advantage = np.zeros(K)
        self.noise = np.zeros(self.m)
        self.b_prev = np.zeros(K)
        self.noise_prev = np.zeros(self.m)
        self.V_prev = 0.0
        self.delta = 0.0
        self.sigma = p["sigma0"]
        self.fit_error = 0.0
        self.below_time = 0.0
        self.switched_at = -1
        self.flipped = 0
        self.last_phase = p["phase"]
        self.k = 0

    def _resolve(self, given):
        p = resolve_params(PARAMS, given, "ActorCritic")
        if not p["x_high"] > p["x_low"]:
            raise HomeoError(
                f"ActorCritic parameters x_low, x_high: expected x_high > x_low, "
                f"got {p['x_low']}, {p['x_high']}"
            )
        if p["kappa"] > 0 and not (p["dt"] <= p["kappa"] <= p["tau"]):
            raise HomeoError(
                f"ActorCritic parameter kappa: expected 0 or Δt ≤ κ ≤ τ "
                f"({p['dt']} … {p['tau']}), got {p['kappa']}"
            )
        if p["schedule"] and not p["V1"] > p["V0"]:
            raise HomeoError(f"ActorCritic parameters V0, V1: expected V1 > V0, got {p['V0']}, {p['V1']}")
        if p["propagate_opposite"] == 1 and not (self.n == self.m and p["u_max"] > 0):
            raise HomeoError(
                f"ActorCritic parameter propagate_opposite: 1 (reflect about the state) needs as many "
                f"motors as sensors and u_max > 0, got {self.n} sensors, {self.m} motors, u_max {p['u_max']}"
            )
        return p

    def set_param(self, name, value):
        """Change one parameter during a run (they are the unit's tunable parameters)."""
        if name in _CONSTRUCTION_ONLY:
            raise HomeoError(f"ActorCritic parameter {name}: only used at construction")
        self.params = self._resolve({**self.params, name: value})

    # -- what the networks say --------------------------------------------------------------

    def value(self, x):
        """V(x) = w_V · b(x), for x of shape (n,) or (N, n)."""
        return self.net.basis(x) @ self.w_V

    def actor(self, x):
        """A(x) = W_A b(x) (the pre-activation), shape (m,) or (N, m)."""
        return self.net.basis(x) @ self.W_A.T

    def step_no_learning(self, x, y=None, r=0.0):
        """The deterministic command u_max s(A(x)), without noise or learning."""
        x = check_array("x", x, (self.n,))
        return self.params["u_max"] * output_function(self.actor(x), self.params["output"])

    # -- one control step -------------------------------------------------------------------

    def step(self, x, y_prev=None, r=0.0):
        """One control step: learn from (x_{t−1}, x_t, r_t), then return u_t (module docstring)."""
        p = self.params
        x = check_array("x", x, (self.n,))
        r = float(check_array("r", r, ()))
        if p["phase"] == 0:
            if y_prev is None:
                raise HomeoError(
                    "ActorCritic.step: phase 0 (pre-training) needs y_prev, the driver's last command"
                )
            y_prev = check_array("y_prev", y_prev, (self.m,))
        if p["phase"] == 1 and self.last_phase == 0:  # the phase parameter was set to 1: switch now
            self._switch()
        b = self.net.basis(x)
        V = float(b @ self.w_V)
        if self.k >= 1:
            self._learn_critic(r, V)
            if p["phase"] == 1:
                self.W_A = self.W_A + p["eta_A"] * p["dt"] * self.delta * np.outer(
                    self.noise_prev, self.b_prev
                )
        self._advance_noise()
        self.sigma = noise_amplitude(V, p["sigma0"], p["V0"], p["V1"]) if p["schedule"] else p["sigma0"]
        g = self.probe_gain()
        if p["phase"] == 0:
            self.visits = self.visits + b  # ν_k = Σ_t b_k(x_t) over pre-training (propagate_mode 2)
            if self.k >= 1:
                self._fit_actor(self.b_prev, self.teacher(y_prev))
                self.advantage = advantage_step(
                    self.advantage, self.b_prev, self.delta, p["dt"], p["advantage_tau"]
                )
            u = p["u_max"] * output_function(self.W_A @ b, p["output"])
        else:
            u = p["u_max"] * output_function(self.W_A @ b + g * self.sigma * self.noise, p["output"])
        self.b_prev, self.V_prev, self.noise_prev = b, V, g * self.noise
        self.k += 1
        if p["phase"] == 0 and p["auto_switch"] and self.switch_ready():
            self.switch_to_rl()
        self.last_phase = self.params["phase"]
        return u

    def probe_gain(self):
        """g ∈ [0, 1]: the share of the probe applied, min(1, (t − t_switch)/switch_ramp) after a switch
        (1 without a ramp or a switch). The actor is credited with the probe applied, g·n (Eq. 3)."""
        ramp = self.params["switch_ramp"]
        if ramp <= 0 or self.switched_at < 0:
            return 1.0
        return min(1.0, (self.k - self.switched_at) * self.params["dt"] / ramp)

    def _learn_critic(self, r, V):
        """δ_t (Eq. 4) and the critic step (Eq. 5), TD(0) or with the eligibility trace."""
        p = self.params
        self.delta = float(self.td(r, V, self.V_prev, p["dt"], p["tau"]))
        if p["kappa"] > 0:
            self.e = (1.0 - p["dt"] / p["kappa"]) * self.e + p["dt"] * self.b_prev
            self.w_V = self.w_V + p["eta_V"] * p["dt"] * self.delta * self.e
        else:
            self.w_V = self.w_V + p["eta_V"] * p["dt"] * self.delta * self.b_prev

    def _advance_noise(self):
        """Exact OU step of τ_n ṅ = −n + √(2τ_n) N(t): n = a n + √(1 − a²) ξ, a = e^{−Δt/τ_n}."""
        a = math.exp(-self.params["dt"] / self.params["tau_n"])
        xi = np.array([self.rng.normal() for _ in range(self.m)])
        self.noise = a * self.noise + math.sqrt(1.0 - a * a) * xi

    def teacher(self, y):
        """The fit target for a driver's command y: s⁻¹(y/u_max) (fit_target 0) or y (fit_target 1).

        |y/u_max| is clipped to 1 − 10⁻⁶ first, so the target stays finite (|z| ≤ 7.3 for tanh)."""
        p = self.params
        if p["fit_target"] == 1:
            return y
        v = np.clip(y / p["u_max"], -1.0 + 1e-6, 1.0 - 1e-6)
        return output_inverse(v, p["output"])

    def _fit_actor(self, b, z):
        """Gradient step on E = ½‖z − W_A b‖² and the switch rule's bookkeeping."""
        p = self.params
        err = z - self.W_A @ b
        self.W_A = self.W_A + p["eps_H"] * np.outer(err, b)
        E = 0.5 * float(err @ err) / self.m
        self.fit_error = E if self.k < 2 else self.fit_error + (p["dt"] / p["fit_tau"]) * (E - self.fit_error)
        self.below_time = self.below_time + p["dt"] if self.fit_error < p["switch_threshold"] else 0.0

    def switch_ready(self):
        """The switch rule: the low-passed fit error has stayed below the threshold for switch_hold s."""
        return self.params["phase"] == 0 and self.below_time >= self.params["switch_hold"]

    def switch_to_rl(self):
        """End pre-training: propagate the actor (`propagate`) and continue in phase 1 (RL).

        Setting the parameter `phase` from 0 to 1 does the same at the start of the next step (that is
        how the unit is switched). Returns the number of basis centres whose command was negated."""
        self.params = self._resolve({**self.params, "phase": 1})
        self._switch()
        return self.flipped

    def _switch(self):
        p = self.params
        self.W_A, flipped = propagate(
            self.W_A,
            self.w_V,
            self.net,
            p["propagate_mode"],
            self.visits,
            p["propagate_opposite"],
            p["u_max"],
            p["output"],
            self.advantage,
        )
        self.W_A = self.params["switch_gain"] * self.W_A
        self.flipped = int(np.sum(flipped))
        self.switched_at = self.k
        self.noise_prev = np.zeros(self.m)  # no probe was applied in pre-training: nothing to credit
        self.last_phase = 1

    # -- inspection and state ---------------------------------------------------------------

    def inspect(self):
        """Learned weights and the last step's signals by name (the unit's local variables)."""
        return {
            "w_V": self.w_V.copy(),
            "W_A": self.W_A.copy(),
            "e": self.e.copy(),
            "visits": self.visits.copy(),
            "advantage": self.advantage.copy(),
            "n": self.noise.copy(),
            "V": np.array(self.V_prev),
            "delta": np.array(self.delta),
            "sigma": np.array(self.sigma),
            "fit_error": np.array(self.fit_error),
        }

    _ARRAYS = ("W_A", "w_V", "e", "visits", "advantage", "noise", "b_prev", "noise_prev")
    _SCALARS = ("V_prev", "delta", "sigma", "fit_error", "below_time")
    _INTEGERS = ("switched_at", "flipped", "last_phase", "k")

    def get_state(self):
        """Everything that determines future outputs, as a dict of copies (the FMU state)."""
        state = {name: getattr(self, name).copy() for name in self._ARRAYS}
        state.update({name: float(getattr(self, name)) for name in self._SCALARS})
        state.update({name: int(getattr(self, name)) for name in self._INTEGERS})
        state["rng"] = self.rng.state
        state["params"] = dict(self.params)
        return state

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        K, m = self.net.K, self.m
        shapes = {
            "W_A": (m, K),
            "w_V": (K,),
            "e": (K,),
            "visits": (K,),
            "advantage": (K,),
            "noise": (m,),
            "b_prev": (K,),
            "noise_prev": (m,),
        }
        params = resolve_params(PARAMS, state["params"], "ActorCritic")
        for name in _CONSTRUCTION_ONLY[:4]:
            if params[name] != self.params[name]:
                raise HomeoError(
                    f"ActorCritic.set_state: state has {name}={params[name]}, "
                    f"this controller {self.params[name]}"
                )
        for name in self._ARRAYS:
            setattr(self, name, check_array(f"state[{name!r}]", state[name], shapes[name]).copy())
        for name in self._SCALARS:
            setattr(self, name, float(state[name]))
        for name in self._INTEGERS:
            setattr(self, name, int(state[name]))
        self.rng.state = int(state["rng"])
        self.params = params
