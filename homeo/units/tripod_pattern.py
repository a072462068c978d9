"""The TripodPattern unit: an open-loop tripod gait for the 12-motor hexapod (hand-written step in
`fmus/tripod_pattern/model.c`, no learning, no CasADi).

Motor order [lift0, swing0, lift1, swing1, …, lift5, swing5]; +lift raises the foot, +swing moves
it forward. Tripod A = legs {0, 3, 4}, tripod B = {1, 2, 5}, in anti-phase (s_A = +1, s_B = −1).
After k steps (k ≥ 1), with φ = 2π·frequency·dt·k:

    lift_i  = amplitude_lift · s_i · cos φ
    swing_i = direction · amplitude_swing · s_i · sin φ

so lift leads swing by a quarter period: the foot is up (lift > 0) exactly while swing increases,
i.e. while it moves forward (for direction = +1). Before the first step all outputs are 0.
"""

from homeo.fmu.variables import Unit, Variable

N_LEGS = 6
TRIPOD_A = (0, 3, 4)
TRIPOD_B = (1, 2, 5)


def declare(name="TripodPattern"):
    """The tripod pattern generator following the controller port convention (12 in, 12 out)."""
    n = m = 2 * N_LEGS
    phase = "φ = 2π·frequency·dt·k after k model steps"
    variables = (
        Variable(
            "x",
            "input",
            "continuous",
            "sensor values (ignored: the pattern is open loop)",
            shape=(n,),
            start=0.0,
            equation="port convention",
        ),
        Variable(
            "y",
            "output",
            "discrete",
            "motor commands [lift0, swing0, …, lift5, swing5], 0 before the first step",
            shape=(m,),
            equation="lift_i = A_l s_i cos φ, swing_i = direction A_s s_i sin φ",
        ),
        Variable(
            "frequency",
            "parameter",
            "tunable",
            "gait frequency",
            start=1.0,
            low=0.0,
            high=100.0,
            unit="Hz",
            equation=phase,
        ),
        Variable(
            "amplitude_lift",
            "parameter",
            "tunable",
            "lift amplitude A_l (command units)",
            start=1.0,
            low=0.0,
            high=10.0,
            equation="lift_i = A_l s_i cos φ",
        ),
        Variable(
            "amplitude_swing",
            "parameter",
            "tunable",
            "swing amplitude A_s (command units)",
            start=1.0,
            low=0.0,
            high=10.0,
            equation="swing_i = direction A_s s_i sin φ",
        ),
        Variable(
            "direction",
            "parameter",
            "tunable",
            "+1 walks forward, −1 backward (sign of swing)",
            start=1,
            low=-1,
            high=1,
            type="Int32",
            equation="swing_i = direction A_s s_i sin φ",
        ),
        Variable(
            "dt",
            "parameter",
            "fixed",
            "model step: the phase advances by 2π·frequency·dt per model step; doStep(t, h) takes h/dt "
            "of them (h a whole multiple of dt)",
            start=0.01,
            low=1e-6,
            high=10.0,
            unit="s",
            equation=phase,
        ),
        Variable(
            "phase", "local", "discrete", "gait phase φ of the current outputs", unit="rad", equation=phase
        ),
    )
    return Unit(
        name=name,
        model="tripod_pattern",
        description="Open-loop tripod gait: tripods {0,3,4} and {1,2,5} in anti-phase, "
        "lift leading swing by a quarter period",
        variables=variables,
        sizes={"n": n, "m": m, "legs": N_LEGS},
        step_rule="substeps",  # the phase is a step count: h/dt model steps per doStep give any h
        step_parameter="dt",
    )
