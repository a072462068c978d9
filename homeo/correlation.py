"""Reward-weighted sensor–motor correlation in readable numpy (seed Eqs. 13–15).

Shapes: x ∈ ℝⁿ sensors, y ∈ ℝᵐ motors, W, W̄ ∈ ℝ^{n×m} — rows are sensors, columns motors, as in
the seed's Fig. 4. The closed-loop controller uses the transpose, H = g·W̄ᵀ/ρ(W̄)
(`homeo.linear_controller.closed_loop_matrix`).

Every average ⟨·⟩ is a sliding (exponential) average with time constant τ_W steps,

    ⟨a⟩_k = ⟨a⟩_{k−1} + α_k (a_k − ⟨a⟩_{k−1}),   α_k = max(1/k, 1/τ_W),                 (Eq. 13)

where k counts the samples seen. The 1/k start makes the first τ_W samples a plain mean, so no
average is biased towards its zero start, and with τ_W ≥ N the result after N samples is exactly the
window's mean (which the tests compare with `numpy.corrcoef`).

The correlation (Eq. 13) and its reward-weighted form (Eq. 14) are, with deviations from the sliding
means x̃ = x − ⟨x⟩, ỹ = y − ⟨y⟩ and the reward weight ρ_t (ρ = r⁺ = max(r, 0) by default),

    W_ij = ⟨x̃_i ỹ_j⟩ / √(⟨x̃_i²⟩⟨ỹ_j²⟩)                                                    (Eq. 13)
    W_ij = ⟨ρ x̃_i ỹ_j⟩ / √(⟨x̃_i²⟩⟨ỹ_j²⟩)                                                  (Eq. 14)

computed from sliding raw moments, e.g. ⟨ρ x̃ ỹᵀ⟩ = ⟨ρxyᵀ⟩ − ⟨ρx⟩⟨y⟩ᵀ − ⟨x⟩⟨ρy⟩ᵀ + ⟨ρ⟩⟨x⟩⟨y⟩ᵀ
(algebraically the same as averaging the products of deviations from the final means). Only the
numerator is weighted, so Eq. 14 is **not bounded by ±1** (as printed); with ρ ≡ 1 it is Eq. 13.
Where a variance is zero W is 0. The control weights are the smoothed correlation

    W̄ ← W̄ + ε_W (W − W̄)                                                                 (Eq. 15)

Options (each a parameter, default = the seed's formula):

- `lag` k pairs x_{t−k} with y_t. With k = 0 the correlation of a servo's angle with its own command
  is nearly symmetric, H's leading eigenvalue is real and the closed loop latches into a posture; a lag
  of about a fifth of the exploration's cycle turns the same data into a rotation (a phase advance
  "sensor now → command k steps later") so the loop oscillates.
- `centre_reward` subtracts the sliding mean of the weight, ρ − ⟨ρ⟩. With an uncentred r⁺ that is
  nearly independent of the products, Eq. 14 ≈ ⟨r⁺⟩·(Eq. 13); centring keeps only what the reward
  distinguishes (it exists to test that hypothesis; it did not walk in the prototype).
  `centre_reward` = 2 subtracts the mean over every sample so far (the whole episode) instead.
- `reward_window` w weighs each pair by ρ of the mean reward over the w steps it starts (the net
  forward displacement of that stretch / its duration) instead of its own step's r: a per-step r⁺
  also pays the forward surge inside every gait cycle, backward gaits included.
- `rectify` = 0 uses the signed reward r instead of r⁺.
- `reward_weighted` = 0 gives Eq. 13 (no reward).
- `eps_W` sets how long the control weights remember (1/ε_W steps).

Besides W̄ the learner keeps `W_best`, W̄ at the step where the sliding (τ_W) mean reward was
highest (the best-rewarded stretch instead of the last).

Diagnostics for any closed-loop matrix H: `leading_angle` (≈ 0: the loop latches; 0.5–1.0 rad: it
oscillates) and `tripod_structure` (the sign of the leg-to-leg couplings within and across the two
tripods).
"""

import numpy as np

from homeo.errors import HomeoError, check_array, check_scalar
from homeo.params import Param, resolve_params

# The robot's documented leg order: 0 RR, 1 RL, 2 MR, 3 ML, 4 FR, 5 FL; 2 joints (lift, swing) each.
TRIPOD_A = (0, 3, 4)
TRIPOD_B = (1, 2, 5)
TRIPOD_SIGN = np.array([1.0 if leg in TRIPOD_A else -1.0 for leg in range(6)])

MAX_LAG = 100
MAX_WINDOW = 1000

# ---------------------------------------------------------------------------------------------
# The equations as functions of whole records (the reference the incremental learner must match)
# ---------------------------------------------------------------------------------------------


def sliding_rates(N, tau_W):
    """The rates α_k = max(1/k, 1/τ_W) for samples k = 1..N (Eq. 13's sliding average)."""
    k = np.arange(1, N + 1, dtype=float)
    return np.maximum(1.0 / k, 1.0 / tau_W)


def sliding_average(a, tau_W):
    """⟨a⟩ after every sample of the record `a` (first axis = time), with time constant τ_W."""
    a = np.asarray(a, dtype=float)
    out = np.empty_like(a)
    mean = np.zeros(a.shape[1:])
    for k, alpha in enumerate(sliding_rates(len(a), tau_W)):
        mean = mean + alpha * (a[k] - mean)
        out[k] = mean
    return out


def correlation(x, y, tau_W, rho=None):
    """Eq. 13 (ρ = None) or Eq. 14 (ρ the per-sample reward weight) after the whole record.

    x: (N, n), y: (N, m), ρ: (N,). Returns W (n × m), rows sensors, columns motors.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rho = np.ones(len(x)) if rho is None else np.asarray(rho, dtype=float)
    mom = _Moments(x.shape[1], y.shape[1])
    for alpha, xk, yk, rk in zip(sliding_rates(len(x), tau_W), x, y, rho):
        mom.update(alpha, xk, yk, rk)
    return mom.W()


def reward_weight(r, rectify=True):
    """ρ = r⁺ = max(r, 0) (Eq. 14), or the signed r when `rectify` is false."""
    if not rectify:
        return r
    return r if r > 0.0 else 0.0


class _Moments:
    """The sliding raw moments from which Eqs. 13–14 are formed."""

    NAMES = ("mx", "my", "mxx", "myy", "mr", "mrx", "mry", "mrxy")

    def __init__(self, n, m):
        self.mx, self.my = np.zeros(n), np.zeros(m)
        self.mxx, self.myy = np.zeros(n), np.zeros(m)
        self.mr, self.mrx, self.mry = 0.0, np.zeros(n), np.zeros(m)
        self.mrxy = np.zeros((n, m))

    def update(self, alpha, x, y, rho):
        self.mx = self.mx + alpha * (x - self.mx)
        self.my = self.my + alpha * (y - self.my)
        self.mxx = self.mxx + alpha * (x * x - self.mxx)
        self.myy = self.myy + alpha * (y * y - self.myy)
        self.mr = self.mr + alpha * (rho - self.mr)
        self.mrx = self.mrx + alpha * (rho * x - self.mrx)
        self.mry = self.mry + alpha * (rho * y - self.mry)
        self.mrxy = self.mrxy + alpha * (rho * np.outer(x, y) - self.mrxy)

    def W(self):
        """⟨ρ x̃ ỹᵀ⟩ / √(⟨x̃²⟩⟨ỹ²⟩ᵀ), 0 where a variance vanishes (Eqs. 13–14)."""
        cov = (
            self.mrxy
            - np.outer(self.mrx, self.my)
            - np.outer(self.mx, self.mry)
            + self.mr * np.outer(self.mx, self.my)
        )
        var_x = np.maximum(self.mxx - self.mx * self.mx, 0.0)
        var_y = np.maximum(self.myy - self.my * self.my, 0.0)
        den = np.sqrt(np.outer(var_x, var_y))
        return np.divide(cov, den, out=np.zeros_like(cov), where=den > 1e-12)

    def state(self):
        return {k: np.array(getattr(self, k), dtype=float) for k in self.NAMES}

    def load(self, state):
        for k in self.NAMES:
            v = np.array(state[k], dtype=float)
            setattr(self, k, float(v) if k == "mr" else v.copy())


# ---------------------------------------------------------------------------------------------
# The learner (controller contract; inputs x, y, r)
# ---------------------------------------------------------------------------------------------

PARAMS = (
    Param("tau_W", 500.0, 1.0, 1e7, "time constant τ_W (control steps) of the sliding averages (Eq. 13)"),
    Param("eps_W", 1e-4, 0.0, 1.0, "rate ε_W of the smoothed control weights W̄ (Eq. 15)"),
    Param(
        "lag",
        0,
        0,
        MAX_LAG,
        "pair x_{t−lag} with y_t; 0 is the seed's formula (see module doc)",
        integer=True,
    ),
    Param("reward_weighted", 1, 0, 1, "1: Eq. 14 (weight ρ from r); 0: Eq. 13 (no reward)", integer=True),
    Param("rectify", 1, 0, 1, "1: ρ = r⁺ = max(r, 0) as printed; 0: the signed reward r", integer=True),
    Param(
        "centre_reward",
        0,
        0,
        2,
        "use ρ − ⟨ρ⟩ instead of ρ: 0 no, 1 ⟨ρ⟩ sliding (τ_W), 2 ⟨ρ⟩ over every sample so far",
        integer=True,
    ),
    Param(
        "reward_window",
        1,
        1,
        MAX_WINDOW,
        "weigh each pair by ρ of the mean reward over the window of steps it starts (1: its own r)",
        integer=True,
    ),
    Param("learning", 1, 0, 1, "1: update the averages and W̄ every step; 0: frozen", integer=True),
)

_CONSTRUCTION_ONLY = ("lag", "reward_window")


class CorrelationLearner:
    """Learns W (Eq. 13/14) and W̄ (Eq. 15) from the observed (x_t, y_t, r_t); it drives nothing.

    `step(x, y, r)` learns and returns W̄ (a copy) — the step contract every rule shares, the
    observer's y being the motor commands it sees; `inspect()` gives W, W̄ and the closed-loop
    diagnostics are functions of this module. Parameters: `PARAMS`; `params` holds their values.
    """

    def __init__(self, n_sensors, n_motors, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(
                f"CorrelationLearner: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}"
            )
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = resolve_params(PARAMS, params, "CorrelationLearner")
        n, m = self.n, self.m
        self.moments = _Moments(n, m)
        self.W = np.zeros((n, m))
        self.W_bar = np.zeros((n, m))
        lag, w = self.params["lag"], self.params["reward_window"]
        self.x_hist = np.zeros((lag + w, n))  # x_{t−lag−w+1} … x_t, newest last
        self.y_hist = np.zeros((w, m))  # y_{t−w+1} … y_t
        self.r_hist = np.zeros(w)  # r_{t−w+1} … r_t
        self.r_sum = 0.0  # running Σ r_hist (reward_window > 1)
        self.r_mean = 0.0  # ⟨ρ⟩ for the centred option
        self.rho = 0.0  # the weight ρ of the last pair learned from
        self.r_avg = 0.0  # sliding (τ_W) mean of the reward the pairs were weighed by
        self.r_best = -np.inf  # the highest r_avg after τ_W pairs, and W̄ at that step
        self.W_best = np.zeros((n, m))
        self.k = 0  # steps observed
        self.samples = 0  # (x_{t−lag}, y_t) pairs learned from

    def set_param(self, name, value):
        """Change one parameter during a run (they are the unit's tunable parameters)."""
        if name in _CONSTRUCTION_ONLY:
            raise HomeoError(f"CorrelationLearner parameter {name}: only used at construction")
        self.params = resolve_params(PARAMS, {**self.params, name: value}, "CorrelationLearner")

    def weight(self, r, alpha):
        """The reward weight ρ_t of Eq. 14 with the documented options (updates ⟨ρ⟩)."""
        p = self.params
        if not p["reward_weighted"]:
            return 1.0
        rho = reward_weight(r, p["rectify"])
        if p["centre_reward"]:
            rate = alpha if p["centre_reward"] == 1 else 1.0 / self.samples
            self.r_mean += rate * (rho - self.r_mean)
            rho = rho - self.r_mean
        return rho

    def step(self, x, y=None, r=0.0):
        """Observe (x_t, y_t, r_t); learn from the pair (x_{t−lag}, y_t) weighted by ρ(r_t).

        With `reward_window` w > 1 the pair (x_{s−lag}, y_s) is learned w − 1 steps late, at
        t = s + w − 1, weighted by ρ(r̄_s), r̄_s = (r_s + … + r_t)/w: the mean forward speed over the
        w steps that begin with y_s (a running sum, the same additions as the C unit).
        """
        x = check_array("x", x, (self.n,))
        y = check_array("y", y, (self.m,))
        r = check_scalar("r", r)
        lag, w = self.params["lag"], self.params["reward_window"]
        self.x_hist = np.vstack([self.x_hist[1:], x])
        if w > 1:
            self.r_sum = self.r_sum + r - self.r_hist[0]
            self.y_hist = np.vstack([self.y_hist[1:], y])
            self.r_hist = np.append(self.r_hist[1:], r)
        self.k += 1
        if self.params["learning"] and self.k >= lag + w:
            r_bar, y_old = (r, y) if w == 1 else (self.r_sum / w, self.y_hist[0])
            self.samples += 1
            alpha = max(1.0 / self.samples, 1.0 / self.params["tau_W"])
            rho = self.weight(r_bar, alpha)
            self.rho = rho
            self.moments.update(alpha, self.x_hist[0], y_old, rho)
            self.W = self.moments.W()
            self.W_bar = self.W_bar + self.params["eps_W"] * (self.W - self.W_bar)
            self.remember_best(r_bar, alpha)
        return self.W_bar.copy()

    def step_no_learning(self, x, y=None, r=0.0):
        """W̄ as it is (a copy): the learner observes nothing without learning (step contract)."""
        return self.W_bar.copy()

    def remember_best(self, r_bar, alpha):
        """Keep W̄ of the best-rewarded stretch: W_best = W̄ at the step where the sliding (τ_W) mean
        reward was highest, counted once τ_W pairs have been seen."""
        self.r_avg = self.r_avg + alpha * (r_bar - self.r_avg)
        if self.samples >= self.params["tau_W"] and self.r_avg > self.r_best:
            self.r_best = self.r_avg
            self.W_best = self.W_bar.copy()

    def inspect(self):
        """The learned matrices by name (they become the unit's local variables)."""
        return {"W": self.W.copy(), "W_bar": self.W_bar.copy(), "W_best": self.W_best.copy()}

    def get_state(self):
        """Everything that determines future results, as a dict of copies (the FMU state)."""
        return {
            "moments": self.moments.state(),
            "W": self.W.copy(),
            "W_bar": self.W_bar.copy(),
            "x_hist": self.x_hist.copy(),
            "y_hist": self.y_hist.copy(),
            "r_hist": self.r_hist.copy(),
            "r_sum": self.r_sum,
            "W_best": self.W_best.copy(),
            "r_avg": self.r_avg,
            "r_best": self.r_best,
            "r_mean": self.r_mean,
            "rho": self.rho,
            "k": self.k,
            "samples": self.samples,
            "params": dict(self.params),
        }

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        n, m = self.n, self.m
        params = resolve_params(PARAMS, state["params"], "CorrelationLearner")
        lag, w = params["lag"], params["reward_window"]
        self.x_hist = check_array("state['x_hist']", state["x_hist"], (lag + w, n)).copy()
        self.y_hist = check_array("state['y_hist']", state["y_hist"], (w, m)).copy()
        self.r_hist = check_array("state['r_hist']", state["r_hist"], (w,)).copy()
        self.W_best = check_array("state['W_best']", state["W_best"], (n, m)).copy()
        self.r_sum, self.r_avg, self.r_best = (float(state[k]) for k in ("r_sum", "r_avg", "r_best"))
        self.W = check_array("state['W']", state["W"], (n, m)).copy()
        self.W_bar = check_array("state['W_bar']", state["W_bar"], (n, m)).copy()
        mom = state["moments"]
        for k, shape in (
            ("mx", (n,)),
            ("my", (m,)),
            ("mxx", (n,)),
            ("myy", (m,)),
            ("mr", ()),
            ("mrx", (n,)),
            ("mry", (m,)),
            ("mrxy", (n, m)),
        ):
            check_array(f"state['moments'][{k!r}]", mom[k], shape)
        self.moments.load(mom)
        self.r_mean, self.rho = float(state["r_mean"]), float(state["rho"])
        self.k, self.samples = int(state["k"]), int(state["samples"])
        self.params = params


# ---------------------------------------------------------------------------------------------
# Diagnostics of a closed-loop matrix H (m × n)
# ---------------------------------------------------------------------------------------------


def leading_eigenvalue(H):
    """The eigenvalue of H of largest modulus (of a complex pair, the one with Im ≥ 0)."""
    H = np.asarray(H, dtype=float)
    lam = np.linalg.eigvals(H)
    top = np.max(np.abs(lam))
    lead = lam[np.abs(lam) >= top * (1 - 1e-9)]
    return complex(lead[np.argmax(lead.imag)])


def leading_angle(H):
    """|arg λ₁| ∈ [0, π] of the leading eigenvalue: ≈ 0 latches, 0.5–1.0 rad oscillates."""
    return float(abs(np.angle(leading_eigenvalue(H))))


def spectral_radius(H):
    """ρ(H) = max |λ|."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(H, dtype=float)))))


def leg_couplings(H):
    """The 6 × 6 matrix s_ab of how leg b's (lift, swing) drives leg a's, relative to a leg's self-loop.

    s_ab = ⟨H_ab, B̄⟩_F / ‖B̄‖²_F with H_ab the 2 × 2 block (motors of leg a, sensors of leg b) and B̄
    the mean of the six diagonal blocks; for P = kron(I + cT, R) this recovers I + cT exactly.
    """
    H = check_array("H", H, (12, 12))
    blocks = H.reshape(6, 2, 6, 2).transpose(0, 2, 1, 3)  # blocks[a, b] = H[2a:2a+2, 2b:2b+2]
    B = np.mean([blocks[a, a] for a in range(6)], axis=0)
    norm = np.sum(B * B)
    if norm == 0:
        return np.zeros((6, 6))
    return np.einsum("abij,ij->ab", blocks, B) / norm


def tripod_structure(H):
    """The tripod sign structure of a 12 × 12 closed-loop matrix (legs in the documented order).

    Returns a dict: `same` and `cross`, the mean coupling s_ab (see `leg_couplings`) between distinct
    legs of the same tripod and of different tripods; `agreement`, the fraction of the 30 ordered leg
    pairs whose sign of s_ab is the tripod's (+ same, − cross); `is_tripod` (all 30 agree).
    """
    s = leg_couplings(H)
    same_mask = np.outer(TRIPOD_SIGN, TRIPOD_SIGN) > 0
    off = ~np.eye(6, dtype=bool)
    expected = np.where(same_mask, 1.0, -1.0)
    agree = np.sign(s[off]) == expected[off]
    return {
        "same": float(np.mean(s[same_mask & off])),
        "cross": float(np.mean(s[~same_mask])),
        "agreement": float(np.mean(agree)),
        "is_tripod": bool(np.all(agree)),
    }


def sign_agreement(A, B, tol=1e-9):
    """Fraction of the entries with |B| > tol·max|B| where sign(A) = sign(B)."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    mask = np.abs(B) > tol * np.max(np.abs(B))
    return float(np.mean(np.sign(A[mask]) == np.sign(B[mask])))


def rotation_sense(H):
    """The sense of rotation H carries: cos between the antisymmetric parts of H and of the designed
    matrix P = kron(I₆ + cT, R(θ)) (θ > 0, c = 0.5), in [−1, 1].

    P − Pᵀ = 2 sin θ · kron(I₆ + cT, J), J = [[0, −1], [1, 0]]: every leg's (lift, swing) turning in
    the sense where lift leads swing (forward walking), the legs coupled as the tripods are. +: H
    turns P's way (the loop walks forward); −: the opposite sense (H and Hᵀ differ only in this sign);
    ≈ 0: no rotation (the loop latches). A prediction from the matrix alone, before any closed loop.
    """
    H = check_array("H", H, (12, 12))
    T = (np.outer(TRIPOD_SIGN, TRIPOD_SIGN) - np.eye(6)) / 5.0
    A_P = np.kron(np.eye(6) + 0.5 * T, np.array([[0.0, -1.0], [1.0, 0.0]]))
    A = H - H.T
    norm = np.linalg.norm(A) * np.linalg.norm(A_P)
    return float(np.sum(A * A_P) / norm) if norm > 0 else 0.0


def describe(H):
    """The diagnostics reported for every learned H: ρ, λ₁, its angle, the tripod structure."""
    lam = leading_eigenvalue(H)
    return {
        "spectral_radius": spectral_radius(H),
        "leading_eigenvalue": [lam.real, lam.imag],
        "leading_angle": leading_angle(H),
        "rotation_sense": rotation_sense(H),
        **{f"tripod_{k}": v for k, v in tripod_structure(H).items()},
    }
