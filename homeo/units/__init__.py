"""The units this project builds: one declaration module per unit (see fmus/README.md).

`UNITS` lists every unit `homeo fmu build` writes; a new unit adds its declaration here.
"""

from homeo.units import (
    actor_critic,
    correlation,
    homeokinetic,
    homeokinetic_legs,
    linear_controller,
    tripod_pattern,
)


def all_units():
    """Every unit to build, as `homeo.fmu.variables.Unit` declarations."""
    return [
        homeokinetic.declare("Homeokinetic", 12, 12),
        homeokinetic.declare("Homeokinetic2", 2, 2),
        homeokinetic_legs.declare("HomeokineticLegs", 12, 12),
        tripod_pattern.declare(),
        actor_critic.declare("ActorCritic2", 2, 2, 7),
        correlation.declare("CorrelationLearner", 12, 12),
        linear_controller.declare("LinearController", 12, 12),
    ]
