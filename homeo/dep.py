"""Differential extrinsic plasticity (DEP, Der & Martius 2015) in readable numpy.

R. Der and G. Martius, "Novel plasticity rule can explain the development of sensorimotor
intelligence", PNAS 112(45), E6224–E6232 (2015). A controller y = tanh(C x + h) whose matrix is
learned from the *velocities* of the sensors, through the world: what the body does to the
sensors (ẋ) is mapped back by an inverse model M into motor space and correlated with an earlier
sensor velocity. Shapes: x ∈ ℝⁿ sensors, y ∈ ℝᵐ motors, C ∈ ℝ^{m×n}, h ∈ ℝᵐ, A ∈ ℝ^{n×m} (the
forward model x_{t+1} ≈ A y_t; M = Aᵀ is its inverse, exactly so for A = I when the sensors are the
motors' own joint angles, the paper's case and this robot's).

One control step t, after x_t is observed (ẋ_t = x_t − x_{t−1}, θ = `timedist`):

    C̃ ← C̃ + u (M ẋ_t ẋ_{t−θ}ᵀ − C̃)          the DEP rule, τ dC̃/dt = M ẋ ẋ_{t−θ}ᵀ − C̃     (paper Eq. 5)
    C = κ C̃ / ‖C̃ A‖                          normalisation: globally (Frobenius norm) or per
                                               motor (norm of row i of C̃ A), `norm` 0 / 1
    h ← h − clip(ε_h y_{t−1}, ±0.05) − 0.001 h  bias: pushes the mean command towards 0
    y_t = tanh(C x_t + h)                                                              (paper Eq. 1)
    A ← A + clip(ε_A ẋ_t ξᵀ, ±0.05),  ξ = ẏ_{t−1} − Aᵀ ẋ_t,  ẏ_{t−1} = y_{t−1} − y_{t−2}
                                               the inverse model by LMS (ε_A = 0: A stays I)

u = 1/τ (in control steps) is `urate`, κ is `kappa`. The rule learns once θ + 1 sensor velocities
are known (k ≥ θ + 1); before that y = tanh(C₀ x + h) with C₀ = `C_init`·I normalised the same way
(0: y = 0 until the first update). The normalisation and the bias law are those of the public
reference implementation (LpzRobots, selforg/controller/dep.cpp; read for facts, nothing copied):
there the per-motor gain is 0.3·synboost, here it is κ itself.

What makes DEP different from homeokinesis (`homeo.homeokinetic`): no gradient and no error
to minimise — C is a short-memory correlation of sensor velocities, renormalised every step, so a
mode that the body's physics passes from one joint to another is amplified by the controller.
"""

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.params import Param, resolve_params

PARAMS = (
    Param("urate", 0.05, 0.0, 1.0, "update rate u = 1/τ of C̃ per control step (DEP rule, Eq. 5)"),
    Param("kappa", 1.4, 0.0, 100.0, "gain κ: ‖C A‖ after normalisation (Frobenius, or per row)"),
    Param("norm", 0, 0, 1, "0: normalise C̃ A globally (Frobenius); 1: each motor's row", integer=True),
    Param(
        "timedist", 1, 1, 20, "θ: the earlier velocity of the rule is ẋ_{t−θ} (control steps)", integer=True
    ),
    Param("eps_h", 0.0, 0.0, 5.0, "rate of the bias law h ← h − clip(ε_h y_{t−1}, ±0.05) − 0.001 h"),
    Param("eps_A", 0.0, 0.0, 5.0, "rate of the inverse-model LMS (0: A stays the identity)"),
    Param("C_init", 0.0, -10.0, 10.0, "C̃₀ = C_init·I before the first update"),
    Param("reg", 1e-12, 0.0, 1.0, "added to the norm before dividing (the normalisation's safeguard)"),
    Param("learning", 1, 0, 1, "1: learn C̃, h (and A) every step; 0: fixed controller", integer=True),
)

H_CLIP = 0.05  # per-step bound of the bias change (reference implementation)
H_DECAY = 0.001  # the bias's forgetting per step
A_CLIP = 0.05  # per-element bound of a model update


def dep_update(C_tilde, A, dx_now, dx_then, urate):
    """One step of the DEP rule: C̃ + u (Aᵀ ẋ_t ẋ_{t−θ}ᵀ − C̃) (paper Eq. 5, Euler step of 1/u)."""
    return C_tilde + urate * (np.outer(A.T @ dx_now, dx_then) - C_tilde)


def normalise(C_tilde, A, kappa, per_motor, reg=1e-12):
    """C = κ C̃ / ‖C̃ A‖: the Frobenius norm of C̃ A (`per_motor` False) or, row by row, the norm of
    row i of C̃ A (True); `reg` keeps a zero C̃ at zero."""
    CA = C_tilde @ A
    if per_motor:
        return kappa * C_tilde / (np.sqrt((CA * CA).sum(axis=1)) + reg)[:, None]
    return kappa * C_tilde / (np.sqrt((CA * CA).sum()) + reg)


def bias_update(h, y_prev, eps_h):
    """h − clip(ε_h y_{t−1}, ±0.05) − 0.001 h."""
    return h - np.clip(eps_h * y_prev, -H_CLIP, H_CLIP) - H_DECAY * h


def model_update(A, dx_now, dy_prev, eps_A):
    """The inverse model Aᵀ ẋ_t ≈ ẏ_{t−1} by LMS: A + clip(ε_A ẋ_t ξᵀ, ±0.05), ξ = ẏ_{t−1} − Aᵀ ẋ_t."""
    xi = dy_prev - A.T @ dx_now
    return A + np.clip(eps_A * np.outer(dx_now, xi), -A_CLIP, A_CLIP)


class DEP:
    """The DEP controller (LpzRobots contract): `step(x, y, r) -> y` learns, `step_no_learning`
    does not; `y` and `r` are the shared step contract's and are not used (DEP needs no reward).
    Attributes `C` (the acting, normalised matrix), `C_tilde` (the correlation it is normalised
    from), `h` and `A` (the model)."""

    def __init__(self, n_sensors, n_motors, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(f"DEP: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}")
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = resolve_params(PARAMS, params, "DEP")
        p = self.params
        self.C_tilde = p["C_init"] * np.eye(self.m, self.n)
        self.A = np.eye(self.n, self.m)
        self.C = self._normalised()
        self.h = np.zeros(self.m)
        # x_t, x_{t−1}, …, x_{t−θ−1} and y_{t−1}, y_{t−2}, y_{t−3} (newest first; y_t once acted)
        self.x_hist = np.zeros((p["timedist"] + 2, self.n))
        self.y_hist = np.zeros((3, self.m))
        self.k = 0

    def _normalised(self):
        p = self.params
        return normalise(self.C_tilde, self.A, p["kappa"], p["norm"] == 1, p["reg"])

    def set_param(self, name, value):
        """Change one parameter during a run (they are a unit's tunable parameters)."""
        if name in ("timedist", "C_init"):
            raise HomeoError(f"DEP parameter {name}: only used at construction")
        self.params = resolve_params(PARAMS, {**self.params, name: value}, "DEP")

    def step(self, x, y=None, r=0.0):
        """One control step with learning (the module docstring's steps); returns y_t."""
        x = check_array("x", x, (self.n,))
        self._remember(x)
        p = self.params
        if p["learning"] and self.k >= p["timedist"] + 1:
            xh = self.x_hist
            theta = p["timedist"]
            self.C_tilde = dep_update(
                self.C_tilde, self.A, xh[0] - xh[1], xh[theta] - xh[theta + 1], p["urate"]
            )
            self.C = self._normalised()
            self.h = bias_update(self.h, self.y_hist[0], p["eps_h"])
        y_t = self._act(x)
        if p["learning"] and p["eps_A"] > 0 and self.k >= 3:  # ẏ_{t−1} needs y_{t−2}
            yh = self.y_hist  # y_t, y_{t−1}, y_{t−2}
            self.A = model_update(self.A, self.x_hist[0] - self.x_hist[1], yh[1] - yh[2], p["eps_A"])
        return y_t

    def step_no_learning(self, x, y=None, r=0.0):
        """One control step without learning: y_t = tanh(C x_t + h)."""
        x = check_array("x", x, (self.n,))
        self._remember(x)
        return self._act(x)

    def _remember(self, x):
        self.x_hist = np.vstack([x[None, :], self.x_hist[:-1]])

    def _act(self, x):
        y = np.tanh(self.C @ x + self.h)
        self.y_hist = np.vstack([y[None, :], self.y_hist[:-1]])
        self.k += 1
        return y

    def inspect(self):
        """The learned matrices by name (a unit's local variables)."""
        return {"C": self.C.copy(), "C_tilde": self.C_tilde.copy(), "h": self.h.copy(), "A": self.A.copy()}

    def get_state(self):
        """Everything that determines future outputs, as a dict of copies."""
        return {
            "C_tilde": self.C_tilde.copy(),
            "C": self.C.copy(),
            "h": self.h.copy(),
            "A": self.A.copy(),
            "x_hist": self.x_hist.copy(),
            "y_hist": self.y_hist.copy(),
            "k": self.k,
            "params": dict(self.params),
        }

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        n, m = self.n, self.m
        params = resolve_params(PARAMS, state["params"], "DEP")
        for name, shape in (
            ("C_tilde", (m, n)),
            ("C", (m, n)),
            ("h", (m,)),
            ("A", (n, m)),
            ("x_hist", (params["timedist"] + 2, n)),
            ("y_hist", (3, m)),
        ):
            setattr(self, name, check_array(f"state[{name!r}]", state[name], shape).copy())
        self.k = int(state["k"])
        self.params = params
