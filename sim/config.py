"""`environment.toml`: the co-simulation environment, loaded, checked and resolved.

Every key the file may hold is listed once in `SCHEMA` (type, default, range, meaning); a key not
listed, a value of the wrong type or out of range, a missing FMU and a TOML syntax error are each a
`HomeoError` whose one-line message names the file and the key. `--set key=value` overrides any key
(dotted, e.g. `physics.dt=0.005`, `units.controller.parameters.eps_C=0.05`).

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


SCHEMA = {
    "name": Key(str, "hexapod", description="experiment name: runs go to <output.dir>/<name>/"),
    "duration": Key(float, 60.0, 0.0, 1e6, open_low=True, description="simulated time (s)"),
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
    "fmu": Key(str, None, description="path of the FMU (relative to the environment file's folder)"),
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


def check_value(where, key, spec, value):
    """Return `value` converted to `spec.type`, or raise a one-line HomeoError naming `where: key`."""
    t = spec.type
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
    return value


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


def flatten(table, prefix="", keep=()):
    """{'physics': {'dt': 0.01}} → {'physics.dt': 0.01}; the tables named in `keep` (dotted, e.g.
    'units') stay whole (environment files and experiment files)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key not in keep:
            out.update(flatten(v, key + ".", keep))
        else:
            out[key] = v
    return out


def _check_units(where, units, base_dir):
    if not isinstance(units, dict) or not units:
        raise HomeoError(f"{where}: units: expected at least one [units.<name>] table with an fmu")
    resolved = {}
    for name, unit in units.items():
        if not isinstance(unit, dict):
            raise HomeoError(f"{where}: units.{name}: expected a table, got {unit!r}")
        u = {}
        for k, v in unit.items():
            key = f"units.{name}.{k}"
            if k == "parameters":
                if not isinstance(v, dict):
                    raise HomeoError(f"{where}: {key}: expected a table of parameter values, got {v!r}")
                for pk, pv in v.items():
                    if isinstance(pv, dict) or isinstance(pv, str) or isinstance(pv, list):
                        raise HomeoError(f"{where}: {key}.{pk}: expected a number or true/false, got {pv!r}")
                u["parameters"] = dict(v)
            elif k in UNIT_KEYS:
                u[k] = check_value(where, key, UNIT_KEYS[k], v)
            else:
                raise HomeoError(
                    f"{where}: unknown key {key!r}; expected one of "
                    f"{', '.join(sorted([*UNIT_KEYS, 'parameters']))}"
                )
        if "fmu" not in u:
            raise HomeoError(f"{where}: units.{name}.fmu: missing; expected the path of an FMU")
        u["fmu"] = fmu_file(where, f"units.{name}.fmu", u["fmu"], base_dir)
        u.setdefault("role", "controller")
        u.setdefault("wiring", "direct")
        u.setdefault("isolation", "auto")
        u.setdefault("timeout", 10.0)
        u.setdefault("parameters", {})
        resolved[name] = u
    controllers = [n for n, u in resolved.items() if u["role"] == "controller"]
    if len(controllers) > 1:
        raise HomeoError(
            f"{where}: units: expected one unit with role 'controller', got {len(controllers)} "
            f"({', '.join(controllers)})"
        )
    return resolved


WORLD_KEYS = {
    "fmu": Key(
        str, None, description="a plant FMU as the world: its outputs are the sensors, its inputs the motors"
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


def _check_world(where, world, base_dir):
    """`[world]`: a plant FMU instead of the hexapod (sim.plant), its noise and parameters."""
    if not isinstance(world, dict):
        raise HomeoError(f'{where}: world: expected a table with fmu = "…", got {world!r}')
    out = {}
    for k, v in world.items():
        key = f"world.{k}"
        if k == "parameters":
            if not isinstance(v, dict) or any(isinstance(x, (dict, list, str, bool)) for x in v.values()):
                raise HomeoError(f"{where}: {key}: expected a table of numbers, got {v!r}")
            out["parameters"] = dict(v)
        elif k in WORLD_KEYS:
            out[k] = check_value(where, key, WORLD_KEYS[k], v)
        else:
            raise HomeoError(
                f"{where}: unknown key {key!r}; expected one of {', '.join(sorted([*WORLD_KEYS, 'parameters']))}"
            )
    if "fmu" not in out:
        raise HomeoError(f"{where}: world.fmu: missing; expected the path of a plant FMU")
    out["fmu"] = fmu_file(where, "world.fmu", out["fmu"], base_dir)
    out.setdefault("sensor_noise", WORLD_KEYS["sensor_noise"].default)
    out.setdefault("coupling", WORLD_KEYS["coupling"].default)
    out.setdefault("isolation", WORLD_KEYS["isolation"].default)
    out.setdefault("timeout", WORLD_KEYS["timeout"].default)
    out.setdefault("parameters", {})
    return out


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


def validate(raw, where, base_dir):
    """Check a parsed environment table; return the resolved config (nested dicts, defaults filled)."""
    check_depth(where, raw)
    flat = flatten(raw, keep=("units", "world"))
    units = flat.pop("units", None)
    world = flat.pop("world", None)
    for key in flat:
        if key not in SCHEMA:
            section = key.rsplit(".", 1)[0] + "." if "." in key else ""
            near = sorted(k for k in SCHEMA if k.startswith(section)) or sorted(SCHEMA)
            raise HomeoError(f"{where}: unknown key {shown(key)}; expected one of {', '.join(near)}")
    values = {k: check_value(where, k, spec, flat.get(k, spec.default)) for k, spec in SCHEMA.items()}
    check_name(where, "name", values["name"])
    check_interval(where, values["control_interval"], values["physics.dt"])
    if values["duration"] < values["control_interval"]:
        raise HomeoError(
            f"{where}: duration: expected at least one control interval "
            f"({values['control_interval']!r} s), got {values['duration']!r}"
        )
    check_memory(where, values)
    config = nested(values)
    config["units"] = _check_units(where, units if units is not None else {}, base_dir)
    if world is not None:
        given = sorted(k for k in flat if k.startswith("task."))
        if given:
            raise HomeoError(
                f"{where}: {given[0]}: a [world] plant pays its own output r; the [task] table is the hexapod's"
            )
        del config["task"]
        config["world"] = _check_world(where, world, base_dir)
    return config


def run_bytes(values):
    """(bytes of the rows a run keeps, bytes of its GIF frames) for the flat, checked `values`."""
    steps = int(round(values["duration"] / values["control_interval"]))
    width = values["output.gif_width"]
    frames = min(steps, values["output.gif_frames"]) if values["output.gif"] else 0
    return steps * ROW_COLUMNS * 8, frames * width * (width * 3 // 4) * 3


def check_memory(where, values):
    """Refuse a duration and control interval whose rows, or GIF settings whose frames with the rows,
    would need more than `MEMORY_LIMIT` bytes: one line naming the keys and the limit."""
    rows, frames = run_bytes(values)
    gib, limit = 2**30, f"expected at most {MEMORY_LIMIT / 2**30:g} GiB"
    if rows > MEMORY_LIMIT:
        raise HomeoError(
            f"{where}: duration / control_interval: {values['duration']!r} s at {values['control_interval']!r} s "
            f"needs {rows / gib:.3g} GiB of rows ({ROW_COLUMNS} values × 8 bytes a step); {limit}"
        )
    if rows + frames > MEMORY_LIMIT:
        width = values["output.gif_width"]
        raise HomeoError(
            f"{where}: output.gif_frames / output.gif_width: {values['output.gif_frames']} frames of "
            f"{width} × {width * 3 // 4} pixels need {frames / gib:.3g} GiB besides {rows / gib:.3g} GiB of rows; "
            f"{limit} in all"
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


def apply_override(raw, key, value):
    """Set the dotted `key` in the nested table `raw` (creating tables on the way)."""
    node = raw
    *parents, leaf = key.split(".")
    for p in parents:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise HomeoError(f"--set {key}: {p!r} is a value, not a table")
        node = nxt
    node[leaf] = value


def read_text(path, what="environment file"):
    """The UTF-8 text of the settings file at `path`, refused in one line naming the file when it is
    missing, a folder, not a regular file (a FIFO is not waited on), larger than `MAX_FILE_BYTES`,
    binary (a NUL byte) or not UTF-8."""
    where, an = str(path), "an" if what[0] in "aeiou" else "a"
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


def read_toml(path, what="environment file"):
    """The TOML table of the file at `path` (`read_text`, then `parse_toml`), nested at most
    `MAX_DEPTH` deep: anything wrong is one line naming the file (the reader of environment files
    and of experiment files)."""
    table = parse_toml(read_text(path, what), str(path))
    check_depth(str(path), table)
    return table


class Environment(dict):
    """A resolved environment: the config dict, and `where`, the file it was read from (what a
    refusal of its units or world names; a plain dict is taken to be environment.toml)."""

    where = "environment.toml"


def source_of(config):
    """The file the resolved `config` was read from, for messages."""
    return getattr(config, "where", "environment.toml")


def load_config(path="environment.toml", overrides=(), controller=None, duration=None, seed=None):
    """Load, override and check the environment at `path`; return the resolved config dict (an
    `Environment`, which remembers `path`).

    `overrides` are 'key=value' strings (`--set`); `controller` replaces the FMU of the controller
    unit (its parameters then start from the new FMU's own defaults); `duration` and `seed` override
    the keys of the same name. Relative FMU paths are taken from the file's folder, except
    `controller`, which is taken from the working directory.
    """
    path = Path(path)
    where = str(path)
    raw = read_toml(path)
    if controller is not None:
        units = raw.setdefault("units", {})
        names = [
            n for n, u in units.items() if isinstance(u, dict) and u.get("role", "controller") == "controller"
        ]
        name = names[0] if names else "controller"
        units[name] = {
            "fmu": str(Path(controller).expanduser().resolve()),
            "role": "controller",
            "wiring": units.get(name, {}).get("wiring", "direct") if names else "direct",
        }
    for text_kv in overrides:
        apply_override(raw, *parse_override(text_kv))
    if duration is not None:
        raw["duration"] = duration
    if seed is not None:
        raw["seed"] = seed
    config = Environment(validate(raw, where, path.resolve().parent))
    config.where = where
    return config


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
