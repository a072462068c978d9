"""A learned gait as an environment and an SSP file: the closed loop y = tanh(Hx) that the story
learns (sim.experiments.story.gait), with H the LinearController FMU's matrix parameters H[i,j]
(γ = 1), on the hexapod world FMU — the learned closed loop, ready for another master.

`gait_environment(H, …)` is the resolved environment (`homeo run` runs it as it is);
`export_gait(H, out, …)` writes it as an SSP file (sim.ssp) and the environment beside it.
"""

from pathlib import Path

import numpy as np

from homeo.errors import HomeoError


def gait_environment(H, seconds, seed, control_interval, robot, physics, noise, name="gait"):
    """The resolved environment of the closed loop y = tanh(Hx) (H: 12 × 12, rows motors) for
    `seconds`, on the hexapod of `robot` and `physics` (dicts of the schema's keys) with sensor
    noise `noise`, its noise seeded by the root `seed`."""
    from homeo.fmu.build import DIST
    from sim.config import validate

    H = np.asarray(H, dtype=float)
    if H.shape != (12, 12) or not np.all(np.isfinite(H)):
        raise HomeoError(f"gait: H must be a finite 12 × 12 matrix, got shape {H.shape}")
    parameters = {f"H[{i + 1},{j + 1}]": float(H[i, j]) for i in range(12) for j in range(12)}
    parameters["gamma"] = 1.0
    raw = {
        "name": name,
        "duration": float(seconds),
        "seed": int(seed),
        "control_interval": float(control_interval),
        "physics": dict(physics),
        "robot": {**robot, "sensor_noise": float(noise)},
        "output": {"gif": False, "plots": False},
        "units": {
            "controller": {
                "fmu": str(DIST / "fmi2" / "LinearController.fmu"),
                "role": "controller",
                "parameters": parameters,
            }
        },
    }
    return validate(raw, "gait", Path.cwd())


def export_gait(H, out, **environment):
    """Write the gait's SSP file `out` (and `out` with .toml: the environment); returns the notes
    of `sim.ssp.export_ssp`."""
    from sim.config import to_toml
    from sim.ssp import export_ssp

    config = gait_environment(H, **environment)
    notes = export_ssp(config, out, where="gait")
    Path(out).with_suffix(".toml").write_text(to_toml(config))
    return notes
