"""The hexapod world as an FMI 2.0 co-simulation FMU, `fmus/dist/fmi2/Hexapod.fmu`.

`build_hexapod()` packs the pythonfmu slave `fmus/hexapod/homeo_hexapod.py` with this checkout's
`sim/hexapod.py` (shipped as `homeo_hexapod_physics.py`), pythonfmu's Python package and its
prebuilt FMI 2.0 binary. What pythonfmu's own builder does not give, done here:
- the FMU state: the slave overrides pythonfmu's `_get_fmu_state` (which saves only the registered
  variables) with the whole world — the PyBullet world (saveBullet), servo set-points, noise
  generator, reward memory and outputs;
- modelDescription.xml is written here from the one variable table (`variable_table`, shipped as
  `resources/variables.json`, which the slave registers in the same order): with
  `<InitialUnknowns>`, min/max of the parameters, a GUID that is a hash of the content, no date;
- a reproducible zip (sorted entries, fixed dates), rebuilt only when its content changed.

The host needs CPython 3.11 with numpy and pybullet importable: the binary runs the slave in the
Python of the process that loads it (docs/fmu_reference.md, "The hexapod FMU").
"""

import os
from pathlib import Path

from homeo.errors import HomeoError
from sim.python_fmu import pack

ROOT = Path(__file__).resolve().parents[1]
NAME = "Hexapod"
DESCRIPTION = "The PyBullet hexapod world: motor commands y in; sensors x, pose and rewards out"
SLAVE = ROOT / "fmus" / "hexapod" / "homeo_hexapod.py"
PHYSICS = ROOT / "sim" / "hexapod.py"
N = 12
POSE = ("px", "py", "pz", "roll", "pitch", "yaw")
REWARDS = ("forward_x", "heading")
STEP = 0.02  # the DefaultExperiment's step: homeo's control interval
_NOISE_FREE = "from homeo.errors import HomeoError"


def _parameter(name, key):
    """One parameter of the table from a schema `Key` (sim.config): Real, Integer or Boolean;
    a string key with choices is an Integer index into `choices`."""
    v = {"name": name, "causality": "parameter", "variability": "fixed", "description": key.description}
    if key.choices:
        v.update(type="Integer", start=list(key.choices).index(key.default), choices=list(key.choices))
        v["min"], v["max"] = 0, len(key.choices) - 1
        v["description"] += " (" + ", ".join(f"{i} = {c}" for i, c in enumerate(key.choices)) + ")"
        return v
    kind = {bool: "Boolean", int: "Integer", float: "Real"}[key.type]
    v.update(type=kind, start=key.default if kind != "Real" else float(key.default))
    if kind != "Boolean":
        for bound, value in (("min", key.low), ("max", key.high)):
            if value not in (float("inf"), float("-inf")):
                v[bound] = int(value) if kind == "Integer" else float(value)
    return v


def variable_table():
    """Every variable of the FMU in value-reference order: inputs y, outputs x, q, pose, up,
    rewards, r, then the parameters (the schema's robot.* and physics.* keys, sensor_noise, seed,
    reward)."""
    from sim.config import SCHEMA, Key

    def out(name, description):
        return {"name": name, "type": "Real", "causality": "output", "variability": "continuous",
                "description": description}  # fmt: skip

    table = [
        {"name": f"y[{i}]", "type": "Real", "causality": "input", "variability": "continuous",
         "start": 0.0, "description": f"motor command {i} in [-1, 1] (servo set-point y*limit)"}
        for i in range(1, N + 1)
    ]  # fmt: skip
    table += [out(f"x[{i}]", f"sensor {i}: clip(angle/limit + noise, -1, 1)") for i in range(1, N + 1)]
    table += [out(f"q[{i}]", f"sensor {i} without noise: clip(angle/limit, -1, 1)") for i in range(1, N + 1)]
    table += [out(p, f"trunk pose: {p} ({'m' if p[0] == 'p' else 'rad'})") for p in POSE]
    table += [out("up", "z component of the trunk's up axis (1 upright, < 0 upside down)")]
    table += [out("forward_x", "reward: trunk displacement along world +x over the last step / h")]
    table += [out("heading", "reward: trunk displacement along its heading over the last step / h")]
    table += [out("r", "the reward `reward` selects")]
    for name, key in SCHEMA.items():
        if name.split(".")[0] in ("robot", "physics") and name != "robot.sensor_noise":
            table.append(_parameter(name, key))
    noise = SCHEMA["robot.sensor_noise"]
    table.append(_parameter("sensor_noise", noise) | {"description": "std of the Gaussian noise on x"})
    table.append(
        {"name": "seed", "type": "Integer", "causality": "parameter", "variability": "fixed", "start": 0,
         "min": 0, "max": 2**31 - 1,
         "description": "root seed of homeo run: the noise is its first spawned SeedSequence child"}
    )  # fmt: skip
    table.append(_parameter("reward", Key(str, "forward_x", choices=REWARDS, description="the reward r")))
    return table


def physics_source():
    """sim/hexapod.py as the FMU ships it: its one homeo import replaced by a local exception."""
    text = PHYSICS.read_text()
    if _NOISE_FREE not in text:
        raise HomeoError(f"{PHYSICS}: expected the line {_NOISE_FREE!r} (the FMU replaces it)")
    local = 'class HomeoError(ValueError):\n    """A refused value (homeo.errors.HomeoError outside the FMU)."""\n'
    return text.replace(_NOISE_FREE, local, 1)


def contents():
    """{path in the .fmu: bytes} of the whole FMU, and its GUID."""
    resources = {
        "homeo_hexapod.py": SLAVE.read_bytes(),
        "homeo_hexapod_physics.py": physics_source().encode(),
    }
    return pack(NAME, DESCRIPTION, variable_table(), resources, "homeo_hexapod", step=STEP)


def build_hexapod(dist=None, build=None, force=False):
    """Build `dist`/fmi2/Hexapod.fmu (default: homeo's fmus/dist; only when its content changed,
    unless `force`); a `homeo.fmu.build.Built`."""
    from homeo.fmu.build import BUILD, DIST, Built, _zip_bytes

    dist, build = DIST if dist is None else dist, BUILD if build is None else build
    files, token = contents()
    out = Path(dist) / "fmi2" / f"{NAME}.fmu"
    stamp = Path(build) / "fmi2" / f"{NAME}.stamp"
    key = token
    if not force and out.exists() and stamp.exists() and stamp.read_text() == key:
        return Built(out, False, token)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")  # builds may run in parallel
    tmp.write_bytes(_zip_bytes(files))
    tmp.replace(out)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    tmp_stamp = stamp.with_name(f".{stamp.name}.{os.getpid()}.tmp")
    tmp_stamp.write_text(key)
    tmp_stamp.replace(stamp)
    return Built(out, True, token)


def host_environment(environ=None):
    """The environment variables a host that is not Python (fmuCheck, fmusim, a C++ master) needs to
    run the FMU in this Python: `LD_PRELOAD` of its libpython and `PYTHONPATH` with its
    site-packages (numpy, pybullet), over `environ` (default: os.environ)."""
    import os
    import site
    import sysconfig

    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    paths = os.pathsep.join(site.getsitepackages())
    return {**(os.environ if environ is None else environ), "LD_PRELOAD": str(lib), "PYTHONPATH": paths}


def is_hexapod_fmu(path):
    """Whether the file at `path` is this hexapod world's FMU: an FMI 2.0 model Hexapod with the
    variables y, x, q, the pose, up and r (False for anything else, a broken file included: the
    plant world's checks then name what is wrong)."""
    import xml.etree.ElementTree as ET
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return False
    names = {v.get("name") for v in root.iter("ScalarVariable")}
    need = {"y[1]", "x[12]", "q[12]", "r", "up", *POSE}
    return root.get("modelName") == NAME and root.get("fmiVersion") == "2.0" and need <= names


def world_parameters(config, where="environment.toml"):
    """The hexapod FMU's parameters from a resolved environment: its robot.* and physics.* keys,
    `sensor_noise` (world.sensor_noise with a `[world]` table, else robot.sensor_noise), `seed`
    (the root seed), `reward` (task.reward, when the environment has a task); then
    world.parameters over them."""
    table = {v["name"]: v for v in variable_table() if v["causality"] == "parameter"}
    values = {}
    for name, v in table.items():
        group, _, key = name.partition(".")
        if group in ("robot", "physics"):
            value = config[group][key]
            values[name] = v["choices"].index(value) if "choices" in v else value
    world = config.get("world", {})
    values["sensor_noise"] = world["sensor_noise"] if world else config["robot"]["sensor_noise"]
    if config["seed"] > table["seed"]["max"]:
        raise HomeoError(
            f"{where}: seed: the hexapod FMU takes a root seed of at most {table['seed']['max']} "
            f"(an FMI 2.0 Integer), got {config['seed']}"
        )
    values["seed"] = config["seed"]
    if "task" in config:
        values["reward"] = REWARDS.index(config["task"]["reward"])
    values.update(world.get("parameters", {}))
    return values
