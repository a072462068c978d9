"""The one results folder: its layout and the one writer of each file every folder has.

`homeo run`, `homeo reproduce NAME` and the story all write

    <out>/<name>/<UTC stamp>_s<seed>/      (stamp 20261221T150417Z; suffixed -1, -2 … if taken)
        config.toml     the resolved settings (`write_config`)
        meta.json       versions, the root seed, every FMU with its sha256 (`write_meta`)
        summary.json    the numbers (`write_summary`)

plus what each computes (timeseries.csv, figures, hexapod.gif). Every file is written whole or not
at all: into a temporary file beside it, then renamed (`write_atomic`).
"""

import dataclasses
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


def jsonable(value):
    """`value` as JSON data: dataclasses as dicts, numpy arrays as lists, numpy scalars as numbers;
    anything else JSON cannot hold as its repr."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
        return jsonable({**fields, **getattr(value, "__dict__", {})})  # with attributes set later
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "__dict__"):
        return {"type": type(value).__name__, **jsonable(vars(value))}
    return repr(value)


def write_config(folder, text):
    """config.toml: the resolved settings, as TOML text."""
    return write_atomic(Path(folder) / "config.toml", text)


def write_summary(folder, summary):
    """summary.json: the numbers of the run or experiment."""
    return write_json(Path(folder) / "summary.json", summary)


def package_version(name):
    """The installed version of the distribution `name`, or None where it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


def versions():
    """The versions that made a result: homeo, Python, numpy, PyBullet, FMPy and the platform."""
    import fmpy

    import sim.hexapod  # noqa: F401  (imports pybullet with its build-time line silenced)

    return {
        "homeo": package_version("homeo"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pybullet": package_version("pybullet"),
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
        "isolation": "process" if getattr(unit, "isolated", False) else "none",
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
        "reward": world.reward_name,
        "parameters": world.parameters,
        "isolation": "process" if getattr(world, "isolated", False) else "none",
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


CSV_FORMAT = "%.17g"  # 17 significant digits: every float64 round-trips exactly


def prefix_size(path, k):
    """The byte length of the header and the first k whole rows of the CSV file `path` (a
    HomeoError if it has fewer)."""
    from homeo.errors import HomeoError

    size = lines = 0
    with open(path, "rb") as f:
        for line in f:
            if lines == k + 1 or not line.endswith(b"\n"):
                break
            size += len(line)
            lines += 1
    if lines < k + 1:
        raise HomeoError(
            f"{path}: {max(lines - 1, 0)} whole rows, expected at least {k} (the checkpointed step)"
        )
    return size


def rows_sha256(path, k):
    """sha256 of the header and the first k rows of the CSV file `path`, as they are on disk."""
    import hashlib

    size = prefix_size(path, k)
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while size > 0:
            chunk = f.read(min(size, 1 << 20))
            h.update(chunk)
            size -= len(chunk)
    return h.hexdigest()


class TimeSeries:
    """timeseries.csv, streamed: a header, then blocks of rows appended whole.

    A block is one encoded write through the file descriptor; if the write fails (a full disk, a
    folder made read-only), the file is cut back to the last whole block before the error goes on,
    so the file always ends at a row boundary.
    """

    def __init__(self, path, columns, k0=None):
        self.path, self.columns = Path(path), tuple(columns)
        self.row = ",".join([CSV_FORMAT] * len(self.columns)) + "\n"
        if k0 is None:  # a new file: the header
            self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            self.size = 0
            self._append((",".join(self.columns) + "\n").encode())
        else:  # an interrupted run's file: its header and first k0 rows, the rest cut off
            self.size = prefix_size(self.path, k0)
            self.fd = os.open(self.path, os.O_WRONLY)
            os.ftruncate(self.fd, self.size)
            os.lseek(self.fd, self.size, os.SEEK_SET)

    def _append(self, data):
        try:
            view = memoryview(data)
            while view:
                n = os.write(self.fd, view)
                view = view[n:]
        except OSError:
            os.ftruncate(self.fd, self.size)  # back to the last whole block
            os.lseek(self.fd, self.size, os.SEEK_SET)
            raise
        self.size += len(data)

    def write_block(self, block):
        """Append the rows of `block` (17 significant digits) whole, or not at all."""
        self._append("".join(self.row % tuple(r) for r in block.tolist()).encode())

    def flush(self):
        """Make what was appended durable (fsync)."""
        os.fsync(self.fd)

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
