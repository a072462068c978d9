"""`homeo ssp run FILE.ssp --tool fmpy|libcosim|homeo`: an exported system (sim.ssp) in another
master, compared with homeo's own run of the same FMUs.

The reference is homeo's master on the SSP's own files: the environment the SSP carries
(`resources/homeo/environment.toml`) with its world and units taken from the SSP, at the coupling
of the named master — 'jacobi-from-zero' for FMPy's `simulate_ssp` (its connections start at 0),
'jacobi' for libcosim (its connections start with the outputs after initialisation), and for
`--tool homeo` the coupling asked for, against `homeo run` of the carried environment as it is.
Compared: the controller's outputs after every step, y_k (homeo's row k + 1 records them as the
command the world gets, clipped to [−1, 1]: the foreign masters' values are clipped the same way).
libcosim runs in a child process (a crash there is one line).
"""

import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError
from sim.ssp import ENVIRONMENT, read_system

TOOLS = ("fmpy", "libcosim", "homeo")
COUPLING = {"fmpy": "jacobi-from-zero", "libcosim": "jacobi"}


@dataclass
class Comparison:
    """A foreign master's controller outputs (steps × m) against homeo's, and the trunk's travel."""

    tool: str
    coupling: str
    h: float
    outputs: np.ndarray
    reference: np.ndarray
    distance: float

    @property
    def max_abs(self):
        return float(np.max(np.abs(self.outputs - self.reference))) if self.outputs.size else 0.0

    def line(self, path):
        n, m = self.reference.shape
        who = f"homeo run of the environment in {path}" if self.tool == "homeo" else f"{self.tool} ran {path}"
        return (
            f"{who} ({n + 1} steps of {self.h:g} s): controller outputs y against homeo's master on the "
            f"SSP's files (coupling {self.coupling}): max |Δ| = {self.max_abs:.3g} over {n} steps × {m}; "
            f"the world's x travelled {self.distance:.4g} m"
        )


def _extract(path, folder):
    from homeo.fmu.archive import inspect_fmu

    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.startswith("/") or ".." in Path(name).parts:
                raise HomeoError(f"{path}: zip entry {name!r} points outside the file; refused")
        z.extractall(folder)
    for fmu in Path(folder, "resources").glob("*.fmu"):
        inspect_fmu(fmu, require_ports=False)


def _carried(path, folder):
    """The environment the SSP carries (parsed TOML by `sim.config.read_toml`: anything wrong is one
    line naming the SSP file), its units' FMUs taken from the SSP."""
    from sim.config import read_toml

    file = Path(folder) / ENVIRONMENT
    if not file.exists():
        raise HomeoError(f"{path}: no {ENVIRONMENT}; expected an SSP file written by homeo ssp export")
    raw = read_toml(file, where=f"{path}: {ENVIRONMENT}")
    for name, unit in raw.get("units", {}).items():
        unit["fmu"] = str(Path(folder) / "resources" / f"{name}.fmu")
    raw.setdefault("output", {}).update(gif=False, plots=False)
    return raw


def carried_environment(path, folder, coupling):
    """The environment the SSP carries, its FMUs taken from the SSP extracted in `folder`, its world
    the SSP's world FMU at `coupling` with the SSP's parameters (its noise drawn inside it)."""
    from sim.config import validate
    from sim.hexapod_fmu import is_hexapod_fmu

    raw = _carried(path, folder)
    world = raw.get("world")
    if world is None:  # the hexapod: its FMU, with the noise and reward of the environment
        task = raw.pop("task", {})
        world = raw["world"] = {"sensor_noise": raw.get("robot", {}).get("sensor_noise", 0.05)}
        world["parameters"] = {"reward": ("forward_x", "heading").index(task.get("reward", "forward_x"))}
    world["fmu"] = str(Path(folder) / "resources" / "world.fmu")
    if not is_hexapod_fmu(world["fmu"]):  # a plant: its parameters (and noise) as the SSP binds them
        values, _, _ = read_system(path)
        world["parameters"] = {k[len("world.") :]: v for k, v in values.items() if k.startswith("world.")}
        world["sensor_noise"] = 0.0
    world["coupling"] = coupling
    return validate(raw, f"{path}: {ENVIRONMENT}", Path(folder))


def native_environment(path, folder):
    """The environment the SSP carries as `homeo run` runs it: the native hexapod, or the plant FMU
    (unwrapped from its NoisyWorld, whose noise homeo's master adds again)."""
    from sim.config import validate

    raw = _carried(path, folder)
    if "world" in raw:
        world = Path(folder) / "resources" / "world.fmu"
        with zipfile.ZipFile(world) as z:
            if "resources/plant.fmu" in z.namelist():
                world = Path(folder) / "plant.fmu"
                world.write_bytes(z.read("resources/plant.fmu"))
        raw["world"]["fmu"] = str(world)
    return validate(raw, f"{path}: {ENVIRONMENT}", Path(folder))


def homeo_outputs(path, coupling, stop_time=None, native=False):
    """homeo's run of the SSP's system: (controller outputs y_0 … y_{K−2}, x travel, h); `native`:
    of the environment it carries, as `homeo run` runs it."""
    from sim.run import run_environment

    with tempfile.TemporaryDirectory(prefix="homeo-ssp-") as tmp:
        _extract(path, tmp)
        config = native_environment(path, tmp) if native else carried_environment(path, tmp, coupling)
        if stop_time is not None:
            config["duration"] = float(stop_time)
        result = run_environment(config, None, progress=False)
    y = result.block("y")
    px = result.columns.index("px") if "px" in result.columns else None
    travel = float(result.rows[-1, px] - result.rows[0, px]) if px is not None else 0.0
    coupling = config["world"]["coupling"] if native and "world" in config else coupling
    jacobi = coupling not in (None, "gauss-seidel")  # the row holds y_{k−1} (jacobi) or y_k
    return (y[1:] if jacobi else y[:-1]), travel, config["control_interval"]


def _controller_names(path):
    """(controller component, its y connectors in order) from the SSD's connections to the world."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    links = [c for c in root.iter("{http://ssp-standard.org/SSP1/SystemStructureDescription}Connection")]
    to_world = [c for c in links if c.get("endElement") == "world"]
    if not to_world:
        raise HomeoError(f"{path}: no connection into the world; expected a controller's y → world")
    return to_world[0].get("startElement"), [c.get("startConnector") for c in to_world]


def fmpy_outputs(path, steps, h):
    """The controller's outputs after each of `steps` steps in FMPy's `simulate_ssp`."""
    from sim.ssp import simulate_in_fmpy

    unit, ys = _controller_names(path)
    result = simulate_in_fmpy(path, stop_time=(steps - 0.5) * h, step_size=h)
    return np.column_stack([result[f"{unit}.{y}"] for y in ys])[:steps]


def libcosim_outputs(path, steps):
    """The controller's outputs after each of `steps` steps in libcosim (`from_ssp_file`, its step
    size from the SSP's fixed-step annotation), in this process."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    unit, ys = _controller_names(path)
    with tempfile.TemporaryDirectory(prefix="homeo-libcosim-") as tmp:
        _extract(path, tmp)
        execution = CosimExecution.from_ssp_file(tmp)
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        index = execution.slave_index_from_instance_name(unit)
        refs = {
            (v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
            for v in execution.slave_variables(index)
        }
        y_refs = [refs[y] for y in ys]
        out = []
        for _ in range(steps):
            if not execution.step():
                raise HomeoError(f"libcosim on {path}: a step failed")
            out.append(observer.last_real_values(index, y_refs))
    return np.array(out)


def _libcosim_in_child(path, steps, timeout=600):
    with tempfile.TemporaryDirectory(prefix="homeo-libcosim-out-") as tmp:
        out = Path(tmp) / "y.npy"
        r = subprocess.run(
            [sys.executable, "-m", "sim.ssp_run", str(path), str(steps), str(out)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if r.returncode != 0 or not out.exists():
            last = (r.stderr.strip().splitlines() or [f"exit status {r.returncode}"])[-1]
            raise HomeoError(f"libcosim on {path}: failed ({last})")
        return np.load(out)


def run_ssp(path, tool, stop_time=None, coupling="jacobi"):
    """Run the SSP file in `tool` and compare with homeo's master (module docstring): a `Comparison`."""
    if tool not in TOOLS:
        raise HomeoError(f"--tool {tool!r}: expected one of {', '.join(TOOLS)}")
    path = Path(path)
    if not path.is_file():
        raise HomeoError(f"{path}: file not found; expected an SSP file written by homeo ssp export")
    _, stop, _ = read_system(path)
    stop_time = stop if stop_time is None else stop_time
    coupling = COUPLING.get(tool, coupling)
    reference, travel, h = homeo_outputs(path, coupling, stop_time)
    steps = len(reference)
    if tool == "fmpy":
        outputs = fmpy_outputs(path, steps, h)
    elif tool == "libcosim":
        outputs = _libcosim_in_child(path, steps)
    else:
        outputs, _, _ = homeo_outputs(path, None, stop_time, native=True)
    return Comparison(tool, coupling, h, np.clip(outputs, -1.0, 1.0), reference, travel)


if __name__ == "__main__":  # the child process of `_libcosim_in_child`
    ssp, n, out = sys.argv[1:4]
    try:
        np.save(out, libcosim_outputs(ssp, int(n)))
    except HomeoError as e:
        sys.exit(f"error: {e}")
