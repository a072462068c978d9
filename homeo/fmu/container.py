"""A container FMU: a controller unit packed inside another FMU by fmu-manipulation-toolbox's
`fmucontainer`, exposing the same ports — so it plugs into the master like the unit itself.

The container is an FMI 2.0 co-simulation unit whose own binary loads the embedded FMU and steps it.
`container_description` writes the description `fmucontainer` reads (a `;`-separated CSV with the
rules FMU, INPUT, OUTPUT): every port of the port convention — `x[1..n]`, `y[1..m]` and `r` if the
unit has it — is exposed under its own name. The container steps the embedded unit once per own
step of `step_size`; give it the master's control interval, so that one master step is one step of
the unit.
"""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from homeo.errors import HomeoError
from homeo.fmu.archive import inspect_fmu


def container_description(fmu_name, n_inputs, n_outputs, reward=False):
    """The CSV text of a container exposing x[1..n], y[1..m] (and r) of the unit file `fmu_name`."""
    rows = ["rule;from_fmu;from_port;to_fmu;to_port", f"FMU;{fmu_name};;;"]
    rows += [f"INPUT;;x[{i}];{fmu_name};x[{i}]" for i in range(1, n_inputs + 1)]
    if reward:
        rows.append(f"INPUT;;r;{fmu_name};r")
    rows += [f"OUTPUT;{fmu_name};y[{j}];;y[{j}]" for j in range(1, n_outputs + 1)]
    return "\n".join(rows) + "\n"


def _fmucontainer():
    exe = Path(sys.executable).with_name("fmucontainer")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "fmu_manipulation_toolbox.cli.fmucontainer"]


def make_container(fmu, out, step_size):
    """Pack the FMI 2.0 controller unit `fmu` into the container FMU `out` (a path ending in .fmu).

    Returns (path of the container, fmucontainer's log). Raises HomeoError naming the file when the
    unit is not an FMI 2.0 unit with the ports, or when fmucontainer reports an error.
    """
    fmu, out = Path(fmu), Path(out)
    info = inspect_fmu(fmu)
    if info.fmi_version != "2.0":
        raise HomeoError(
            f"{fmu}: FMI {info.fmi_version} unit; the container packs FMI 2.0 units "
            "(their ports are the scalars x[i], y[j])"
        )
    if out.suffix != ".fmu":
        raise HomeoError(f"{out}: expected a file name ending in .fmu")
    if not step_size > 0:
        raise HomeoError(f"container step size {step_size!r}: expected a positive number of seconds")
    with tempfile.TemporaryDirectory(prefix="homeo-container-") as tmp:
        tmp = Path(tmp)
        shutil.copy(fmu, tmp / "unit.fmu")
        (tmp / f"{out.stem}.csv").write_text(
            container_description("unit.fmu", info.n_inputs, info.n_outputs, info.r_ref is not None)
        )
        r = subprocess.run(
            _fmucontainer()
            + [
                "-container",
                f"{out.stem}.csv:{step_size!r}",
                "-fmu-directory",
                str(tmp),
                "-no-auto-input",
                "-no-auto-output",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        log = r.stdout + r.stderr
        errors = [line for line in log.splitlines() if "ERROR" in line]
        built = tmp / f"{out.stem}.fmu"
        if r.returncode != 0 or errors or not built.exists():
            raise HomeoError(
                f"fmucontainer on {fmu}: {errors[0].strip() if errors else f'exit status {r.returncode}'}"
            )
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(built, out)
    inspect_fmu(out)  # the container itself follows the port convention
    return out, log
