"""The faulty test unit built with the project's own toolchain (declaration → generator → glue →
gcc → .fmu), for FMI 2.0 and 3.0: y = x with deliberate faults at chosen steps (see
faulty_model/model.c). Kept under tests/: it is not a unit the project ships."""

from pathlib import Path

from homeo.fmu.build import build_unit
from homeo.fmu.variables import Unit, Variable

MODEL = Path(__file__).parent / "faulty_model"  # absolute: the builder's fmus/<model> join keeps it


def declare(n=12):
    never = "-1 = never"
    variables = (
        Variable("x", "input", "continuous", "sensors", shape=(n,), start=0.0, equation="port convention"),
        Variable("y", "output", "continuous", "y = x", shape=(n,), equation="y = x"),
        Variable(
            "nan_step",
            "parameter",
            "tunable",
            f"step k at which y[nan_index] is NaN ({never})",
            start=-1.0,
            low=-1.0,
            high=1e9,
            equation=never,
        ),
        Variable(
            "nan_index",
            "parameter",
            "tunable",
            "1-based output index turned NaN",
            start=1.0,
            low=1.0,
            high=float(n),
            equation=never,
        ),
        Variable(
            "error_step",
            "parameter",
            "tunable",
            f"first step k at which doStep fails ({never})",
            start=-1.0,
            low=-1.0,
            high=1e9,
            equation=never,
        ),
        Variable(
            "growth",
            "parameter",
            "tunable",
            "w is multiplied by it every step",
            start=1.0,
            low=0.0,
            high=1e3,
            equation="w_k+1 = growth w_k",
        ),
        Variable(
            "w",
            "local",
            "continuous",
            "a 'learned' value that diverges when growth > 1",
            equation="w_k+1 = growth w_k",
        ),
    )
    return Unit(
        name="FaultyUnit",
        model=str(MODEL),
        description="test unit with deliberate faults",
        variables=variables,
        sizes={"n": n, "m": n},
    )


def build(folder, fmi_version):
    """Build FaultyUnit for FMI `fmi_version` (2 or 3) under `folder`; return the .fmu path."""
    folder = Path(folder)
    return build_unit(declare(), fmi_version, dist=folder / "dist", build=folder / "build").path
