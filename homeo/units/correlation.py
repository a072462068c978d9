"""The CorrelationLearner unit: the reward-weighted correlation of `homeo.correlation` (Eqs. 13–15).

An observer: inputs x (sensors), y (motor commands) and r (reward); one output, the reward weight
ρ_t it used (a unit needs at least one output for a valid FMI 2.0 description); the learned
matrices W and W̄ (n × m, rows sensors) are locals; the sliding moments, the lag buffer and the
counters are the model state (so the FMU state round trip is exact). Parameters are
`homeo.correlation.PARAMS`. The step is hand-written in `fmus/correlation/model.c` with the numpy
rule's operations in the same order, so both give the same numbers.
"""

from homeo.correlation import MAX_LAG, MAX_WINDOW, PARAMS
from homeo.fmu.variables import Unit, Variable, parameter_variable

EQUATIONS = {
    "tau_W": "Eq. 13: ⟨a⟩ ← ⟨a⟩ + α(a − ⟨a⟩), α = max(1/k, 1/τ_W)",
    "eps_W": "Eq. 15: W̄ ← W̄ + ε_W(W − W̄)",
    "lag": "pairs x_{t−lag} with y_t",
    "reward_weighted": "1: Eq. 14, 0: Eq. 13",
    "rectify": "Eq. 14: ρ = r⁺ = max(r, 0); 0: ρ = r",
    "centre_reward": "ρ ← ρ − ⟨ρ⟩ (1: sliding τ_W, 2: every sample so far)",
    "reward_window": "ρ from the mean r over the w steps a pair starts",
    "learning": "learning gate",
}
FIXED = ("lag", "reward_window")


def declare(name="CorrelationLearner", n=12, m=12):
    """The correlation learner for n sensors and m motors (sizes fixed at build)."""
    variables = (
        Variable(
            "x",
            "input",
            "continuous",
            "sensor values x_t (robot order)",
            shape=(n,),
            start=0.0,
            equation="Eq. 13",
        ),
        Variable(
            "y",
            "input",
            "continuous",
            "motor commands y_t (robot order)",
            shape=(m,),
            start=0.0,
            equation="Eq. 13",
        ),
        Variable("r", "input", "continuous", "reward r_t earned by y_t", start=0.0, equation="Eq. 14"),
        Variable(
            "rho",
            "output",
            "discrete",
            "the reward weight ρ_t of the last pair learned from",
            equation="Eq. 14",
        ),
        *[parameter_variable(p, EQUATIONS[p.name], FIXED) for p in PARAMS],
        Variable(
            "W",
            "local",
            "discrete",
            "sliding (reward-weighted) correlation W (n × m, rows sensors)",
            shape=(n, m),
            equation="Eq. 13 / Eq. 14",
        ),
        Variable(
            "W_bar",
            "local",
            "discrete",
            "smoothed control weights W̄ (n × m, rows sensors)",
            shape=(n, m),
            equation="Eq. 15",
        ),
        Variable(
            "W_best",
            "local",
            "discrete",
            "W̄ at the step with the highest sliding (τ_W) mean reward (the best-rewarded stretch)",
            shape=(n, m),
            equation="Eq. 15",
        ),
    )
    return Unit(
        name=name,
        model="correlation",
        description=f"Reward-weighted sensor–motor correlation, {n} sensors × {m} motors: learns W "
        "(Eqs. 13–14) and the control weights W̄ (Eq. 15) (homeo.correlation)",
        variables=variables,
        sizes={"n": n, "m": m, "max_lag": MAX_LAG, "max_window": MAX_WINDOW},
    )
