"""Homeokinesis with the extended world model, in sensor space (the Sox rule) in readable numpy.

Shapes: x ∈ ℝⁿ sensors, y ∈ ℝᵐ motors, C ∈ ℝ^{m×n}, h ∈ ℝᵐ, A ∈ ℝ^{n×m}, S ∈ ℝ^{n×n}, b ∈ ℝⁿ, g = tanh.

The world model has a sensor term, x_t ≈ A y_{t−1} + S x_{t−1} + b, so the linear response of the
whole sensorimotor loop to a change of x_{t−1} is L = ∂x_t/∂x_{t−1} = A G′ C + S (n×n), and the
time-loop error is taken in sensor space: the prediction error ξ propagated back one step, v = L⁻¹ξ
(the motor-space rule `homeo.homeokinetic` maps ξ into motor space first and inverts R = CD there).

One control step t, after x_t is observed, with x_{t−1}, y_{t−1} stored from the step before:

    ξ = x_t − (A y_{t−1} + S x_{t−1} + b)       prediction error, actual minus predicted
    z = C x_{t−1} + h,  g = tanh z,  G′ = diag(1 − g²)
    L = A G′ C + S                              the loop's linear response at t−1
    P = LLᵀ + λI,  χ = P⁻¹ξ,  v = Lᵀχ           regularised v = L⁻¹ξ (exact for λ = 0)
    E_λ = vᵀv                                   the time-loop error in sensor space
    μ = P⁻¹Lv,  ρ = (Aᵀ(μ − χ) ∘ Cv + Aᵀχ ∘ CLᵀμ) ∘ g ∘ g′
    ΔC = ε_C [G′(Aᵀ(μ − χ) vᵀ + Aᵀχ (Lᵀμ)ᵀ) − 2ρ x_{t−1}ᵀ],   Δh = −2 ε_C ρ
    A += ε_A ξ y_{t−1}ᵀ,  S += ε_S ξ x_{t−1}ᵀ,  b += ε_A ξ      the model, by LMS
    y_t = tanh(C x_t + h)

Derivation (ξ, A, S, x_{t−1} held fixed; C enters L directly and through g′(z)). Differentiating
v = LᵀP⁻¹ξ gives −½ ∂E_λ/∂L = Γ = (μ − χ)vᵀ + χ(Lᵀμ)ᵀ. Then dL = A G′ dC + A diag(g″∘dz) C with
dz = dC x + dh and g″ = −2 g g′, so with κ_i = (AᵀΓCᵀ)_ii = (Aᵀ(μ − χ) ∘ Cv + Aᵀχ ∘ CLᵀμ)_i:
−½ ∂E_λ/∂C = G′AᵀΓ + (κ∘g″) xᵀ and −½ ∂E_λ/∂h = κ∘g″, which is the ΔC, Δh above with ρ = κ∘g∘g′.
For λ = 0, μ = χ = L⁻ᵀv and the update is ΔC = ε_C [(G′Aᵀχ) vᵀ − 2ρxᵀ], ρ = Aᵀχ ∘ Cv ∘ g ∘ g′.
`homeo.symbolic.sox` derives the same with CasADi.

Relation to the motor-space rule: with S = 0, n = m, λ = 0 and an orthogonal A (e.g. A = I),
ν = (CA)⁻¹(A⁻¹ξ ⊘ g′) = A⁻¹v, so E is the same function of C, h and both rules give the same ΔC, Δh;
for a general A, E_sensor = ‖Aν‖² ≠ ‖ν‖² = E_motor and the rules differ.

Safeguards (the names of `homeo.homeokinetic` where they apply): the controller sees ξ clipped to
±xi_clip element-wise (the model learns from the unclipped ξ); g, g′ are evaluated at
clip(z, ±z_clip) and the g″ term is dropped where the clip is active, so the update stays the exact
gradient of the error actually computed; the increments (after the rates) are clipped element-wise
to ±dC_clip (C), ±dh_clip (h) and ±dA_clip (A, S and b).
"""

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.params import Param, resolve_params
from homeo.rng import uniform_pm1

# ---------------------------------------------------------------------------------------------
# The rule as functions of its quantities
# ---------------------------------------------------------------------------------------------


def _check_update_args(C, h, A, S, x, xi):
    C = np.asarray(C, dtype=float)
    if C.ndim != 2:
        raise HomeoError(f"C: expected a 2-D array of shape (m, n), got shape {C.shape}")
    m, n = C.shape
    return (
        check_array("C", C, (m, n)),
        check_array("h", h, (m,)),
        check_array("A", A, (n, m)),
        check_array("S", S, (n, n)),
        check_array("x", x, (n,)),
        check_array("xi", xi, (n,)),
    )


def _activation(C, h, x, z_clip):
    """z = Cx + h; g and g′ = 1 − g² at clip(z, ±z_clip); `active` marks where the clip is not."""
    z = C @ x + h
    g = np.tanh(np.clip(z, -z_clip, z_clip))
    return g, 1.0 - g * g, np.abs(z) < z_clip


def loop_response(C, h, A, S, x, z_clip=np.inf):
    """L = A G′ C + S, G′ = diag(g′(Cx + h)): the sensorimotor loop's linear response (n×n)."""
    C, h, A, S, x, _ = _check_update_args(C, h, A, S, x, np.zeros(len(S)))
    _, gp, _ = _activation(C, h, x, z_clip)
    return A @ (gp[:, None] * C) + S


def time_loop_error(C, h, A, S, x, xi, lam=0.0, z_clip=np.inf):
    """The sensor-space time-loop error E = ‖L⁻¹ξ‖² (λ = 0) or E_λ = ‖Lᵀ(LLᵀ + λI)⁻¹ξ‖²."""
    C, h, A, S, x, xi = _check_update_args(C, h, A, S, x, xi)
    L = loop_response(C, h, A, S, x, z_clip)
    if lam == 0.0:
        v = np.linalg.solve(L, xi)
    else:
        v = L.T @ np.linalg.solve(L @ L.T + lam * np.eye(len(xi)), xi)
    return float(v @ v)


def exact_update(C, h, A, S, x, xi, lam, z_clip=np.inf):
    """Exact −½ ∂E_λ/∂C and −½ ∂E_λ/∂h, holding ξ, A, S, x fixed: returns (dC, dh).

    P = LLᵀ + λI, χ = P⁻¹ξ, v = Lᵀχ, μ = P⁻¹Lv, ρ = (Aᵀ(μ − χ) ∘ Cv + Aᵀχ ∘ CLᵀμ) ∘ g ∘ g′:
        dC = G′(Aᵀ(μ − χ) vᵀ + Aᵀχ (Lᵀμ)ᵀ) − 2ρxᵀ,   dh = −2ρ   (the module docstring's ΔC, Δh).
    ρ is set to 0 where |z| ≥ z_clip (g′ is constant there).
    """
    C, h, A, S, x, xi = _check_update_args(C, h, A, S, x, xi)
    g, gp, active = _activation(C, h, x, z_clip)
    L = A @ (gp[:, None] * C) + S
    P = L @ L.T + lam * np.eye(len(xi))
    chi = np.linalg.solve(P, xi)
    v = L.T @ chi
    mu = np.linalg.solve(P, L @ v)
    a_diff, a_chi, Lt_mu = A.T @ (mu - chi), A.T @ chi, L.T @ mu
    rho = np.where(active, (a_diff * (C @ v) + a_chi * (C @ Lt_mu)) * g * gp, 0.0)
    dC = gp[:, None] * (np.outer(a_diff, v) + np.outer(a_chi, Lt_mu)) - 2.0 * np.outer(rho, x)
    return dC, -2.0 * rho


def prediction_error(A, S, b, x, x_prev, y_prev):
    """ξ = x_t − (A y_{t−1} + S x_{t−1} + b): actual minus predicted by the extended model."""
    return x - (A @ y_prev + S @ x_prev + b)


# ---------------------------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------------------------

PARAMS = (
    Param("eps_C", 0.1, 0.0, 10.0, "learning rate ε_C of the controller C, h (ΔC, Δh)"),
    Param("eps_A", 0.1, 0.0, 10.0, "learning rate ε_A of the model's A and b (LMS on ξ)"),
    Param("eps_S", 0.1, 0.0, 10.0, "learning rate ε_S of the model's sensor term S (0 with S₀ = 0: no S)"),
    Param("lam", 1e-3, 0.0, 1.0, "regularisation λ of the inverse (LLᵀ + λI)⁻¹"),
    Param("C_init", 1.0, -10.0, 10.0, "initial feedback strength: C₀ = C_init·I (diagonal of C at start)"),
    Param(
        "C_init_noise",
        0.0,
        0.0,
        1.0,
        "amplitude of a uniform perturbation of every entry of C₀, drawn from `seed`",
    ),
    Param("xi_clip", 0.5, 0.0, 1e3, "the controller sees ξ clipped to ±xi_clip (bounds a surprising step)"),
    Param("z_clip", 3.0, 0.0, 1e3, "g and g′ are evaluated at clip(z, ±z_clip), bounding L⁻¹ through G′"),
    Param("dC_clip", 0.01, 0.0, 1e3, "each element of ΔC (after ε_C) is clipped to ±dC_clip"),
    Param("dh_clip", 0.1, 0.0, 1e3, "each element of Δh (after ε_C) is clipped to ±dh_clip"),
    Param("dA_clip", 0.1, 0.0, 1e3, "each element of ΔA, ΔS and Δb (after the rates) is clipped to ±dA_clip"),
    Param("learning", 1, 0, 1, "1: learn C, h, A, S, b every step; 0: fixed controller", integer=True),
    Param("seed", 0, 0, 2**31 - 1, "seed of the C₀ perturbation (SplitMix64)", integer=True),
)

# The learned matrices and the stored step, with their shapes as functions of (n, m).
_STATE_SHAPES = {
    "C": lambda n, m: (m, n),
    "h": lambda n, m: (m,),
    "A": lambda n, m: (n, m),
    "S": lambda n, m: (n, n),
    "b": lambda n, m: (n,),
    "x_prev": lambda n, m: (n,),
    "y_prev": lambda n, m: (m,),
}
_LEARNED = ("C", "h", "A", "S", "b")


def _clip(a, bound):
    return np.clip(a, -bound, bound)


class Sox:
    """The sensor-space homeokinetic controller with the extended world model (LpzRobots contract):
    `step(x) -> y` learns, `step_no_learning` does not. Attributes `C, h` (controller) and `A, S, b`
    (model). Parameters are those of `PARAMS`; `params` holds their values."""

    def __init__(self, n_sensors, n_motors, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(f"Sox: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}")
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = resolve_params(PARAMS, params, "Sox")
        p = self.params
        n, m = self.n, self.m
        noise = np.array(uniform_pm1(p["seed"], m * n)).reshape(m, n)
        self.C = p["C_init"] * np.eye(m, n) + p["C_init_noise"] * noise
        self.h = np.zeros(m)
        self.A = np.eye(n, m)
        self.S = np.zeros((n, n))
        self.b = np.zeros(n)
        self.x_prev = np.zeros(n)
        self.y_prev = np.zeros(m)
        self.k = 0

    def set_param(self, name, value):
        """Change one parameter during a run."""
        if name in ("seed", "C_init", "C_init_noise"):
            raise HomeoError(f"Sox parameter {name}: only used at construction")
        self.params = resolve_params(PARAMS, {**self.params, name: value}, "Sox")

    def step(self, x, y=None, r=0.0):
        """One control step with learning (the module docstring's steps); returns y_t. `y` and `r`
        (the shared step contract) are not used: homeokinesis needs no reward."""
        x = check_array("x", x, (self.n,))
        if self.params["learning"] and self.k >= 1:
            self._learn(x)
        return self._act(x)

    def step_no_learning(self, x, y=None, r=0.0):
        """One control step without learning: y_t = tanh(C x_t + h)."""
        return self._act(check_array("x", x, (self.n,)))

    def _act(self, x):
        y = np.tanh(self.C @ x + self.h)
        self.x_prev, self.y_prev = x.copy(), y.copy()
        self.k += 1
        return y

    def _learn(self, x):
        """Learn from the triple (x_{t−1}, y_{t−1}, x_t); safeguards as documented in PARAMS."""
        p = self.params
        x_prev, y_prev = self.x_prev, self.y_prev
        xi = prediction_error(self.A, self.S, self.b, x, x_prev, y_prev)
        dC, dh = exact_update(
            self.C, self.h, self.A, self.S, x_prev, _clip(xi, p["xi_clip"]), p["lam"], p["z_clip"]
        )
        self.C = self.C + _clip(p["eps_C"] * dC, p["dC_clip"])
        self.h = self.h + _clip(p["eps_C"] * dh, p["dh_clip"])
        self.A = self.A + _clip(p["eps_A"] * np.outer(xi, y_prev), p["dA_clip"])
        self.S = self.S + _clip(p["eps_S"] * np.outer(xi, x_prev), p["dA_clip"])
        self.b = self.b + _clip(p["eps_A"] * xi, p["dA_clip"])

    def inspect(self):
        """The learned matrices by name (copies)."""
        return {name: getattr(self, name).copy() for name in _LEARNED}

    def get_state(self):
        """Everything that determines future outputs, as a dict of copies."""
        state = {name: getattr(self, name).copy() for name in _STATE_SHAPES}
        return {**state, "k": self.k, "params": dict(self.params)}

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        for name, shape in _STATE_SHAPES.items():
            value = check_array(f"state[{name!r}]", state[name], shape(self.n, self.m))
            setattr(self, name, value.copy())
        self.k = int(state["k"])
        self.params = resolve_params(PARAMS, state["params"], "Sox")
