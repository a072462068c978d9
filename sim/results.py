"""The one results folder: its layout and the one writer of each file every folder has.

`homeo run`, `homeo reproduce NAME` and the story all write

    <out>/<name>/<UTC stamp>_s<seed>/      (stamp 20261221T150417Z; suffixed -1, -2 … if taken)
        config.toml     the resolved settings (`write_config`)
        meta.json       versions, the root seed, every FMU with its sha256 (`write_meta`)
        summary.json    the numbers (`write_summary`)

plus what each computes (timeseries.csv, figures, hexapod.gif). Every file is written whole or not
at all: into a temporary file beside it, then renamed (`write_atomic`).
"""

import datetime
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

STAMP = "%Y%m%dT%H%M%SZ"


def new_folder(out, name, seed):
    """Create and return `<out>/<name>/<UTC stamp>_s<seed>/` (suffixed -1, -2 … if it exists)."""
    base = Path(out) / name
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime(STAMP)
    folder = base / f"{stamp}_s{seed}"
    k = 1
    while folder.exists():
        folder = base / f"{stamp}_s{seed}-{k}"
        k += 1
    folder.mkdir(parents=True)
    return folder


def write_atomic(path, data):
    """Write `data` (str: UTF-8, or bytes) to `path` whole: a temporary file in the same folder,
    flushed to disk, then renamed over `path` (a reader never sees half a file)."""
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path, obj):
    """`obj` as indented JSON (numpy scalars and arrays as numbers and lists), atomically."""
    return write_atomic(path, json.dumps(jsonable(obj), indent=2) + "\n")


def jsonable(v):
    """`v` with numpy arrays and scalars turned into lists and Python numbers (dicts, lists kept)."""
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    return v


def write_config(folder, text):
    """config.toml: the resolved settings, as TOML text."""
    return write_atomic(Path(folder) / "config.toml", text)


def write_summary(folder, summary):
    """summary.json: the numbers of the run or experiment."""
    return write_json(Path(folder) / "summary.json", summary)


def versions():
    """The versions that made a result: homeo, Python, numpy, PyBullet, FMPy and the platform."""
    from importlib.metadata import PackageNotFoundError, version

    import fmpy

    import sim.hexapod  # noqa: F401  (imports pybullet with its build-time line silenced)

    def v(name):
        try:
            return version(name)
        except PackageNotFoundError:
            return None

    return {
        "homeo": v("homeo"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pybullet": v("pybullet"),
        "fmpy": fmpy.__version__,
        "platform": platform.platform(),
    }


def fmu_record(path):
    """What meta.json says of one FMU file: its path, sha256, FMI version and model identifier."""
    from homeo.fmu.archive import inspect_fmu

    info = inspect_fmu(path, require_ports=False)
    return {
        "fmu": str(path),
        "sha256": info.sha256,
        "fmi_version": info.fmi_version,
        "model_identifier": info.model_identifier,
    }


def unit_record(unit, wiring):
    """What meta.json says of a loaded unit (sim.units.FmuUnit): its FMU, role, wiring, parameters."""
    return {
        "fmu": str(unit.path),
        "sha256": unit.info.sha256,
        "fmi_version": unit.info.fmi_version,
        "model_identifier": unit.info.model_identifier,
        "role": unit.role,
        "wiring": wiring,
        "parameters": unit.parameters,
    }


def world_record(world):
    """What meta.json says of a plant world (sim.world.PlantWorld): its FMU and ports."""
    return {
        "fmu": str(world.path),
        "sha256": world.info.sha256,
        "fmi_version": world.info.fmi_version,
        "model_identifier": world.info.model_identifier,
        "sensors": world.sensor_names,
        "motors": world.motor_names,
        "reward": world.reward_var.name if world.reward_var else None,
        "parameters": world.parameters,
    }


def write_meta(folder, seed, units, **extra):
    """meta.json: versions, the root `seed`, `extra` (e.g. the component seeds, the backends, the
    world), every FMU the result ran (`units`: name → `fmu_record` or `unit_record`), the start
    time and the command."""
    meta = {
        "versions": versions(),
        "seed": seed,
        **extra,
        "units": units,
        "started_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": sys.argv,
    }
    return write_json(Path(folder) / "meta.json", meta)
