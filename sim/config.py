"""Settings files — `environment.toml` and the experiment files — read, checked and resolved.

One reader, `read_file`, turns a settings file into flat canonical dotted keys (`physics.dt`,
`units.controller.parameters.eps_C`, `experiment.gain`); `read_sets` does the same for `--set
key=value` and `read_settings` merges files, options and `--set`. Every value has one check,
`check_setting`: its spec from the schema (`ENVIRONMENT`: `SCHEMA`, `UNIT_KEYS`, `WORLD_KEYS`; an
experiment family's `sim.experiment_file.Keys`) and `check_value` for its type, range, choices and
FMU path. Anything wrong is a `HomeoError` whose one-line message names the file (or `--set`) and
the key. `resolve` makes an environment's keys the run's config (defaults, the keys checked together).

Units live under `[units.<name>]`: `fmu` (path, relative to the file's folder), `role`
(`controller`: its outputs y drive the motors — exactly one; `observer`: it only reads x, y, r),
`wiring` (`direct`: x[i] ← sensor i, y[j] → motor j, the port convention; `virtual_leg`: a 2 × 2
unit drives all legs, see `sim.wiring`) and `[units.<name>.parameters]` (values of the unit's
tunable parameters, checked against its modelDescription when the master loads it).
"""

import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path

from homeo.errors import HomeoError
from sim.hexapod import N_JOINTS, PhysicsParams, RobotParams, check_interval
from sim.world import REWARDS

# The one home of the robot's and the physics' defaults: the dataclasses `sim.hexapod`
# builds the robot from. `SCHEMA` reads them; environment.toml restates them for the reader
# (tests/test_config.py checks that it says the same).
_PHYSICS = PhysicsParams()
_ROBOT = RobotParams()

# The limits every settings file is held to before anything runs (docs/environment.md, "Limits").
MAX_FILE_BYTES = 16 * 2**20  # an environment or experiment file is text of at most 16 MiB
MAX_DEPTH = 32  # tables and arrays nested at most this deep
MEMORY_LIMIT = 4 * 2**30  # the rows a run keeps (steps × ROW_COLUMNS × 8 bytes) plus its GIF frames
ROW_COLUMNS = 3 * N_JOINTS + 9  # t, x, q, y, r, the trunk pose (6), up: sim.master.COLUMNS
CSV_BYTES_PER_VALUE = 25  # a value of timeseries.csv: 17 significant digits, exponent, sign, comma
MIN_DT = 1e-4  # physics.dt: below, Bullet's steps per simulated second make a run that only looks hung


@dataclass(frozen=True)
class Key:
    """One key of environment.toml: its type, default, allowed range or choices, and meaning."""

    type: type
    default: object
    low: float = -math.inf
    high: float = math.inf
    choices: tuple = ()
    description: str = ""
    open_low: bool = False
    why: str = ""  # said after an error below the range: what the lower limit protects
    unit: str = ""  # "s" (simulated seconds) or "steps" (control steps): held to MEMORY_LIMIT
    fmu: bool = False  # the path of an FMU file, relative to the settings file's folder


SCHEMA = {
    "name": Key(str, "hexapod", description="experiment name: runs go to <output.dir>/<name>/"),
    "duration": Key(float, 60.0, 0.0, 1e6, open_low=True, description="simulated time (s)", unit="s"),
    "seed": Key(int, 0, 0, 2**32 - 1, description="root seed; one SeedSequence spawned per component"),
    "control_interval": Key(
        float,
        0.02,
        0.0,
        1.0,
        open_low=True,
        description="h (s) between control steps; a whole multiple of physics.dt",
    ),
    "physics.dt": Key(
        float,
        _PHYSICS.dt,
        MIN_DT,
        0.05,
        description="physics step (s)",
        why="a smaller step makes a run that only looks hung",
    ),
    "physics.solver_iterations": Key(
        int, _PHYSICS.solver_iterations, 1, 1000, description="Bullet solver iterations per step"
    ),
    "physics.gravity": Key(float, _PHYSICS.gravity, -50.0, 0.0, description="gravity along z (m/s²)"),
    "physics.friction": Key(
        float, _PHYSICS.friction, 0.0, 10.0, description="lateral friction of the robot's links"
    ),
    "physics.settle_time": Key(
        float,
        _PHYSICS.settle_time,
        0.0,
        10.0,
        description="time (s) the robot settles with zero commands before t0",
    ),
    "robot.lift_limit": Key(
        float,
        _ROBOT.lift_limit,
        0.0,
        math.pi / 2,
        open_low=True,
        description="lift range ±limit (rad); y = ±1 sets θ* = ±limit",
    ),
    "robot.swing_limit": Key(
        float, _ROBOT.swing_limit, 0.0, math.pi / 2, open_low=True, description="swing range ±limit (rad)"
    ),
    "robot.servo_rate": Key(
        float,
        _ROBOT.servo_rate,
        0.0,
        200.0,
        open_low=True,
        description="servo rate (1/s): joint velocity = rate·(θ* − θ), kp = rate·dt",
    ),
    "robot.max_torque": Key(
        float, _ROBOT.max_torque, 0.0, 100.0, open_low=True, description="servo torque cap (N·m)"
    ),
    "robot.servo": Key(
        str,
        _ROBOT.servo,
        choices=("position", "lpz", "pd"),
        description="servo law: position (Bullet's stiff position motor), lpz (LpzRobots' velocity "
        "servo, torque cap max_torque·tanh(|θ*−θ|/limit + servo_damp)) or pd (torque "
        "servo_kp·(θ*−θ) − servo_kd·θ̇, capped at max_torque)",
    ),
    "robot.servo_damp": Key(
        float,
        _ROBOT.servo_damp,
        0.0,
        1.0,
        description="lpz servo: torque cap at the set-point, as a fraction (tanh) of max_torque",
    ),
    "robot.servo_kp": Key(float, _ROBOT.servo_kp, 0.0, 1000.0, description="pd servo: stiffness (N·m/rad)"),
    "robot.servo_kd": Key(float, _ROBOT.servo_kd, 0.0, 100.0, description="pd servo: damping (N·m·s/rad)"),
    "robot.knee": Key(
        str, _ROBOT.knee, choices=("rigid", "spring"), description="knee: rigid or passive spring"
    ),
    "robot.knee_stiffness": Key(
        float, _ROBOT.knee_stiffness, 0.0, 100.0, description="passive knee spring (N·m/rad)"
    ),
    "robot.knee_damping": Key(
        float, _ROBOT.knee_damping, 0.0, 10.0, description="passive knee damping (N·m·s/rad)"
    ),
    "robot.back_box": Key(
        bool, _ROBOT.back_box, description="collision-only box on the back (keeps it off its back)"
    ),
    "robot.sensor_noise": Key(
        float,
        _ROBOT.sensor_noise,
        0.0,
        1.0,
        description="std of Gaussian noise added to each normalised sensor",
    ),
    "task.reward": Key(
        str,
        "forward_x",
        choices=REWARDS,
        description="the master's r: forward_x (trunk displacement along the world's +x / h) or heading "
        "(along the trunk's heading at the start of the step, what every experiment pays)",
    ),
    "output.dir": Key(str, "runs", description="folder for run folders (relative to the working directory)"),
    "output.plots": Key(bool, True, description="write figures into the run folder"),
    "output.gif": Key(bool, True, description="write hexapod.gif from the headless renderer"),
    "output.gif_frames": Key(int, 120, 1, 2000, description="at most this many GIF frames"),
    "output.gif_width": Key(int, 320, 32, 1920, description="GIF width in pixels (height 3/4 of it)"),
}

UNIT_KEYS = {
    "fmu": Key(
        str, None, description="path of the FMU (relative to the environment file's folder)", fmu=True
    ),
    "role": Key(
        str,
        "controller",
        choices=("controller", "observer"),
        description="controller: y drives the motors; observer: reads x, y, r only",
    ),
    "wiring": Key(
        str,
        "direct",
        choices=("direct", "virtual_leg"),
        description="direct: x[i] ← sensor i, y[j] → motor j; virtual_leg: 2 × 2 unit",
    ),
    "isolation": Key(
        str,
        "auto",
        choices=("auto", "process", "none"),
        description="process: the FMU runs in a child process (its crash or hang ends the run in one line); "
        "none: in this process; auto: process for an FMU that homeo did not build (not one of fmus/dist)",
    ),
    "timeout": Key(
        float,
        10.0,
        0.0,
        3600.0,
        open_low=True,
        description="seconds one call of an isolated FMU may take before it is taken as hung",
    ),
}


# ---------------------------------------------------------------------------------------------
# Checking values
# ---------------------------------------------------------------------------------------------


def type_name(t):
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}[t]


def shown(value, limit=60):
    """`repr(value)` for a one-line message, cut to about `limit` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def check_value(where, key, spec, value, base_dir="."):
    """`value` held to `spec` and converted: its type (an integer where a number is expected becomes
    a float; a list is a TOML array or a comma-separated string, its items held to the range), a
    finite number in range, one of the choices, text without NUL, an FMU path resolved from
    `base_dir` to an existing file ('' where that is the default: homeo's own unit). Anything wrong
    is one line naming `where: key` — the one check of every settings value."""
    t = spec.type
    if t is tuple:
        return _items(where, key, spec, value)
    ok = (
        isinstance(value, bool)
        if t is bool
        else isinstance(value, str)
        if t is str
        else isinstance(value, int) and not isinstance(value, bool)
        if t is int
        else isinstance(value, (int, float)) and not isinstance(value, bool)
    )
    if not ok:
        raise HomeoError(f"{where}: {key}: expected {type_name(t)}, got {shown(value)}")
    if t is str and "\0" in value:
        raise HomeoError(f"{where}: {key}: expected text without NUL characters, got {shown(value)}")
    if t is float:
        value = float(value)
        if not math.isfinite(value):
            raise HomeoError(f"{where}: {key}: expected a finite number, got {value!r}")
    if t in (int, float):
        low_ok = value > spec.low if spec.open_low else value >= spec.low
        if not (low_ok and value <= spec.high):
            lb = "(" if spec.open_low else "["
            why = f" ({spec.why})" if spec.why and not low_ok else ""
            raise HomeoError(
                f"{where}: {key}: expected a value in {lb}{spec.low:g}, {spec.high:g}]{why}, got {shown(value)}"
            )
    if spec.choices and value not in spec.choices:
        raise HomeoError(
            f"{where}: {key}: expected one of {', '.join(map(repr, spec.choices))}, got {shown(value)}"
        )
    if spec.fmu and not (value == "" == spec.default):
        return fmu_file(where, key, value, base_dir)
    return value


def _items(where, key, spec, value):
    """A list setting (`check_value` of a `tuple` key): a TOML array or '3,4', at most 1000 integers
    or strings, each held to the key's range (`key[i]` in a message)."""
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
        value = [int(v) if v.lstrip("-").isascii() and v.lstrip("-").isdigit() else v for v in value]
    if not (isinstance(value, (list, tuple)) and all(isinstance(v, (int, str)) for v in value)):
        raise HomeoError(f"{where}: {key}: expected a list (e.g. [3, 4] or 3,4), got {shown(value)}")
    if len(value) > 1000:
        raise HomeoError(f"{where}: {key}: expected at most 1000 items, got {len(value)}")
    bounded = math.isfinite(spec.low) or math.isfinite(spec.high)
    return tuple(
        check_value(
            where, f"{key}[{i}]", Key(int, None, spec.low, spec.high) if bounded else Key(type(v), None), v
        )
        for i, v in enumerate(value)
    )


def check_depth(where, table, limit=MAX_DEPTH):
    """Refuse tables and arrays nested deeper than `limit` levels (one line naming `where`); read
    without recursion, so that no nesting is too deep for the check itself."""
    todo = [(table, 1)]
    while todo:
        node, depth = todo.pop()
        if depth > limit:
            raise HomeoError(
                f"{where}: tables or arrays nested deeper than {limit} levels; expected at most {limit}"
            )
        children = node.values() if isinstance(node, dict) else node
        todo.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))


def check_name(where, key, name):
    """A run name: one path component of at most 255 bytes (not empty, '.' or '..', no '/' or NUL),
    so that the run folder stays inside the output folder."""
    if not name or name in (".", "..") or "/" in name or "\0" in name:
        raise HomeoError(
            f"{where}: {key}: expected one folder name (not empty, '.' or '..', without '/' or NUL), got {shown(name)}"
        )
    size = len(name.encode("utf-8", "surrogatepass"))
    if size > 255:
        raise HomeoError(f"{where}: {key}: expected at most 255 bytes (a folder name), got {size}")
    return name


def fmu_file(where, key, value, base_dir):
    """The absolute path of the existing FMU file `value` (relative paths from `base_dir`); anything
    else — missing, a folder, a FIFO, an unusable path — is one line naming `where: key`."""
    try:
        path = Path(value).expanduser()
        path = (path if path.is_absolute() else Path(base_dir) / path).resolve()
        found = path.is_file()
    except (OSError, RuntimeError, ValueError) as e:  # a name too long, a symlink loop, a NUL
        raise HomeoError(
            f"{where}: {key}: unusable path {shown(value)} ({getattr(e, 'strerror', None) or e})"
        ) from None
    if not found:
        hint = " (build the units with `homeo fmu build`)" if "fmus/dist" in str(path) else ""
        what = "a folder, expected an FMU file" if path.is_dir() else "file not found"
        raise HomeoError(f"{where}: {key}: {what}: {path}{hint}")
    return str(path)


def flatten(table, prefix=""):
    """{'physics': {'dt': 0.01}} → {'physics.dt': 0.01}: the dotted keys of a settings table."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


WORLD_KEYS = {
    "fmu": Key(
        str,
        None,
        description="a plant FMU as the world: its outputs are the sensors, its inputs the motors",
        fmu=True,
    ),
    "sensor_noise": Key(float, 0.05, 0.0, 1e3, description="std of Gaussian noise added to each sensor"),
    "coupling": Key(
        str,
        "gauss-seidel",
        choices=("gauss-seidel", "jacobi", "jacobi-from-zero"),
        description="gauss-seidel: the world steps with the commands of this step (as the native hexapod); "
        "jacobi: with those of the last communication point (as libcosim's SSP runner); jacobi-from-zero: "
        "jacobi with every connection starting at 0 (as FMPy's simulate_ssp)",
    ),
    "isolation": UNIT_KEYS["isolation"],  # the same rule for a plant FMU as for a unit
    "timeout": UNIT_KEYS["timeout"],
}


def _unit_parameter(where, key, value):
    """`units.<name>.parameters.<p>`: a number or true/false (its FMU's modelDescription checks it
    further when the master loads the unit)."""
    if not isinstance(value, (int, float)):
        raise HomeoError(f"{where}: {key}: expected a number or true/false, got {shown(value)}")
    return value


def _plant_parameter(where, key, value):
    """`world.parameters.<p>`: a number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise HomeoError(f"{where}: {key}: expected a number, got {shown(value)}")
    return value


class EnvironmentKeys:
    """The keys of an environment file (what `check_setting` asks): SCHEMA's, `units.<name>.*`
    (UNIT_KEYS and `parameters.<p>`) for any unit name, and `world.*` (WORLD_KEYS, `parameters.<p>`)."""

    what = "environment file"
    full = False  # no [full] table: that is an experiment file's

    def canonical(self, key):
        """The keys a `--set` key stands for: itself (an environment file has no shorthands)."""
        return (key,)

    def spec(self, where, key, shown_key):
        """The `Key` (or checking function) of canonical `key`; an unknown one is one line."""
        if key in SCHEMA:
            return SCHEMA[key]
        head, _, rest = key.partition(".")
        if head == "units":
            rest = rest.partition(".")[2]  # after the unit's name
        if head in ("units", "world"):
            if not rest:
                table = "[units.<name>]" if head == "units" else "[world]"
                raise HomeoError(f"{where}: {shown_key}: expected a {table} table with fmu = …")
            table = UNIT_KEYS if head == "units" else WORLD_KEYS
            if rest in table:
                return table[rest]
            if rest.startswith("parameters."):
                return _unit_parameter if head == "units" else _plant_parameter
            if rest == "parameters":
                raise HomeoError(f"{where}: {shown_key}: expected a table of parameter values")
            near = sorted([*table, "parameters"])
        else:
            section = key.rsplit(".", 1)[0] + "." if "." in key else ""
            near = sorted(k for k in SCHEMA if k.startswith(section)) or sorted(SCHEMA)
        raise HomeoError(f"{where}: unknown key {shown(shown_key)}; expected one of {', '.join(near)}")


ENVIRONMENT = EnvironmentKeys()


def nested(flat):
    """Dotted keys as nested tables ({'robot.servo': 'pd'} → {'robot': {'servo': 'pd'}})."""
    out = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def _tables(values, head):
    """The tables `units.<name>` (head 'units': {name: table}) or `world` (head 'world':
    {'world': table}) of the flat `values`, in file order, each parameter under `parameters`."""
    out = {}
    for key, value in values.items():
        if key.startswith(head + "."):
            name, rest = (
                ("world", key[len(head) + 1 :]) if head == "world" else key[len(head) + 1 :].split(".", 1)
            )
            table = out.setdefault(name, {})
            if rest.startswith("parameters."):
                table.setdefault("parameters", {})[rest.partition(".")[2]] = value
            else:
                table[rest] = value
    return out


def resolve(values, where):
    """The environment of the checked flat `values` (`check_setting`): defaults filled, the keys that
    depend on each other checked (the run name, the control interval, the duration, the memory,
    one controller, every unit's and the world's fmu given, no [task] beside a [world]), as nested
    dicts."""
    flat = {k: values.get(k, spec.default) for k, spec in SCHEMA.items()}
    check_name(where, "name", flat["name"])
    check_interval(where, flat["control_interval"], flat["physics.dt"])
    if flat["duration"] < flat["control_interval"]:
        raise HomeoError(
            f"{where}: duration: expected at least one control interval "
            f"({flat['control_interval']!r} s), got {flat['duration']!r}"
        )
    check_memory(where, flat, SCHEMA, flat["control_interval"])
    check_frames(where, flat)
    config = nested(flat)
    units = _tables(values, "units")
    if not units:
        raise HomeoError(f"{where}: units: expected at least one [units.<name>] table with an fmu")
    for name, unit in units.items():
        if "fmu" not in unit:
            raise HomeoError(f"{where}: units.{name}.fmu: missing; expected the path of an FMU")
        units[name] = {**unit, **{k: unit.get(k, s.default) for k, s in UNIT_KEYS.items()}}
        units[name]["parameters"] = unit.get("parameters", {})
    controllers = [n for n, u in units.items() if u["role"] == "controller"]
    if len(controllers) > 1:
        raise HomeoError(
            f"{where}: units: expected one unit with role 'controller', got {len(controllers)} "
            f"({', '.join(controllers)})"
        )
    config["units"] = units
    world = _tables(values, "world").get("world")
    if world is not None:
        given = sorted(k for k in values if k.startswith("task."))
        if given:
            raise HomeoError(
                f"{where}: {given[0]}: a [world] plant pays its own output r; the [task] table is the hexapod's"
            )
        if "fmu" not in world:
            raise HomeoError(f"{where}: world.fmu: missing; expected the path of a plant FMU")
        del config["task"]
        config["world"] = {**world, **{k: world.get(k, s.default) for k, s in WORLD_KEYS.items()}}
        config["world"]["parameters"] = world.get("parameters", {})
    return config


def validate(raw, where, base_dir):
    """Check a parsed environment table (relative FMU paths from `base_dir`); return the resolved
    config (nested dicts, defaults filled)."""
    check_depth(where, raw)
    return resolve(check_table(where, raw, ENVIRONMENT, base_dir), where)


def check_memory(where, values, specs, control_interval, prefix=""):
    """Refuse a duration — a key of `values` whose `specs` entry has unit "s" (simulated seconds at
    `control_interval`) or "steps" (control steps) — whose rows (ROW_COLUMNS × 8 bytes a step) need
    more than `MEMORY_LIMIT` bytes: one line naming `where` and the key (`prefix` + key)."""
    for key, value in values.items():
        spec = specs.get(key)
        if spec is None or spec.unit not in ("s", "steps") or not isinstance(value, (int, float)):
            continue
        steps = value if spec.unit == "steps" else value / control_interval
        rows = steps * ROW_COLUMNS * 8
        if rows > MEMORY_LIMIT:
            asked = (
                f"{value!r} control steps"
                if spec.unit == "steps"
                else f"{value!r} s is {steps:.3g} control steps of {control_interval!r} s"
            )
            raise HomeoError(
                f"{where}: {prefix}{key}: {asked}: {rows / 2**30:.3g} GiB of rows ({ROW_COLUMNS} values "
                f"× 8 bytes a step); expected at most {MEMORY_LIMIT / 2**30:g} GiB"
            )


def check_frames(where, values):
    """Refuse GIF settings whose frames, with the rows of the run, would need more than
    `MEMORY_LIMIT` bytes (the flat, checked environment `values`): one line naming the keys."""
    steps = int(round(values["duration"] / values["control_interval"]))
    width = values["output.gif_width"]
    frames = min(steps, values["output.gif_frames"]) if values["output.gif"] else 0
    rows, pixels = steps * ROW_COLUMNS * 8, frames * width * (width * 3 // 4) * 3
    if rows + pixels > MEMORY_LIMIT:
        raise HomeoError(
            f"{where}: output.gif_frames / output.gif_width: {values['output.gif_frames']} frames of "
            f"{width} × {width * 3 // 4} pixels need {pixels / 2**30:.3g} GiB besides {rows / 2**30:.3g} GiB "
            f"of rows; expected at most {MEMORY_LIMIT / 2**30:g} GiB in all"
        )


def csv_bytes(config):
    """About how many bytes the timeseries.csv of the resolved `config` takes."""
    steps = int(round(config["duration"] / config["control_interval"]))
    return steps * ROW_COLUMNS * CSV_BYTES_PER_VALUE


def check_output_dir(path, where, need=0):
    """The folder run folders are made in, checked before anything runs: a path that names a file
    (or has a file on the way), a folder that cannot be written or with less than `need` bytes free
    is one line naming `where` and the path."""
    text = str(path)
    if not text or "\0" in text:
        raise HomeoError(f"{where}: expected a folder path (not empty, without NUL), got {shown(text)}")
    too_long = [c for c in Path(text).parts if len(c.encode("utf-8", "surrogatepass")) > 255]
    if too_long or len(text.encode("utf-8", "surrogatepass")) > 4095:
        raise HomeoError(
            f"{where}: {shown(text)}: expected folder names of at most 255 bytes, a path of at most 4095"
        )
    probe = Path(text).absolute()
    try:
        while not os.path.lexists(probe):
            probe = probe.parent
        is_dir = probe.is_dir()
    except OSError as e:
        raise HomeoError(f"{where}: {text}: cannot be used as a folder ({e.strerror})") from None
    if not is_dir:
        what = "is a file" if probe == Path(text).absolute() else f"has a file on the way: {probe}"
        raise HomeoError(f"{where}: {text} {what}; expected a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "is read-only" if probe == Path(text).absolute() else f"cannot be made: {probe} is read-only"
        raise HomeoError(f"{where}: {text} {what}; expected a folder that can be written")
    fs = os.statvfs(probe)
    free = fs.f_bavail * fs.f_frsize
    if free < need:
        raise HomeoError(
            f"{where}: {text}: {free / 2**20:.1f} MiB free on its disk; the run needs about {need / 2**20:.1f} MiB"
        )
    return Path(text)


# ---------------------------------------------------------------------------------------------
# Loading, overriding, writing
# ---------------------------------------------------------------------------------------------


def parse_override(text):
    """'physics.dt=0.005' → ('physics.dt', 0.005); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise HomeoError(f"--set {shown(text)}: expected key=value, e.g. physics.dt=0.005")
    key, value = (s.strip() for s in text.split("=", 1))
    if not key:
        raise HomeoError(f"--set {shown(text)}: expected key=value with a non-empty key")
    if key.count(".") >= MAX_DEPTH:
        raise HomeoError(f"--set {shown(key)}: expected a key of at most {MAX_DEPTH} dotted parts")
    parsed = parse_toml(f"v = {value}", f"--set {key}", strict=False)
    if parsed is None:
        return key, value
    check_depth(f"--set {key}", parsed)
    return key, parsed["v"]


def parse_toml(text, where, strict=True):
    """The table of the TOML `text`; a syntax error (None unless `strict`), nesting too deep for
    Python's parser or an integer too long to convert is one line naming `where`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        if not strict:
            return None
        raise HomeoError(f"{where}: TOML syntax error: {e}") from None
    except RecursionError:
        raise HomeoError(
            f"{where}: tables or arrays nested too deeply to parse; expected at most {MAX_DEPTH} levels"
        ) from None
    except ValueError as e:  # an integer of more than 4300 digits
        raise HomeoError(f"{where}: TOML value out of range ({str(e).split(':')[0]})") from None


def read_text(path, what="environment file", where=None):
    """The UTF-8 text of the settings file at `path`, refused in one line naming the file (or
    `where`) when it is missing, a folder, not a regular file (a FIFO is not waited on), larger than
    `MAX_FILE_BYTES`, binary (a NUL byte) or not UTF-8."""
    where, an = where or str(path), "an" if what[0] in "aeiou" else "a"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO opens without waiting for a writer
    except FileNotFoundError:
        raise HomeoError(f"{where}: {what} not found") from None
    except (OSError, ValueError) as e:
        raise HomeoError(f"{where}: cannot read the {what} ({getattr(e, 'strerror', None) or e})") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise HomeoError(f"{where}: is a folder; expected {an} {what} (TOML)")
        if not stat.S_ISREG(mode):
            kind = (
                "a FIFO"
                if stat.S_ISFIFO(mode)
                else "a device"
                if stat.S_ISCHR(mode)
                else "not a regular file"
            )
            raise HomeoError(f"{where}: is {kind}; expected {an} {what} (a regular TOML file)")
        with open(fd, "rb", closefd=False) as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise HomeoError(f"{where}: cannot read the {what} ({e.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise HomeoError(
            f"{where}: larger than {MAX_FILE_BYTES // 2**20} MiB; expected {an} {what} (TOML text)"
        )
    if b"\0" in data:
        raise HomeoError(
            f"{where}: a binary file (a NUL byte at offset {data.index(0)}); expected {an} {what} (TOML text)"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise HomeoError(
            f"{where}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start}); expected {an} {what} in UTF-8"
        ) from None


def read_toml(path, what="environment file", where=None):
    """The TOML table of the file at `path` (`read_text`, then `parse_toml`), nested at most
    `MAX_DEPTH` deep: anything wrong is one line naming the file, or `where` (the reader of
    environment files, of experiment files and of the environment an SSP file carries)."""
    where = where or str(path)
    table = parse_toml(read_text(path, what, where), where)
    check_depth(where, table)
    return table


class Environment(dict):
    """A resolved environment: the config dict, and `where`, the file it was read from (what a
    refusal of its units or world names; a plain dict is taken to be environment.toml)."""

    where = "environment.toml"


def source_of(config):
    """The file the resolved `config` was read from, for messages."""
    return getattr(config, "where", "environment.toml")


def check_setting(where, key, value, keys, base_dir, shown_key=None):
    """The canonical `key`'s `value`, checked against its spec in `keys` (`ENVIRONMENT`, or an
    experiment family's `sim.experiment_file.Keys`): by `check_value`, or by the spec's own function
    (a unit's parameters). Anything wrong is one line naming `where` and the key as the reader
    wrote it (`shown_key`, e.g. 'full.experiment.seeds' or the shorthand 'gain')."""
    shown_key = shown_key or key
    spec = keys.spec(where, key, shown_key)
    if callable(spec):
        return spec(where, shown_key, value)
    return check_value(where, shown_key, spec, value, base_dir)


def check_table(where, table, keys, base_dir, prefix=""):
    """The flat canonical settings of the nested `table` (`flatten`), each checked (`check_setting`;
    `prefix` is what the reader wrote before the keys, e.g. 'full.')."""
    return {k: check_setting(where, k, v, keys, base_dir, prefix + k) for k, v in flatten(table).items()}


def read_file(path, keys=ENVIRONMENT, fast=False):
    """The one reader of settings files: the flat canonical settings of the environment or experiment
    file at `path` (its top level; the `[full]` of an experiment file too unless `fast`), each
    checked by `check_setting` against `keys`; relative FMU paths are taken from the file's folder."""
    path = Path(path)
    where, base_dir = str(path), path.resolve().parent
    raw = read_toml(path, keys.what)
    full = raw.pop("full", {}) if keys.full else {}
    if not isinstance(full, dict):
        raise HomeoError(f"{where}: full: expected a table of settings for full mode, got {full!r}")
    if "full" in full:
        raise HomeoError(f"{where}: unknown key 'full.full'; expected the tables of the top level")
    out = check_table(where, raw, keys, base_dir)
    if not fast:
        out.update(check_table(where, full, keys, base_dir, "full."))
    return out


def read_sets(items, keys=ENVIRONMENT):
    """The canonical settings of `--set KEY=VALUE` strings: the value read as TOML (else as a
    string), the key canonical or a shorthand (`keys.canonical`); FMU paths from the working
    directory."""
    out = {}
    for item in items or ():
        key, value = parse_override(item)
        for name, v in flatten({key: value}).items():  # a table value: each of its keys
            for canonical in keys.canonical(name):
                out[canonical] = check_setting(f"--set {item!r}", canonical, v, keys, Path.cwd(), name)
    return out


def read_settings(files, keys=ENVIRONMENT, fast=False, options=(), sets=()):
    """The canonical settings of a run, later ones winning: the settings `files` (`read_file`; None
    is skipped), the command line's `options` ((flag, key, value); a None value is skipped), then
    the `--set` strings `sets` (`read_sets`) — each value checked against `keys`."""
    out = {}
    for path in files:
        if path is not None:
            out.update(read_file(path, keys, fast))
    for flag, key, value in options:
        if value is not None:
            out[key] = check_setting(flag, key, value, keys, Path.cwd())
    out.update(read_sets(sets, keys))
    return out


def load_config(path="environment.toml", overrides=(), controller=None, duration=None, seed=None):
    """The resolved environment (`resolve`) of the file at `path`, `controller` (`--controller`:
    the FMU that replaces the controller unit's, whose parameters then start from the new FMU's own
    defaults), `duration`, `seed` and the `--set` strings `overrides` (`read_settings`), as an
    `Environment`, which remembers `path`. Relative FMU paths are taken from the file's folder,
    those of `controller` and `overrides` from the working directory."""
    values = read_file(path)
    if controller is not None:
        values = _with_controller(values, controller)
    options = (("--duration", "duration", duration), ("--seed", "seed", seed))
    values.update(read_settings((), options=options, sets=overrides))
    config = Environment(resolve(values, str(path)))
    config.where = str(path)
    return config


def _with_controller(values, fmu):
    """The flat environment `values` with the controller unit (the first of role controller, else
    the one named 'controller') replaced, in its place, by the FMU `fmu` (`--controller`)."""
    units = _tables(values, "units")
    name = next((n for n, u in units.items() if u.get("role", "controller") == "controller"), "controller")
    unit = {
        "fmu": os.fspath(fmu),
        "role": "controller",
        "wiring": units.get(name, {}).get("wiring", "direct"),
    }
    new = check_table("--controller", {"units": {name: unit}}, ENVIRONMENT, Path.cwd())
    out = {}
    for key, value in values.items():
        if key.startswith(f"units.{name}."):
            out.update(new)  # the new unit where the old one was
        else:
            out[key] = value
    return {**out, **new}


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(u) for u in v) + "]"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_key(k):
    """A bare TOML key when it is one ([A-Za-z0-9_-]+), else a quoted one."""
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_value(str(k))


def to_toml(config):
    """The resolved config as TOML text (scalars first, then tables, in order)."""
    lines = []

    def table(prefix, node):
        scalars = {k: v for k, v in node.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in node.items() if isinstance(v, dict)}
        if prefix and (scalars or not tables):
            lines.append(f"\n[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        for k, v in tables.items():
            table(f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k), v)

    table("", config)
    return "\n".join(lines).lstrip("\n") + "\n"


def robot_params(config):
    """The `RobotParams` of a resolved config."""
    from sim.hexapod import RobotParams

    return RobotParams(**config["robot"])


def physics_params(config):
    """The `PhysicsParams` of a resolved config."""
    from sim.hexapod import PhysicsParams

    return PhysicsParams(**config["physics"])
