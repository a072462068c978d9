"""The ActorCritic unit: the controller of `homeo.actor_critic` as an FMI co-simulation unit.

Its tunable parameters are `homeo.actor_critic.PARAMS` (the same list that validates the numpy
controller's keywords), except `grid`, which fixes the array sizes and is chosen at build. The step
is hand-written in `fmus/actor_critic/model.c`, operation for operation as in the numpy class, with
the probe noise from the same SplitMix64 stream (so the noise is bit-identical; the rest agrees to
rounding, see tests/test_fmu_actor_critic.py).

Ports: inputs x[1..n] (sensors), r (reward), y_teacher[1..m] (pre-training: the driving controller's
last command y_{t−1}); outputs y[1..m]. Switching: set the tunable parameter `phase` from 0 to 1
(the actor is propagated at the start of the next step).
"""

from homeo.actor_critic import PARAMS
from homeo.fmu.variables import Unit, Variable, parameter_variable

EQUATIONS = {
    "dt": "all continuous rates × Δt",
    "tau": "Eq. 4: δ = r + [(1 − Δt/τ)V_t − V_{t−1}]/Δt",
    "kappa": "ė = −e/κ + b, w_V += η_V Δt δ e",
    "eta_V": "Eq. 5: w_V += η_V Δt δ b(x_{t−1})",
    "eta_A": "Eq. 3: W_A += η_A Δt δ n_{t−1} b(x_{t−1})ᵀ",
    "sigma0": "Eq. 1: u = u_max s(A(x) + σ n)",
    "tau_n": "n_t = a n_{t−1} + √(1 − a²) ξ_t, a = e^{−Δt/τ_n}",
    "schedule": "σ = σ₀ min[1, max[0, (V₁ − V)/(V₁ − V₀)]]",
    "V0": "σ schedule",
    "V1": "σ schedule",
    "output": "s = tanh or (2/π) arctan(πv/2)",
    "u_max": "Eq. 1: u = u_max s(·)",
    "x_low": "NGnet grid (Eq. 2)",
    "x_high": "NGnet grid (Eq. 2)",
    "width": "Eq. 2: a_k = exp(−Σ(x − c_k)²/(2ρ²)), ρ = width · spacing",
    "actor_init": "W_A ~ actor_init · N(0, 1) from SplitMix64(seed)",
    "phase": "0 pre-training, 1 RL; 0 → 1 propagates the actor",
    "eps_H": "W_A += ε_H (z − A(x_{t−1})) b(x_{t−1})ᵀ",
    "fit_target": "z = s⁻¹(y_teacher/u_max) or y_teacher",
    "fit_tau": "Ē += (Δt/fit_tau)(E − Ē)",
    "advantage_tau": "a_k += (Δt/τ_a) b_k(x_{t−1}) (δ_t − a_k), δ of Eq. 4",
    "switch_threshold": "switch rule: Ē < threshold",
    "switch_hold": "switch rule: for switch_hold s",
    "auto_switch": "switch rule sets phase = 1 itself",
    "propagate_mode": "flip where V(c_k) < 0 (0), < mean V over centres (1) or visited states (2), a_k < 0 (3)",
    "propagate_opposite": "flipped column k: −W_A[:, k] (0) or s⁻¹(clip((2c_k − u_k)/u_max)), u_k = u_max s(W_A[:, k]) (1)",
    "switch_gain": "at the switch: W_A ← κ_A W_A after the propagation",
    "switch_ramp": "u = u_max s(A + g σ n), g = min(1, (t − t_s)/ramp) after the switch",
    "seed": "SplitMix64 seed of W_A and the probe noise",
}
# dt is fixed: it is the unit's communication step, which a master cannot change mid-run.
FIXED = ("dt", "x_low", "x_high", "width", "actor_init", "seed")
# Physical units of the parameters given in seconds (or per second).
UNITS = {
    "dt": "s",
    "tau": "s",
    "kappa": "s",
    "tau_n": "s",
    "fit_tau": "s",
    "advantage_tau": "s",
    "switch_hold": "s",
    "switch_ramp": "s",
    "eta_V": "1/s",
    "eta_A": "1/s",
}


def declare(name, n, m, grid):
    """The ActorCritic unit with n sensors, m motors and grid**n basis functions (sizes fixed at build)."""
    K = grid**n
    variables = (
        Variable(
            "x", "input", "continuous", "sensor values x_t", shape=(n,), start=0.0, equation="Eq. 2: b(x_t)"
        ),
        Variable(
            "r", "input", "continuous", "reward r_t earned over (t − 1, t]", start=0.0, equation="Eq. 4"
        ),
        Variable(
            "y_teacher",
            "input",
            "continuous",
            "pre-training: the driving controller's command y_{t−1} (ignored in RL)",
            shape=(m,),
            start=0.0,
            equation="W_A += ε_H (z − A(x_{t−1})) b(x_{t−1})ᵀ",
        ),
        Variable(
            "y",
            "output",
            "discrete",
            "motor commands u_t (RL: with probe noise; pre-training: u_max s(A(x_t)))",
            shape=(m,),
            equation="Eq. 1",
        ),
        *[
            parameter_variable(p, EQUATIONS[p.name], FIXED, UNITS.get(p.name, ""))
            for p in PARAMS
            if p.name != "grid"
        ],
        Variable(
            "w_V",
            "local",
            "discrete",
            "critic weights (one per basis centre)",
            shape=(K,),
            equation="Eq. 2, Eq. 5",
        ),
        Variable("W_A", "local", "discrete", "actor weights (m × K)", shape=(m, K), equation="Eq. 2, Eq. 3"),
        Variable("e", "local", "discrete", "eligibility trace (κ > 0)", shape=(K,), equation="ė = −e/κ + b"),
        Variable(
            "visits",
            "local",
            "discrete",
            "pre-training visits per basis function ν_k = Σ_t b_k(x_t)",
            shape=(K,),
            equation="propagate_mode 2",
        ),
        Variable(
            "advantage",
            "local",
            "discrete",
            "pre-training advantage per basis function a_k, the b_k(x_{t−1})-weighted mean TD error",
            shape=(K,),
            equation="a_k += (Δt/τ_a) b_k(x_{t−1}) (δ_t − a_k); propagate_mode 3",
        ),
        Variable(
            "n",
            "local",
            "discrete",
            "probe noise n_t (unit-variance OU process)",
            shape=(m,),
            equation="OU step",
        ),
        Variable("V", "local", "discrete", "critic value V(x_t)", equation="Eq. 2"),
        Variable("delta", "local", "discrete", "TD error δ_t", equation="Eq. 4"),
        Variable("sigma", "local", "discrete", "probe-noise amplitude σ_t", equation="σ schedule"),
        Variable(
            "fit_error", "local", "discrete", "low-passed fit error ½‖z − A‖²/m", equation="switch rule"
        ),
        Variable(
            "flipped",
            "local",
            "discrete",
            "basis centres negated (or reflected) by the propagation",
            equation="propagation",
        ),
    )
    return Unit(
        name=name,
        model="actor_critic",
        description=f"Continuous-time actor-critic (Doya 2000), {n} sensors × {m} motors, "
        f"{grid}^{n} NGnet basis functions, with homeokinetic pre-training "
        "(homeo.actor_critic)",
        variables=variables,
        sizes={"n": n, "m": m, "grid": grid, "k": K},
        # every rate is multiplied by dt: h = n·dt takes n model steps, the inputs held
        step_parameter="dt",
    )
