"""The keys of experiment files: every experiment (`sim/experiments/<name>.toml`) and the
`config.toml` of every result folder are environment files extended with what an experiment needs,
read by the one reader `sim.config.read_file` (and `read_sets`, `read_settings`).

    seed = 0                        # the environment schema's shared keys (sim.config.SCHEMA)
    control_interval = 0.02
    [physics]  …                    # physics.*: only what differs from the defaults
    [robot]  …                      # robot.*
    [units.<unit>]                  # backend = "fmu" or "numpy"; fmu = another FMU with the port
    [units.<unit>.parameters]  …    # convention in place of homeo's; the unit's parameters
    [experiment]  …                 # the family's own keys (gains, durations, seeds, …)
    [full]  …                       # the same tables, applied only outside fast mode

A family (`Keys`) says which `[experiment]` keys, units and parameters it reads and which flat
shorthands (`gain=2.5`, `backend=numpy`) stand for which canonical keys; `CORRELATION_KEYS` and
`LOW_DIM_KEYS` give every `[experiment]` key's range and meaning (the one place they are written),
and `Keys.only` narrows a family to the keys one experiment reads: another key is refused.
"""

import math
from dataclasses import dataclass, field, replace

from homeo.errors import HomeoError
from sim.config import SCHEMA, Key
from sim.config import shown as brief
from sim.world import REWARDS

SHARED = {
    k: spec
    for k, spec in SCHEMA.items()
    if k in ("seed", "control_interval") or k.startswith(("physics.", "robot."))
}

SECONDS = 1e5  # the longest phase an experiment runs (simulated s); MEMORY_LIMIT bounds it too
SEEDS = 1000
MAX_LAG = 100  # the CorrelationLearner's max_lag


def _seconds(description, low_open=True):
    return Key(float, None, 0.0, SECONDS, open_low=low_open, description=description, unit="s")


def _steps(description):
    return Key(int, None, 1, 10**8, description=description, unit="steps")


def _noise(description):
    return Key(float, None, 0.0, 1.0, description=description)


# The `[experiment]` keys of the high-dimensional family (sim.experiments.correlation.Config, and the
# story's walk_seconds): type, range and meaning; the defaults are Config's.
CORRELATION_KEYS = {
    "seeds": Key(
        int, None, 1, SEEDS, description="how many seeds (seed, seed + 1, …) a multi-seed figure runs"
    ),
    "gain": Key(
        float,
        None,
        0.0,
        100.0,
        open_low=True,
        description="closed-loop gain g: the spectral radius of every H",
    ),
    "theta": Key(
        float,
        None,
        -math.pi,
        math.pi,
        description="designed P: rotation per step of each leg's (lift, swing) (rad)",
    ),
    "c": Key(float, None, -10.0, 10.0, description="designed P: strength of the tripod couplings"),
    "eval_noise": _noise("sensor noise in closed loop (kicks the loop off the rest state)"),
    "eval_seconds": _seconds("each closed-loop evaluation of a learned matrix"),
    "eval_skip": _seconds("start-up left out of the speed measurements", low_open=False),
    "explore_seconds": _seconds("exploration recorded for learning"),
    "hk_noise": _noise("12-DoF homeokinesis: sensor noise"),
    "vl_noise": _noise("virtual-leg homeokinesis: sensor noise"),
    "tau_W": Key(float, None, 1.0, 1e7, description="Eq. 13 time constant (control steps)"),
    "eps_W": Key(float, None, 0.0, 1.0, description="Eq. 15 rate"),
    "reward": Key(
        str, None, choices=REWARDS, description="the learner's r: along the trunk's heading or the world's +x"
    ),
    "lag": Key(
        int, None, -1, MAX_LAG, description="the variant's sensor lag (steps); −1: chosen per exploration"
    ),
    "lag_candidates": Key(tuple, None, 0, MAX_LAG, description="lags tried when lag = −1 (steps)"),
    "target_angle": Key(
        float, None, 0.0, math.pi, description="the chosen lag's H has its leading angle nearest this (rad)"
    ),
    "P_seconds": _seconds("the designed P's own walk, learned from without reward"),
    "closed_loop_seconds": _seconds("each condition's closed loop"),
    "window": _seconds("speed windows of the confidence intervals"),
    "blend_learn_steps": _steps("learn from P alone (control steps)"),
    "blend_end_steps": _steps("γ reaches 1 here (control steps)"),
    "blend_after_steps": _steps("closed loop after the ramp (control steps)"),
    "gamma0": Key(float, None, 0.0, 1.0, description="γ at the start of the ramp"),
    "candidates": Key(str, None, description='exploration candidates, comma-separated keys ("" = all)'),
    "long_lags": Key(
        tuple, None, 0, MAX_LAG, description="lags added to lag_candidates for slower explorations (steps)"
    ),
    "walk_seconds": _seconds("the story's closed-loop walk"),
    "rounds": Key(int, None, 1, 100, description="guided study: rounds of exploration, Eq. 14 and blending"),
}

# The `[experiment]` keys of the low-dimensional family: the task's (sim.experiments.low_dim.LowDimConfig)
# and the figures' own (Fig2Config, Fig3Config, PretrainingConfig).
LOW_DIM_KEYS = {
    "duration": _seconds("each run of the task"),
    "pretrain": _seconds("homeokinetic pre-training before the switch to RL", low_open=False),
    "switch": Key(
        str,
        None,
        choices=("fixed", "rule"),
        description="fixed: at pretrain; rule: the ActorCritic switch rule",
    ),
    "window": _seconds("progress windows: net speed over each"),
    "virtual_noise": _noise("sensor noise on the virtual leg's two sensors"),
    "reward": Key(
        str,
        None,
        choices=("speed", "lift"),
        description="the critic's reward: |forward speed| or the lift sensor",
    ),
    "reset_up": Key(
        float,
        None,
        -1.0,
        1.0,
        description="put the robot back when its up axis' z falls below this; −1: never",
    ),
    "root_seed": Key(int, None, 0, 2**32 - 1, description="runs are seeded SeedSequence([root_seed, seed])"),
    "grid": Key(int, None, 2, 500, description="fig2: the maps' raster"),
    "trail": _seconds("fig2: the virtual sensors' trail plotted"),
    "seeds": Key(int, None, 1, SEEDS, description="seeds per condition"),
    "final": _seconds("fig3: the final stretch compared"),
    "smooth": _seconds("fig3: smoothing of the learning curves"),
    "threshold_frac": Key(
        float, None, 0.0, 1.0, description="fig3: the fraction of the final speed a run must reach"
    ),
    "threshold_speed": Key(
        float,
        None,
        0.0,
        10.0,
        description="fig3: a threshold fixed before the run (m/s; 0: none)",
        unit="m/s",
    ),
    "candidates": Key(tuple, None, description="pretraining: the switch candidates compared"),
    "span": _seconds("pretraining: the stretch after the switch compared"),
}


# `[units.<unit>]` of an experiment: how it runs the unit (the shorthand `backend` sets every unit's)
# and another FMU with the port convention in place of homeo's ('': homeo's own).
EXPERIMENT_UNIT_KEYS = {
    "backend": Key(
        str,
        "fmu",
        choices=("fmu", "numpy"),
        description="the unit's FMU (fmus/dist, or its `fmu`) or its numpy rule",
    ),
    "fmu": Key(str, "", description="another FMU in place of homeo's ('': homeo's own)", fmu=True),
}


def parameter_check(specs, owner):
    """A `Keys` parameter check for a unit whose parameters are `specs` (a rule's `Param` list, the
    one place their names, defaults and ranges are written): the name known, the value a number
    (an integer where the parameter is) in range; `owner` names the rule in the message."""
    from homeo.params import resolve_params

    by_name = {p.name: p for p in specs}

    def check(where, key, value):
        name = key.rpartition(".")[2]
        if name not in by_name:
            raise HomeoError(f"{where}: unknown key {key!r}; expected a parameter of {', '.join(by_name)}")
        p = by_name[name]
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or (p.integer and value != int(value))
        ):
            kind = "an integer" if p.integer else "a number"
            raise HomeoError(f"{where}: {key}: expected {kind}, got {value!r}")
        value = int(value) if p.integer else float(value)
        resolve_params(specs, {name: value}, f"{where}: {owner}")  # the range check, one line
        return value

    return check


@dataclass(frozen=True)
class Keys:
    """What one family of experiments reads.

    `experiment` maps each `[experiment]` key to its `Key` (type, range, meaning: CORRELATION_KEYS'
    or LOW_DIM_KEYS'; a list is a TOML array or a comma-separated string); `units` names the units whose `fmu` may be set; `parameters` maps
    a unit whose parameters may be set to a function (where, key, value) → checked value;
    `aliases` maps a flat shorthand of `--set` to its canonical key or keys. Every unit of `units`
    has `[units.<unit>] fmu` and `backend`."""

    experiment: dict
    units: tuple
    parameters: dict = field(default_factory=dict)
    aliases: dict = field(default_factory=dict)
    name: str = ""  # the one experiment these keys are narrowed to (`only`)
    unused: frozenset = frozenset()  # the family's canonical keys that experiment does not read
    idle: tuple = ()  # the family's units that experiment does not run: none of their keys is read
    what = "experiment file"  # what `sim.config.read_file` calls it in a message
    full = True  # it may have a [full] table

    def only(self, name, reads=None, units=None):
        """These keys narrowed to experiment `name`, which reads the `[experiment]` keys `reads` and
        runs the units `units` (None: all of the family's): any other is refused in one line."""
        unused = {f"experiment.{k}" for k in self.experiment if reads is not None and k not in reads}
        idle = tuple(u for u in self.units if units is not None and u not in units)
        return replace(self, name=name, unused=frozenset(unused), idle=idle)

    def canonical(self, key):
        """The canonical keys a `--set` key stands for: itself when canonical, else its alias
        (`gain` → `experiment.gain`, `actor_critic.eta_V` → `units.actor_critic.parameters.eta_V`)."""
        if key in self.aliases:
            target = self.aliases[key]
            targets = target if isinstance(target, tuple) else (target,)
            return tuple(t for t in targets if not self.is_idle(t)) or targets
        head, _, rest = key.partition(".")
        if rest and head in self.parameters:
            return (f"units.{head}.parameters.{rest}",)
        if key in SHARED or head in ("units", "experiment", "physics", "robot"):
            return (key,)
        if key in self.experiment:
            return (f"experiment.{key}",)
        return (key,)

    def is_idle(self, key):
        """Whether canonical `key` belongs to a unit this experiment does not run."""
        parts = key.split(".")
        return parts[0] == "units" and len(parts) > 2 and parts[1] in self.idle

    def spec(self, where, key, shown):
        """The `Key` (or checking function) of canonical `key` (`sim.config.check_setting`): the
        schema's for the shared keys, the family's for the others; a key this experiment does not
        read, an unknown or a moved one is one line naming `where` and `shown`."""
        if key in SHARED:
            return SHARED[key]
        if key in self.unused or self.is_idle(key):
            raise HomeoError(
                f"{where}: {shown}: `homeo reproduce {self.name}` does not use this key "
                "(docs/environment.md lists the keys each experiment reads)"
            )
        parts = key.split(".")
        if parts[0] == "experiment" and len(parts) == 2 and parts[1] in self.experiment:
            return self.experiment[parts[1]]
        if (
            parts[0] == "units"
            and len(parts) == 3
            and parts[1] in self.units
            and parts[2] in EXPERIMENT_UNIT_KEYS
        ):
            return EXPERIMENT_UNIT_KEYS[parts[2]]
        if (
            parts[0] == "units"
            and len(parts) == 4
            and parts[1] in self.parameters
            and parts[2] == "parameters"
        ):
            return self.parameters[parts[1]]
        moved = MOVED.get(key) or MOVED.get(f"experiment.{key}")
        if moved:
            raise HomeoError(f"{where}: {shown}: this key is now {moved}")
        raise HomeoError(f"{where}: unknown key {brief(shown)}; expected one of {_expected(self, key)}")


# Keys that earlier experiment files (and result folders' config.toml) spelt another way.
MOVED = {
    "experiment.hk_eps_C": "units.homeokinetic.parameters.eps_C",
    "experiment.vl_eps_C": "units.virtual_leg.parameters.eps_C",
    "experiment.backend": "units.<unit>.backend (the shorthand backend=… sets every unit's)",
    "experiment.driver": "units.homeokinetic.backend",
    "experiment.learner": "units.actor_critic.backend",
}


def _expected(keys, key):
    """The keys a misspelt `key` might have meant, as one phrase."""
    head = key.partition(".")[0]
    if head in ("physics", "robot"):
        return ", ".join(sorted(k for k in SHARED if k.startswith(head + ".")))  # as sim.config's
    if head == "experiment":
        return ", ".join(f"experiment.{k}" for k in keys.experiment)
    if head == "units":
        units = [f"units.{u}.{k}" for u in keys.units if u not in keys.idle for k in ("fmu", "backend")]
        units += [f"units.{u}.parameters.<name>" for u in keys.parameters if u not in keys.idle]
        return ", ".join(units)
    return "seed, control_interval, [physics], [robot], [units.<unit>], [experiment], [full]"


def section(settings, prefix):
    """The settings under `prefix` ('robot.', 'experiment.', 'units.actor_critic.parameters.') with
    the prefix taken off."""
    return {k.removeprefix(prefix): v for k, v in settings.items() if k.startswith(prefix)}


def defaults(table):
    """The defaults of SCHEMA's `table` ('robot' or 'physics') as a dict — `RobotParams()`'s and
    `PhysicsParams()`'s values, which SCHEMA takes them from."""
    return {k.partition(".")[2]: spec.default for k, spec in SHARED.items() if k.startswith(table + ".")}
