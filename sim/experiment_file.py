"""Experiment files: every experiment (`sim/experiments/<name>.toml`) and the `config.toml` of every
result folder are environment files extended with what an experiment needs.

    seed = 0                        # the environment schema's keys (sim.config.SCHEMA), checked
    control_interval = 0.02         # by the same `check_value`, with the same one-line errors
    [physics]  …                    # physics.*: only what differs from the defaults
    [robot]  …                      # robot.*
    [units.<unit>]
    fmu = "path/to/Your.fmu"        # another FMU with the port convention in place of homeo's
    [units.<unit>.parameters]  …    # the unit's parameters (the low-dimensional units)
    [experiment]  …                 # the family's own keys (gains, durations, backend, seeds, …)
    [full]  …                       # the same tables, applied only outside fast mode

Every source of settings (the experiment's own file, a user's `--config FILE`, `--seed`,
`--seeds`, `--set KEY=VALUE`) becomes a flat dict of canonical dotted keys — 'seed',
'robot.servo', 'units.correlation.fmu', 'units.actor_critic.parameters.propagate_mode',
'experiment.gain' — each value checked where it was read: a bad one is one line naming the file (or
`--set`) and the key. Relative FMU paths are taken from the file's folder (from the working
directory for `--set`), as for environment files. A family (`Keys`) says which `[experiment]` keys,
units and parameters it reads and which flat shorthands (`gain=2.5`, `backend=numpy`) stand for
which canonical keys; `CORRELATION_KEYS` and `LOW_DIM_KEYS` give every `[experiment]` key's range and meaning
(the one place they are written), and `Keys.only` narrows a family to the keys one experiment reads:
another key is refused, not recorded and ignored.
"""

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from homeo.errors import HomeoError
from sim.config import (
    MEMORY_LIMIT,
    ROW_COLUMNS,
    SCHEMA,
    Key,
    check_value,
    flatten,
    fmu_file,
    parse_override,
    read_toml,
    type_name,
)
from sim.config import shown as brief
from sim.world import REWARDS

SHARED = {
    k: spec
    for k, spec in SCHEMA.items()
    if k in ("seed", "control_interval") or k.startswith(("physics.", "robot."))
}
TABLES = ("physics", "robot", "units", "experiment", "full")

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


# `[units.<unit>] backend`: how an experiment runs the unit (the shorthand `backend` sets every unit's).
BACKEND = Key(
    str,
    "fmu",
    choices=("fmu", "numpy"),
    description="the unit's FMU (fmus/dist, or its `fmu`) or its numpy rule",
)


def parameter_check(specs, owner):
    """A `Keys` parameter check for a unit whose parameters are `specs` (a rule's `Param` list, the
    one place their names, defaults and ranges are written): the name known, the value a number
    (an integer where the parameter is) in range; `owner` names the rule in the message."""
    from homeo.params import resolve_params

    by_name = {p.name: p for p in specs}

    def check(where, key, name, value):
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

    `experiment` maps each `[experiment]` key to its type (float, int, str or tuple: a TOML array
    or a comma-separated string); `units` names the units whose `fmu` may be set; `parameters` maps
    a unit whose parameters may be set to a function (where, key, name, value) → checked value;
    `aliases` maps a flat shorthand of `--set` to its canonical key or keys. Every unit of `units`
    has `[units.<unit>] fmu` and `backend`."""

    experiment: dict
    units: tuple
    parameters: dict = field(default_factory=dict)
    aliases: dict = field(default_factory=dict)
    specs: dict = field(
        default_factory=dict
    )  # [experiment] key → its Key (range, meaning): CORRELATION_KEYS, LOW_DIM_KEYS
    name: str = ""  # the one experiment these keys are narrowed to (`only`)
    unused: frozenset = frozenset()  # the family's canonical keys that experiment does not read
    idle: tuple = ()  # the family's units that experiment does not run: none of their keys is read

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
        return ", ".join(k for k in SHARED if k.startswith(head + "."))
    if head == "experiment":
        return ", ".join(f"experiment.{k}" for k in keys.experiment)
    if head == "units":
        units = [f"units.{u}.{k}" for u in keys.units if u not in keys.idle for k in ("fmu", "backend")]
        units += [f"units.{u}.parameters.<name>" for u in keys.parameters if u not in keys.idle]
        return ", ".join(units)
    return "seed, control_interval, [physics], [robot], [units.<unit>], [experiment], [full]"


def _typed(where, key, kind, value):
    """An `[experiment]` value as `kind`; a wrong type is one line naming `where: key`."""
    if kind is tuple:
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
            value = [int(v) if v.lstrip("-").isascii() and v.lstrip("-").isdigit() else v for v in value]
        if isinstance(value, (list, tuple)) and all(isinstance(v, (int, str)) for v in value):
            return tuple(value)
        raise HomeoError(f"{where}: {key}: expected a list (e.g. [3, 4] or 3,4), got {brief(value)}")
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if type(value) is not kind:
        raise HomeoError(f"{where}: {key}: expected {type_name(kind)}, got {brief(value)}")
    return value


def _in_range(where, key, spec, value):
    """`value` held to `spec` (`check_value`: range, choices, no NUL); a list's items to its range."""
    if spec is None:
        return value
    if spec.type is not tuple:
        return check_value(where, key, spec, value)
    if len(value) > 1000:
        raise HomeoError(f"{where}: {key}: expected at most 1000 items, got {len(value)}")
    if math.isfinite(spec.low) or math.isfinite(spec.high):
        item = Key(int, None, spec.low, spec.high)
        return tuple(check_value(where, f"{key}[{i}]", item, v) for i, v in enumerate(value))
    return tuple(
        check_value(where, f"{key}[{i}]", Key(str, None), v) if isinstance(v, str) else v
        for i, v in enumerate(value)
    )


def _fmu(where, key, value, base_dir):
    """`units.<unit>.fmu`: '' (homeo's own unit) or the absolute path of an existing file."""
    if not isinstance(value, str):
        raise HomeoError(f"{where}: {key}: expected the path of an FMU (a string), got {brief(value)}")
    if not value:
        return ""
    return fmu_file(where, key, value, base_dir)


def check_setting(where, key, value, keys, base_dir, shown=None):
    """The canonical `key`'s `value`, checked (SCHEMA's `check_value` for the shared keys, the
    family's types for the others); anything wrong is one line naming `where` and the key as the
    reader wrote it (`shown`, e.g. 'full.experiment.seeds')."""
    shown = shown or key
    if key in SHARED:
        return check_value(where, shown, SHARED[key], value)
    if key in keys.unused or keys.is_idle(key):
        raise HomeoError(
            f"{where}: {shown}: `homeo reproduce {keys.name}` does not use this key "
            "(docs/environment.md lists the keys each experiment reads)"
        )
    parts = key.split(".")
    if parts[0] == "experiment" and len(parts) == 2 and parts[1] in keys.experiment:
        value = _typed(where, shown, keys.experiment[parts[1]], value)
        return _in_range(where, shown, keys.specs.get(parts[1]), value)
    if parts[0] == "units" and len(parts) == 3 and parts[1] in keys.units and parts[2] == "fmu":
        return _fmu(where, shown, value, base_dir)
    if parts[0] == "units" and len(parts) == 3 and parts[1] in keys.units and parts[2] == "backend":
        return check_value(where, shown, BACKEND, value)
    if parts[0] == "units" and len(parts) == 4 and parts[1] in keys.parameters and parts[2] == "parameters":
        return keys.parameters[parts[1]](where, shown, parts[3], value)
    moved = MOVED.get(key) or MOVED.get(f"experiment.{key}")
    if moved:
        raise HomeoError(f"{where}: {shown}: this key is now {moved}")
    raise HomeoError(f"{where}: unknown key {brief(shown)}; expected one of {_expected(keys, key)}")


def check_memory(where, values, specs, control_interval):
    """Refuse an `[experiment]` duration (a key of unit "s" or "steps" in `specs`) longer than the
    control steps whose rows fit in `MEMORY_LIMIT` (ROW_COLUMNS × 8 bytes a step) at
    `control_interval`; `values` are the resolved keys (one line naming `where` and the key)."""
    limit = MEMORY_LIMIT // (ROW_COLUMNS * 8)
    for key, value in values.items():
        spec = specs.get(key)
        if spec is None or spec.unit not in ("s", "steps") or not isinstance(value, (int, float)):
            continue
        steps = value if spec.unit == "steps" else value / control_interval
        if steps > limit:
            asked = (
                f"{value!r} control steps"
                if spec.unit == "steps"
                else f"{value!r} s is {steps:.3g} control steps of {control_interval!r} s"
            )
            raise HomeoError(
                f"{where}: experiment.{key}: {asked}; expected at most {limit} "
                f"({MEMORY_LIMIT // 2**30} GiB of rows of {ROW_COLUMNS} values × 8 bytes)"
            )


def read_file(path, keys, fast):
    """The canonical settings of the experiment file at `path` (its top level; `[full]` too unless
    `fast`), each checked; relative FMU paths are taken from the file's folder."""
    path = Path(path)
    where, base_dir = str(path), path.resolve().parent
    raw = read_toml(path, "experiment file")
    full = raw.pop("full", {})
    if not isinstance(full, dict):
        raise HomeoError(f"{where}: full: expected a table of settings for full mode, got {full!r}")
    if "full" in full:
        raise HomeoError(f"{where}: unknown key 'full.full'; expected the tables of the top level")
    out = {key: check_setting(where, key, v, keys, base_dir) for key, v in flatten(raw).items()}
    if not fast:
        for key, v in flatten(full).items():
            out[key] = check_setting(where, key, v, keys, base_dir, shown=f"full.{key}")
    return out


def read_sets(items, keys):
    """The canonical settings of `--set KEY=VALUE` strings: the value read as TOML (else as a
    string), the key canonical or a shorthand (`Keys.canonical`); FMU paths from the working
    directory."""
    out = {}
    for item in items or ():
        key, value = parse_override(item)
        for canonical in keys.canonical(key):
            out[canonical] = check_setting(f"--set {item!r}", canonical, value, keys, Path.cwd(), shown=key)
    return out


def section(settings, prefix):
    """The settings under `prefix` ('robot.', 'experiment.', 'units.actor_critic.parameters.') with
    the prefix taken off."""
    return {k.removeprefix(prefix): v for k, v in settings.items() if k.startswith(prefix)}


def defaults(table):
    """The defaults of SCHEMA's `table` ('robot' or 'physics') as a dict — `RobotParams()`'s and
    `PhysicsParams()`'s values, which SCHEMA takes them from."""
    return {k.partition(".")[2]: spec.default for k, spec in SHARED.items() if k.startswith(table + ".")}
