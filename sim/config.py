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
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from homeo.errors import HomeoError
from sim.hexapod import PhysicsParams, RobotParams

# The one home of the robot's and the physics' defaults: the dataclasses `sim.hexapod`
# builds the robot from. `SCHEMA` reads them; environment.toml restates them for the reader
# (tests/test_config.py checks that it says the same).
_PHYSICS = PhysicsParams()
_ROBOT = RobotParams()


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
    "physics.dt": Key(float, _PHYSICS.dt, 0.0, 0.05, open_low=True, description="physics step (s)"),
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
}


# ---------------------------------------------------------------------------------------------
# Checking values
# ---------------------------------------------------------------------------------------------


def type_name(t):
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}[t]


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
        raise HomeoError(f"{where}: {key}: expected {type_name(t)}, got {value!r}")
    if t is float:
        value = float(value)
        if not math.isfinite(value):
            raise HomeoError(f"{where}: {key}: expected a finite number, got {value!r}")
    if t in (int, float):
        low_ok = value > spec.low if spec.open_low else value >= spec.low
        if not (low_ok and value <= spec.high):
            lb = "(" if spec.open_low else "["
            raise HomeoError(
                f"{where}: {key}: expected a value in {lb}{spec.low:g}, {spec.high:g}], got {value!r}"
            )
    if spec.choices and value not in spec.choices:
        raise HomeoError(
            f"{where}: {key}: expected one of {', '.join(map(repr, spec.choices))}, got {value!r}"
        )
    return value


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
        path = Path(u["fmu"]).expanduser()
        if not path.is_absolute():
            path = base_dir / path
        path = path.resolve()
        if not path.is_file():
            raise HomeoError(
                f"{where}: units.{name}.fmu: file not found: {path}"
                + (" (build the units with `homeo fmu build`)" if "fmus/dist" in str(path) else "")
            )
        u["fmu"] = str(path)
        u.setdefault("role", "controller")
        u.setdefault("wiring", "direct")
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
        choices=("gauss-seidel", "jacobi"),
        description="gauss-seidel: the plant steps with the commands of this step (as the hexapod); "
        "jacobi: with those of the last communication point (as FMPy's SSP runner)",
    ),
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
    path = Path(out["fmu"]).expanduser()
    path = (path if path.is_absolute() else base_dir / path).resolve()
    if not path.is_file():
        raise HomeoError(f"{where}: world.fmu: file not found: {path}")
    out["fmu"] = str(path)
    out.setdefault("sensor_noise", WORLD_KEYS["sensor_noise"].default)
    out.setdefault("coupling", WORLD_KEYS["coupling"].default)
    out.setdefault("parameters", {})
    return out


def check_interval(where, control_interval, dt):
    """control_interval must be a whole multiple of physics.dt; returns the physics steps per
    control step (environment files and experiment files)."""
    ratio = control_interval / dt
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise HomeoError(
            f"{where}: control_interval: expected a whole multiple of physics.dt ({dt!r}), got {control_interval!r}"
        )
    return int(round(ratio))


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
    flat = flatten(raw, keep=("units", "world"))
    units = flat.pop("units", None)
    world = flat.pop("world", None)
    for key in flat:
        if key not in SCHEMA:
            section = key.rsplit(".", 1)[0] + "." if "." in key else ""
            near = sorted(k for k in SCHEMA if k.startswith(section)) or sorted(SCHEMA)
            raise HomeoError(f"{where}: unknown key {key!r}; expected one of {', '.join(near)}")
    values = {k: check_value(where, k, spec, flat.get(k, spec.default)) for k, spec in SCHEMA.items()}
    check_interval(where, values["control_interval"], values["physics.dt"])
    if values["duration"] < values["control_interval"]:
        raise HomeoError(
            f"{where}: duration: expected at least one control interval "
            f"({values['control_interval']!r} s), got {values['duration']!r}"
        )
    config = nested(values)
    config["units"] = _check_units(where, units if units is not None else {}, base_dir)
    if world is not None:
        config["world"] = _check_world(where, world, base_dir)
    return config


# ---------------------------------------------------------------------------------------------
# Loading, overriding, writing
# ---------------------------------------------------------------------------------------------


def parse_override(text):
    """'physics.dt=0.005' → ('physics.dt', 0.005); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise HomeoError(f"--set {text!r}: expected key=value, e.g. physics.dt=0.005")
    key, value = (s.strip() for s in text.split("=", 1))
    if not key:
        raise HomeoError(f"--set {text!r}: expected key=value with a non-empty key")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key, parsed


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


def read_toml(path, what="environment file"):
    """The TOML table of the file at `path`; a missing or unreadable file or a syntax error is one
    line naming the file (the reader of environment files and of experiment files)."""
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise HomeoError(f"{where}: {what} not found") from None
    except OSError as e:
        raise HomeoError(f"{where}: cannot read the {what} ({e.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise HomeoError(f"{where}: TOML syntax error: {e}") from None


def load_config(path="environment.toml", overrides=(), controller=None, duration=None, seed=None):
    """Load, override and check the environment at `path`; return the resolved config dict.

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
    return validate(raw, where, path.resolve().parent)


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
