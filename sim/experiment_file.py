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
which canonical keys.
"""

from dataclasses import dataclass, field
from pathlib import Path

from homeo.errors import HomeoError
from sim.config import SCHEMA, check_value, flatten, parse_override, read_toml, type_name

SHARED = {
    k: spec
    for k, spec in SCHEMA.items()
    if k in ("seed", "control_interval") or k.startswith(("physics.", "robot."))
}
TABLES = ("physics", "robot", "units", "experiment", "full")


@dataclass(frozen=True)
class Keys:
    """What one family of experiments reads.

    `experiment` maps each `[experiment]` key to its type (float, int, str or tuple: a TOML array
    or a comma-separated string); `units` names the units whose `fmu` may be set; `parameters` maps
    a unit whose parameters may be set to a function (where, key, name, value) → checked value;
    `aliases` maps a flat shorthand of `--set` to its canonical key or keys."""

    experiment: dict
    units: tuple
    parameters: dict = field(default_factory=dict)
    aliases: dict = field(default_factory=dict)

    def canonical(self, key):
        """The canonical keys a `--set` key stands for: itself when canonical, else its alias
        (`gain` → `experiment.gain`, `actor_critic.eta_V` → `units.actor_critic.parameters.eta_V`)."""
        if key in self.aliases:
            target = self.aliases[key]
            return target if isinstance(target, tuple) else (target,)
        head, _, rest = key.partition(".")
        if rest and head in self.parameters:
            return (f"units.{head}.parameters.{rest}",)
        if key in SHARED or head in ("units", "experiment", "physics", "robot"):
            return (key,)
        if key in self.experiment:
            return (f"experiment.{key}",)
        return (key,)


def _expected(keys, key):
    """The keys a misspelt `key` might have meant, as one phrase."""
    head = key.partition(".")[0]
    if head in ("physics", "robot"):
        return ", ".join(k for k in SHARED if k.startswith(head + "."))
    if head == "experiment":
        return ", ".join(f"experiment.{k}" for k in keys.experiment)
    if head == "units":
        units = [f"units.{u}.fmu" for u in keys.units]
        units += [f"units.{u}.parameters.<name>" for u in keys.parameters]
        return ", ".join(units)
    return "seed, control_interval, [physics], [robot], [units.<unit>], [experiment], [full]"


def _typed(where, key, kind, value):
    """An `[experiment]` value as `kind`; a wrong type is one line naming `where: key`."""
    if kind is tuple:
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
            value = [int(v) if v.lstrip("-").isdigit() else v for v in value]
        if isinstance(value, (list, tuple)) and all(isinstance(v, (int, str)) for v in value):
            return tuple(value)
        raise HomeoError(f"{where}: {key}: expected a list (e.g. [3, 4] or 3,4), got {value!r}")
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if type(value) is not kind:
        raise HomeoError(f"{where}: {key}: expected {type_name(kind)}, got {value!r}")
    return value


def _fmu(where, key, value, base_dir):
    """`units.<unit>.fmu`: '' (homeo's own unit) or the absolute path of an existing file."""
    if not isinstance(value, str):
        raise HomeoError(f"{where}: {key}: expected the path of an FMU (a string), got {value!r}")
    if not value:
        return ""
    path = Path(value).expanduser()
    path = (path if path.is_absolute() else Path(base_dir) / path).resolve()
    if not path.is_file():
        raise HomeoError(f"{where}: {key}: file not found: {path}")
    return str(path)


def check_setting(where, key, value, keys, base_dir, shown=None):
    """The canonical `key`'s `value`, checked (SCHEMA's `check_value` for the shared keys, the
    family's types for the others); anything wrong is one line naming `where` and the key as the
    reader wrote it (`shown`, e.g. 'full.experiment.seeds')."""
    shown = shown or key
    if key in SHARED:
        return check_value(where, shown, SHARED[key], value)
    parts = key.split(".")
    if parts[0] == "experiment" and len(parts) == 2 and parts[1] in keys.experiment:
        return _typed(where, shown, keys.experiment[parts[1]], value)
    if parts[0] == "units" and len(parts) == 3 and parts[1] in keys.units and parts[2] == "fmu":
        return _fmu(where, shown, value, base_dir)
    if parts[0] == "units" and len(parts) == 4 and parts[1] in keys.parameters and parts[2] == "parameters":
        return keys.parameters[parts[1]](where, shown, parts[3], value)
    raise HomeoError(f"{where}: unknown key {shown!r}; expected one of {_expected(keys, key)}")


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
