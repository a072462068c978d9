"""The homeokinetic controller in readable numpy (seed Eqs. 6–12, with consistent time indices).

Shapes: x ∈ ℝⁿ sensors, y ∈ ℝᵐ motors, C ∈ ℝ^{m×n}, c ∈ ℝᵐ, D ∈ ℝ^{n×m}, d ∈ ℝⁿ, g = tanh.

One control step t, after x_t is observed, with x_{t−1}, y_{t−1} stored from the step before
(see docs/theory/homeokinesis.md for the derivation and the seed's errata):

    ξ = x_t − (D y_{t−1} + d)              prediction error, actual minus predicted     (Eq. 8)
    η = (DᵀD + λI)⁻¹ Dᵀ ξ                   the error mapped into motor space            (Eq. 9)
    z = C x_{t−1} + c,  g = tanh z,  ζ = η ⊘ g′                                        (Eq. 10)
    R = C D,  E = νᵀν,  ν = R⁻¹ ζ           the time-loop error                          (Eq. 10)
    ΔC = ε_C [χ (Dν)ᵀ − 2 (χ∘g∘ζ) x_{t−1}ᵀ],  Δc = −2 ε_C χ∘g∘ζ,  χ = R⁻ᵀν              (Eq. 11/12)
    D += ε_A ξ y_{t−1}ᵀ,  d += ε_A ξ         the model, by LMS (the seed gives no rule)
    y_t = tanh(C x_t + c)                                                               (Eq. 6)

The update of C and c is exactly −½ ∂E/∂C and −½ ∂E/∂c with η, D and x held fixed (the factor ½ is
absorbed into ε_C); `homeo.symbolic.homeokinetic` derives the same with CasADi.
"""

import numpy as np

from homeo.errors import HomeoError, check_array
from homeo.params import Param, resolve_params
from homeo.rng import uniform_pm1

# ---------------------------------------------------------------------------------------------
# The rule as functions of its quantities
# ---------------------------------------------------------------------------------------------


def _check_update_args(C, c, D, x, eta):
    C = np.asarray(C, dtype=float)
    if C.ndim != 2:
        raise HomeoError(f"C: expected a 2-D array of shape (m, n), got shape {C.shape}")
    m, n = C.shape
    return (
        check_array("C", C, (m, n)),
        check_array("c", c, (m,)),
        check_array("D", D, (n, m)),
        check_array("x", x, (n,)),
        check_array("eta", eta, (m,)),
    )


def time_loop_error(C, c, D, x, eta, lam=0.0):
    """The time-loop error E = νᵀν (Eq. 10); with λ > 0 the regularised E_λ = ‖Rᵀ(RRᵀ+λI)⁻¹ζ‖².

    z = Cx + c, ζ = η ⊘ (1 − tanh²z), R = CD. With λ = 0, ν = R⁻¹ζ (exact inverse).
    """
    C, c, D, x, eta = _check_update_args(C, c, D, x, eta)
    g = np.tanh(C @ x + c)
    zeta = eta / (1.0 - g * g)
    R = C @ D
    if lam == 0.0:
        nu = np.linalg.solve(R, zeta)
    else:
        nu = R.T @ np.linalg.solve(R @ R.T + lam * np.eye(len(c)), zeta)
    return float(nu @ nu)


def closed_form_update(C, c, D, x, eta):
    """The seed's Eq. 11/12 without learning rate and with exact inverses: returns (dC, dc).

    dC = χ(Dν)ᵀ − 2(χ∘g∘ζ)xᵀ,  dc = −2 χ∘g∘ζ,
    with z = Cx + c, g = tanh z, ζ = η ⊘ (1 − g²), R = CD, ν = R⁻¹ζ, χ = R⁻ᵀν.
    Equal to −½ ∂E/∂C and −½ ∂E/∂c of E = νᵀν, holding η, D and x fixed.
    """
    C, c, D, x, eta = _check_update_args(C, c, D, x, eta)
    g = np.tanh(C @ x + c)
    zeta = eta / (1.0 - g * g)
    R = C @ D
    nu = np.linalg.solve(R, zeta)
    chi = np.linalg.solve(R.T, nu)
    rho = chi * g * zeta
    dC = np.outer(chi, D @ nu) - 2.0 * np.outer(rho, x)
    dc = -2.0 * rho
    return dC, dc


def regularised_update(C, c, D, x, eta, lam, z_clip=np.inf):
    """Exact −½ ∂E_λ/∂C and −½ ∂E_λ/∂c of the regularised error: returns (dC, dc).

    E_λ = νᵀν with P = RRᵀ + λI, χ = P⁻¹ζ, ν = Rᵀχ (the regularised Eq. 10). With μ = P⁻¹Rν:
        dC = χ(DRᵀμ)ᵀ + (μ − χ)(Dν)ᵀ − 2(μ∘g∘ζ)xᵀ,   dc = −2 μ∘g∘ζ.
    With λ = 0 this reduces to `closed_form_update` (μ = χ). When `z_clip` is finite, g and g′ are
    taken at clip(z, ±z_clip) — a safeguard against ζ = η/g′ blowing up in saturation — and the
    g-term is dropped where the clip is active, which keeps the result the exact gradient of the
    error actually computed.
    """
    C, c, D, x, eta = _check_update_args(C, c, D, x, eta)
    m = len(c)
    z = C @ x + c
    active = np.abs(z) < z_clip
    g = np.tanh(np.clip(z, -z_clip, z_clip))
    zeta = eta / (1.0 - g * g)
    R = C @ D
    P = R @ R.T + lam * np.eye(m)
    chi = np.linalg.solve(P, zeta)
    nu = R.T @ chi
    mu = np.linalg.solve(P, R @ nu)
    rho = np.where(active, mu * g * zeta, 0.0)
    dC = np.outer(chi, D @ (R.T @ mu)) + np.outer(mu - chi, D @ nu) - 2.0 * np.outer(rho, x)
    dc = -2.0 * rho
    return dC, dc


def prediction_error(D, d, x, y_prev):
    """ξ = x_t − (D y_{t−1} + d): actual minus predicted (erratum 2 of the seed fixes the sign)."""
    return x - (D @ y_prev + d)


def motor_error(D, xi, lam):
    """η = (DᵀD + λI)⁻¹ Dᵀ ξ: the regularised pseudo-inverse of the model applied to ξ (Eq. 9)."""
    m = D.shape[1]
    return np.linalg.solve(D.T @ D + lam * np.eye(m), D.T @ xi)


# ---------------------------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------------------------

PARAMS = (
    Param(
        "eps_C",
        0.1,
        0.0,
        10.0,
        "learning rate ε_C of the controller C, c (Eq. 11/12); keep ε_C × control rate ≤ 5 s⁻¹",
    ),
    Param("eps_A", 0.1, 0.0, 10.0, "learning rate ε_A of the model D, d (LMS on ξ)"),
    Param("lam", 1e-3, 0.0, 1.0, "regularisation λ of the inverses (DᵀD + λI)⁻¹ and (RRᵀ + λI)⁻¹"),
    Param("C_init", 1.0, -10.0, 10.0, "initial feedback strength: C₀ = C_init·I (diagonal of C at start)"),
    Param(
        "C_init_noise",
        0.0,
        0.0,
        1.0,
        "amplitude of a uniform perturbation of every entry of C₀, drawn from `seed`",
    ),
    Param("eta_clip", 0.5, 0.0, 1e3, "η is clipped to ±eta_clip (bounds a single surprising step)"),
    Param("z_clip", 3.0, 0.0, 1e3, "g and g′ are evaluated at clip(z, ±z_clip), bounding ζ = η/g′"),
    Param("dC_clip", 0.01, 0.0, 1e3, "each element of ΔC (after ε_C) is clipped to ±dC_clip"),
    Param("dc_clip", 0.1, 0.0, 1e3, "each element of Δc (after ε_C) is clipped to ±dc_clip"),
    Param("dD_clip", 0.1, 0.0, 1e3, "each element of ΔD and Δd (after ε_A) is clipped to ±dD_clip"),
    Param("learning", 1, 0, 1, "1: learn C, c, D, d every step; 0: fixed controller", integer=True),
    Param("seed", 0, 0, 2**31 - 1, "seed of the C₀ perturbation (SplitMix64)", integer=True),
)


def _clip(a, bound):
    return np.clip(a, -bound, bound)


class Homeokinetic:
    """The homeokinetic controller (LpzRobots contract): `step(x) -> y` learns, `step_no_learning`
    does not. Attributes `C, c, D, d` are the learned controller and model.

    Parameters are those of `PARAMS` (name, default, range, meaning); `params` holds their values.
    `update(C, c, D, x, eta) -> (dC, dc)`, when given, replaces the learning rule's
    `regularised_update` (a learner's own Eq. 11/12 in the loop, lesson 03); the learning rates and
    the safeguards still apply.
    """

    def __init__(self, n_sensors, n_motors, update=None, **params):
        if int(n_sensors) < 1 or int(n_motors) < 1:
            raise HomeoError(f"Homeokinetic: expected n_sensors, n_motors ≥ 1, got {n_sensors}, {n_motors}")
        self.n, self.m = int(n_sensors), int(n_motors)
        self.params = resolve_params(PARAMS, params, "Homeokinetic")
        self.update = update
        p = self.params
        n, m = self.n, self.m
        noise = np.array(uniform_pm1(p["seed"], m * n)).reshape(m, n)
        self.C = p["C_init"] * np.eye(m, n) + p["C_init_noise"] * noise
        self.c = np.zeros(m)
        self.D = np.eye(n, m)
        self.d = np.zeros(n)
        self.x_prev = np.zeros(n)
        self.y_prev = np.zeros(m)
        self.k = 0

    def set_param(self, name, value):
        """Change one parameter during a run (they are the unit's tunable parameters)."""
        if name in ("seed", "C_init", "C_init_noise"):
            raise HomeoError(f"Homeokinetic parameter {name}: only used at construction")
        self.params = resolve_params(PARAMS, {**self.params, name: value}, "Homeokinetic")

    def step(self, x, y=None, r=0.0):
        """One control step with learning (the module docstring's steps); returns y_t. `y` and `r`
        (the step contract every rule shares) are not used: homeokinesis needs no reward."""
        x = check_array("x", x, (self.n,))
        if self.params["learning"] and self.k >= 1:
            self._learn(x)
        return self._act(x)

    def step_no_learning(self, x, y=None, r=0.0):
        """One control step without learning: y_t = tanh(C x_t + c) (Eq. 6)."""
        return self._act(check_array("x", x, (self.n,)))

    def _act(self, x):
        y = np.tanh(self.C @ x + self.c)
        self.x_prev, self.y_prev = x.copy(), y.copy()
        self.k += 1
        return y

    def _learn(self, x):
        """Learn from the triple (x_{t−1}, y_{t−1}, x_t); safeguards as documented in PARAMS."""
        p = self.params
        xi = prediction_error(self.D, self.d, x, self.y_prev)
        eta = _clip(motor_error(self.D, xi, p["lam"]), p["eta_clip"])
        if self.update is None:
            dC, dc = regularised_update(self.C, self.c, self.D, self.x_prev, eta, p["lam"], p["z_clip"])
        else:
            dC, dc = self.update(self.C, self.c, self.D, self.x_prev, eta)
        dD = np.outer(xi, self.y_prev)
        self.C = self.C + _clip(p["eps_C"] * dC, p["dC_clip"])
        self.c = self.c + _clip(p["eps_C"] * dc, p["dc_clip"])
        self.D = self.D + _clip(p["eps_A"] * dD, p["dD_clip"])
        self.d = self.d + _clip(p["eps_A"] * xi, p["dD_clip"])

    def inspect(self):
        """The learned matrices by name (they become the unit's local variables)."""
        return {"C": self.C.copy(), "c": self.c.copy(), "D": self.D.copy(), "d": self.d.copy()}

    def get_state(self):
        """Everything that determines future outputs, as a dict of copies (the FMU state)."""
        return {
            "C": self.C.copy(),
            "c": self.c.copy(),
            "D": self.D.copy(),
            "d": self.d.copy(),
            "x_prev": self.x_prev.copy(),
            "y_prev": self.y_prev.copy(),
            "k": self.k,
            "params": dict(self.params),
        }

    def set_state(self, state):
        """Restore a state from `get_state` exactly; shapes are checked."""
        n, m = self.n, self.m
        for name, shape in (
            ("C", (m, n)),
            ("c", (m,)),
            ("D", (n, m)),
            ("d", (n,)),
            ("x_prev", (n,)),
            ("y_prev", (m,)),
        ):
            setattr(self, name, check_array(f"state[{name!r}]", state[name], shape).copy())
        self.k = int(state["k"])
        self.params = resolve_params(PARAMS, state["params"], "Homeokinetic")
