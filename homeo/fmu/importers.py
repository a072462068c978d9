"""Drive an FMI 2.0 controller unit in third-party importers: Ecos (ecospy) and the Open Simulation
Platform's libcosim (libcosimpy), with the loop order of docs/fmu_reference.md.

Both importers can kill the whole process on a file they cannot handle, so run them through
`run_in_subprocess`, which executes `python -m homeo.fmu.importers IMPORTER FMU INPUTS OUTPUTS`
and returns the outputs, or raises HomeoError with the importer's last words.
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from homeo.errors import HomeoError

H = 0.01


def run_ecos(fmu, xs):
    """Outputs y after each step of the unit in Ecos; xs is (steps, n)."""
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
    importer, fmu, inputs, outputs = (argv or sys.argv[1:])[:4]
    np.save(outputs, IMPORTERS[importer](fmu, np.load(inputs)))


if __name__ == "__main__":
    main()
