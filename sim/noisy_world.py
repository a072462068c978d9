"""A plant FMU wrapped with homeo's sensor noise (`fmus/noisy_world/`), so that an SSP file carries
a plant world's noise as the hexapod world FMU carries its own.

homeo's master adds N(0, σ²) to each sensor of a plant world, drawn from the root seed's first
spawned child; SSP has no noise element, and a separate noise unit would put one more step of
delay between plant and controller in a Jacobi master. `noisy_world(plant)` instead packs the plant
inside a pythonfmu FMU (`NoisyWorld`) with the same ports and parameters as the plant, plus
`sensor_noise` and `seed`, which adds the same noise at the same points. The host needs what the
hexapod FMU needs, and FMPy (docs/fmu_reference.md).
"""

from pathlib import Path

from homeo.errors import HomeoError
from sim.python_fmu import pack

ROOT = Path(__file__).resolve().parents[1]
NAME = "NoisyWorld"
SLAVE = ROOT / "fmus" / "noisy_world" / "homeo_noisy_world.py"
_KINDS = {"Real": float, "Integer": int, "Boolean": lambda s: str(s).lower() in ("true", "1")}


def variable_table(md):
    """The wrapper's variables from the plant's modelDescription (FMPy's, FMI 2.0): its Float64
    inputs and outputs, its parameters, then `sensor_noise` and `seed`."""
    table = []
    for v in md.modelVariables:
        if v.causality in ("input", "output") and v.type == "Real":
            row = {"name": v.name, "type": "Real", "causality": v.causality, "variability": "continuous",
                   "description": v.description or v.name}  # fmt: skip
            if v.causality == "input":
                row["start"] = float(v.start) if v.start is not None else 0.0
            table.append(row)
    for v in md.modelVariables:
        if v.causality == "parameter" and v.type in _KINDS:
            row = {"name": v.name, "type": v.type, "causality": "parameter", "variability": "fixed",
                   "description": v.description or v.name}  # fmt: skip
            if v.start is not None:
                row["start"] = _KINDS[v.type](v.start)
            for bound in ("min", "max"):
                if getattr(v, bound, None) is not None and v.type != "Boolean":
                    row[bound] = _KINDS[v.type](getattr(v, bound))
            table.append(row)
    if any(v["name"] in ("sensor_noise", "seed") for v in table):
        raise HomeoError(
            f"{md.modelName}: a parameter named sensor_noise or seed; the noisy wrapper adds its own"
        )
    table.append({"name": "sensor_noise", "type": "Real", "causality": "parameter", "variability": "fixed",
                  "start": 0.0, "min": 0.0, "description": "std of the Gaussian noise on each sensor"})  # fmt: skip
    table.append({"name": "seed", "type": "Integer", "causality": "parameter", "variability": "fixed",
                  "start": 0, "min": 0, "max": 2**31 - 1,
                  "description": "root seed of homeo run: the noise is its first spawned SeedSequence child"})  # fmt: skip
    return table


def noisy_world(plant):
    """The bytes of the NoisyWorld FMU around the FMI 2.0 plant FMU at `plant`."""
    from fmpy import read_model_description

    from homeo.fmu.build import _zip_bytes

    md = read_model_description(str(plant))
    if md.fmiVersion != "2.0":
        raise HomeoError(f"{plant}: the noisy wrapper takes an FMI 2.0 plant, not FMI {md.fmiVersion}")
    step = md.defaultExperiment.stepSize if md.defaultExperiment and md.defaultExperiment.stepSize else 0.02
    resources = {"homeo_noisy_world.py": SLAVE.read_bytes(), "plant.fmu": Path(plant).read_bytes()}
    description = f"{md.modelName} with Gaussian sensor noise seeded from homeo's root seed"
    files, _ = pack(NAME, description, variable_table(md), resources, "homeo_noisy_world", step=float(step))
    return _zip_bytes(files)
