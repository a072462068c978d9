"""The LinearController unit: y = tanh(((1 − γ)P + γH)x) of `homeo.linear_controller`.

P and H are tunable matrix parameters (row-major, m × n: rows motors), γ a tunable blend, so a
master may raise γ or replace H while the unit runs (seed Fig. 9). The step is hand-written in
`fmus/linear_controller/model.c` (no learning, no CasADi).
"""

from homeo.fmu.variables import Unit, Variable
from homeo.linear_controller import PARAMS


def declare(name="LinearController", n=12, m=12):
    """The linear controller with n sensors and m motors (sizes fixed at build)."""
    (gamma,) = PARAMS
    law = "y = tanh(((1 − γ)P + γH)x)"
    variables = (
        Variable(
            "x", "input", "continuous", "sensor values x_t (robot order)", shape=(n,), start=0.0, equation=law
        ),
        Variable(
            "y", "output", "discrete", "motor commands, 0 before the first step", shape=(m,), equation=law
        ),
        Variable(
            "P",
            "parameter",
            "tunable",
            "designed matrix P (m × n, rows motors)",
            shape=(m, n),
            start=0.0,
            equation=law,
        ),
        Variable(
            "H",
            "parameter",
            "tunable",
            "learned matrix H = g·W̄ᵀ/ρ(W̄) (m × n, rows motors)",
            shape=(m, n),
            start=0.0,
            equation=law,
        ),
        Variable(
            gamma.name,
            "parameter",
            "tunable",
            gamma.description,
            start=gamma.default,
            low=gamma.low,
            high=gamma.high,
            equation=law,
        ),
    )
    return Unit(
        name=name,
        model="linear_controller",
        description="Closed-loop linear controller y = tanh(((1 − γ)P + γH)x) blending a designed "
        "matrix P into a learned one H (homeo.linear_controller)",
        variables=variables,
        sizes={"n": n, "m": m},
        step_rule="any",  # memoryless: y depends on the last x only, whatever h is
    )
