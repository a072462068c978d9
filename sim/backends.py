"""A rule as a unit of the master: its FMU (the default) or its numpy rule (the reference).

`make_unit(rule, n, m, params)` returns a unit with the master's interface (`set_inputs`,
`do_step`, `outputs`, `set_parameter`, `read_local`, `close`): with backend 'fmu' the rule's
co-simulation unit from fmus/dist (FMI 2.0; `fmu=` names any other FMU that follows the port
convention, e.g. one built by another tool), with backend 'numpy' the numpy rule of `homeo` in a
`sim.units.NumpyUnit`. Both take the same parameters by the same names; matrices (e.g. the
LinearController's P and H) are set after instantiation, as tunable parameters.
"""

from pathlib import Path

import numpy as np

from homeo.actor_critic import ActorCritic
from homeo.correlation import CorrelationLearner
from homeo.dep import DEP
from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.homeokinetic import Homeokinetic
from homeo.homeokinetic_legs import HomeokineticLegs
from homeo.linear_controller import LinearController
from homeo.sox import Sox
from sim.isolation import TIMEOUT, IsolatedUnit, isolated
from sim.units import ActorCriticFmu, FmuUnit, NumpyUnit

BACKENDS = ("fmu", "numpy")

# rule → (numpy class, {(n, m): the unit's model identifier in fmus/dist})
RULES = {
    "linear_controller": (LinearController, {(12, 12): "LinearController"}),
    "homeokinetic": (Homeokinetic, {(12, 12): "Homeokinetic", (2, 2): "Homeokinetic2"}),
    "actor_critic": (ActorCritic, {(2, 2): "ActorCritic2"}),
    "correlation": (CorrelationLearner, {(12, 12): "CorrelationLearner"}),
    "dep": (DEP, {}),  # numpy only (no unit yet)
    "sox": (Sox, {}),  # numpy only (no unit yet)
    "homeokinetic_legs": (HomeokineticLegs, {(12, 12): "HomeokineticLegs"}),  # six 2 × 2 legs in one unit
}


def fmu_path(rule, n, m):
    """The FMI 2.0 unit of `rule` with n sensors and m motors in fmus/dist (built or not)."""
    names = RULES[rule][1]
    if not names:
        raise HomeoError(f"{rule}: no unit is built for it; use backend = 'numpy'")
    if (n, m) not in names:
        sizes = ", ".join(f"{a} × {b}" for a, b in names)
        raise HomeoError(f"{rule}: no unit is built for {n} × {m}; expected {sizes} (or backend = 'numpy')")
    return DIST / "fmi2" / f"{names[(n, m)]}.fmu"


def make_unit(
    rule,
    n,
    m,
    params=None,
    backend="fmu",
    *,
    name=None,
    role="controller",
    fmu=None,
    reward=None,
    seed=None,
    h=None,
    where=None,
    isolation="none",
    timeout=TIMEOUT,
):
    """`rule` ('linear_controller', 'homeokinetic', 'actor_critic', 'correlation') with n sensors,
    m motors and `params` (scalars and matrices by the rule's names) as a unit of the master.

    `backend` 'fmu' loads `fmu` (default: the rule's unit in fmus/dist), 'numpy' wraps the numpy
    rule. `reward(x, r)` turns the master's r into the rule's reward (numpy: in the adapter; FMU:
    the actor-critic's unit `sim.units.ActorCriticFmu` does it before its input r).

    `rule` None: the unit is the FMU `fmu` itself, whatever it computes (an environment's
    [units.<name>]); `seed` and `h` are given to a unit with `seed` and `dt` parameters that
    `params` do not set (`sim.units.FmuUnit`), `where` names the settings file in messages;
    `isolation` ('auto', 'process', 'none') and `timeout` say whether it runs in a child process
    (`sim.isolation`)."""
    if rule is None:
        if isolated(fmu, isolation):
            return IsolatedUnit(name, fmu, params, role=role, seed=seed, where=where, h=h, timeout=timeout)
        return FmuUnit(name, fmu, params, role=role, seed=seed, where=where, h=h)
    if rule not in RULES:
        raise HomeoError(f"unit rule {rule!r}: expected one of {', '.join(RULES)}")
    if backend not in BACKENDS:
        raise HomeoError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    params = dict(params or {})
    name = name or rule
    if backend == "numpy":
        return NumpyUnit(RULES[rule][0](n, m, **params), name, role=role, reward=reward)
    if fmu is not None and not Path(fmu).is_file():
        raise HomeoError(f"{fmu}: no such FMU file (the {rule} unit to use instead of homeo's)")
    path = Path(fmu) if fmu is not None else fmu_path(rule, n, m)
    if not path.is_file():
        raise HomeoError(f"{path}: not built; run `homeo fmu build` (or use backend = 'numpy')")
    scalars = {k: v for k, v in params.items() if np.ndim(v) == 0}
    if rule == "actor_critic":
        unit = ActorCriticFmu(name, path, scalars, role, reward or (lambda x, r: r))
    else:
        unit = FmuUnit(name, path, scalars, role=role, seed=seed, where=where, h=h)
    try:
        for key, value in params.items():
            if np.ndim(value) > 0:
                unit.set_parameter(key, value)
    except Exception:
        unit.close()
        raise
    return unit
