"""Drive an FMI 2.0 controller unit in third-party importers: Ecos (ecospy) and the Open Simulation
Platform's libcosim (libcosimpy), with the loop order of docs/fmu_reference.md.

Both importers can kill the whole process on a file they cannot handle, so run them through
`run_in_subprocess`, which executes `python -m homeo.fmu.importers IMPORTER FMU INPUTS OUTPUTS`
and returns the outputs, or raises HomeoError with the importer's last words.

Ecos's library links against oneTBB (libtbb.so.12). No system package is needed: the `tbb` wheel (in
the test extras, pinned in constraints.txt) ships the library, and `load_tbb` loads it from there
before ecospy is imported, so the dynamic linker finds it already in the process.
"""

import ctypes
import importlib.metadata
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError

H = 0.01
TBB = "libtbb.so.12"


def load_tbb():
    """Load the tbb wheel's libtbb.so.12 into the process (global symbols), for Ecos's library."""
    try:
        files = importlib.metadata.files("tbb") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    paths = [f.locate() for f in files if f.name == TBB]
    if not paths or not Path(paths[0]).exists():
        raise HomeoError(
            f"ecos needs {TBB}, which the Python package tbb provides, and tbb is not installed "
            "(make install installs it; by hand: pip install -c constraints.txt tbb)"
        )
    return ctypes.CDLL(str(Path(paths[0]).resolve()), mode=ctypes.RTLD_GLOBAL)


def run_ecos(fmu, xs):
    """Outputs y after each step of the unit in Ecos; xs is (steps, n)."""
    load_tbb()
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("unit", str(fmu))
    sim = EcosSimulation(structure=structure, step_size=H)
    sim.init()
    n, ys = xs.shape[1], []
    m = n
    for x in xs:
        for i in range(n):
            sim.set_real(f"unit::x[{i + 1}]", float(x[i]))
        sim.step()
        ys.append([sim.get_real(f"unit::y[{j + 1}]") for j in range(m)])
    sim.terminate()
    sim.free()
    return np.array(ys)


def run_libcosim(fmu, xs):
    """Outputs y after each step of the unit in libcosim (override manipulator, last-value observer)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=round(H * 1e9))  # nanoseconds
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="unit"))
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    refs = {
        (v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
        for v in execution.slave_variables(index)
    }
    n = xs.shape[1]
    x_refs = [refs[f"x[{i + 1}]"] for i in range(n)]
    y_refs = [refs[f"y[{j + 1}]"] for j in range(n)]
    ys = []
    for x in xs:
        manipulator.slave_real_values(index, x_refs, [float(v) for v in x])
        if not execution.step():
            raise RuntimeError("libcosim: step failed")
        ys.append(observer.last_real_values(index, y_refs))
    return np.array(ys)


IMPORTERS = {"ecos": run_ecos, "libcosim": run_libcosim}


def run_in_subprocess(importer, fmu, xs, timeout=300):
    """Run `importer` ("ecos" or "libcosim") on the FMI 2.0 unit `fmu` in a child process."""
    if importer not in IMPORTERS:
        raise HomeoError(f"importer {importer!r}: expected one of {sorted(IMPORTERS)}")
    from homeo.fmu.archive import inspect_fmu

    inspect_fmu(fmu)  # before the importer sees it: libcosim writes `..` entries outside its folder
    with tempfile.TemporaryDirectory(prefix="homeo-importer-") as tmp:
        inputs, outputs = Path(tmp) / "x.npy", Path(tmp) / "y.npy"
        np.save(inputs, xs)
        r = subprocess.run(
            [sys.executable, "-m", "homeo.fmu.importers", importer, str(fmu), str(inputs), str(outputs)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if r.returncode != 0 or not outputs.exists():
            last = (r.stderr.strip().splitlines() or [f"exit status {r.returncode}"])[-1]
            raise HomeoError(f"{importer} on {fmu}: failed ({last})")
        return np.load(outputs), r.stdout + r.stderr


def main(argv=None):
    """Child-process entry point: run one importer, save its outputs; one line on stderr on failure."""
    importer, fmu, inputs, outputs = (argv or sys.argv[1:])[:4]
    try:
        ys = IMPORTERS[importer](fmu, np.load(inputs))
    except HomeoError as e:
        sys.exit(f"error: {e}")
    np.save(outputs, ys)


if __name__ == "__main__":
    main()
