"""The closed-loop linear controller y = s(((1 − γ)P + γH)x) and the designed CPG matrix P.

Shapes: x ∈ ℝⁿ sensors, y ∈ ℝᵐ motors, P, H ∈ ℝ^{m×n}, s = tanh. γ blends a designed matrix P into
a learned one H (seed Fig. 9: γ raised from small values to 1); with γ = 1 the robot runs on H alone.

A learned H comes from the correlation learner's control weights W̄ (n × m, rows sensors): H = W̄ᵀ,
normalised by its spectral radius and scaled by a gain g so that the rest state x = 0 of the loop
becomes unstable (`closed_loop_matrix`). With tanh and a one-step delay the rest state is unstable
once g·ρ(Ĥ) > 1 along the leading eigenvector; how the loop then moves is set by the angle of that
eigenvalue (`homeo.correlation.leading_angle`).

The designed matrix for the hexapod (legs 0 RR, 1 RL, 2 MR, 3 ML, 4 FR, 5 FL; joints (lift, swing);
+lift = foot up, +swing = foot forward) is

    P = kron(I₆, R(θ)) + c · kron(T, R(θ)),   R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]],

- R(θ) rotates each leg's (lift, swing) by θ per control step: on its own a leg would circle in the
  (lift, swing) plane. The positive sense makes lift lead swing by a quarter cycle (foot up while
  it moves forward, down while it pushes back): forward walking. −θ walks backward.
- T couples the legs: T_ab = +1/5 for two legs of the same tripod ({0, 3, 4}, {1, 2, 5}), −1/5 for
  legs of different tripods, 0 on the diagonal; c is the coupling strength. T = (s sᵀ − I)/5 with s
  the tripod sign vector, so its eigenvalues are 1 (along s: the tripod gait) and −1/5 (five times):
  P's leading eigenvalues are (1 + c)e^{±iθ}, i.e. the tripod gait is the pattern that grows first
  when the rest state turns unstable, and ρ(P) = 1 + c.
"""

import numpy as np

from homeo.correlation import TRIPOD_SIGN, spectral_radius
from homeo.errors import HomeoError, check_array, check_scalar
from homeo.params import Param, resolve_params


def rotation(theta):
    """R(θ), the 2 × 2 rotation of (lift, swing) by θ (lift leads swing for θ > 0)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def tripod_coupling():
    """T = (s sᵀ − I)/5: +1/5 within a tripod, −1/5 across, 0 on the diagonal (6 × 6)."""
    return (np.outer(TRIPOD_SIGN, TRIPOD_SIGN) - np.eye(6)) / 5.0


def designed_matrix(theta=0.8, c=0.5):
    """The designed CPG matrix P = kron(I₆, R(θ)) + c·kron(T, R(θ)) (12 × 12, ρ(P) = 1 + c)."""
    theta = check_scalar("theta", theta, -np.pi, np.pi)
    c = check_scalar("c", c, 0.0, 5.0)
    return np.kron(np.eye(6) + c * tripod_coupling(), rotation(theta))


def normalise(M, gain):
    """g · M / ρ(M): a matrix scaled to spectral radius g (the closed-loop gain)."""
    M = np.asarray(M, dtype=float)
    gain = check_scalar("gain", gain, 0.0, 100.0)
    rho = spectral_radius(M)
    if rho == 0:
        raise HomeoError("normalise: the matrix is zero (nothing learned yet); cannot normalise")
    return gain * M / rho


def closed_loop_matrix(W_bar, gain):
    """H = g · W̄ᵀ / ρ(W̄): the control weights as a closed-loop matrix (rows motors)."""
    return normalise(np.asarray(W_bar, dtype=float).T, gain)


PARAMS = (
    Param("gamma", 1.0, 0.0, 1.0, "blend γ: y = tanh(((1 − γ)P + γH)x); 0 = designed P only, 1 = H only"),
)


class LinearController:
    """y = tanh(((1 − γ)P + γH)x) with fixed matrices P, H (m × n) and a tunable γ.

    `step` and `step_no_learning` are the same (nothing is learned here; a `CorrelationLearner`
    next to it learns the next H). `set_matrices` replaces P and/or H during a run.
    """

    def __init__(self, n_sensors, n_motors, P=None, H=None, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(
                f"LinearController: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}"
            )
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = resolve_params(PARAMS, params, "LinearController")
        zero = np.zeros((self.m, self.n))
        self.P = check_array("P", zero if P is None else P, (self.m, self.n)).copy()
        self.H = check_array("H", zero if H is None else H, (self.m, self.n)).copy()

    def set_param(self, name, value):
        """Change one parameter during a run: γ, or the matrix P or H (the unit's tunable
        parameters)."""
        if name in ("P", "H"):
            self.set_matrices(**{name: value})
            return
        self.params = resolve_params(PARAMS, {**self.params, name: value}, "LinearController")

    def set_matrices(self, P=None, H=None):
        """Replace P and/or H (shapes checked)."""
        if P is not None:
            self.P = check_array("P", P, (self.m, self.n)).copy()
        if H is not None:
            self.H = check_array("H", H, (self.m, self.n)).copy()

    def step(self, x, y=None, r=0.0):
        """y = tanh(((1 − γ)P + γH)x); `y` and `r` (the step contract every rule shares) are not used."""
        x = check_array("x", x, (self.n,))
        g = self.params["gamma"]
        return np.tanh(((1.0 - g) * self.P + g * self.H) @ x)

    step_no_learning = step

    def inspect(self):
        """The matrices by name (the unit's parameters/locals)."""
        return {"P": self.P.copy(), "H": self.H.copy()}

    def get_state(self):
        """Everything that determines the output: P, H, γ."""
        return {"P": self.P.copy(), "H": self.H.copy(), "params": dict(self.params)}

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        self.set_matrices(state["P"], state["H"])
        self.params = resolve_params(PARAMS, state["params"], "LinearController")
