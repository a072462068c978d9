"""FMPy's `simulate_fmu` steps a co-simulation FMU at `output_interval`, not `step_size`
(docs/fmu_reference.md): a learning unit then learns at another rate, and the learned C shows it."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from homeo.fmu.build import DIST

FMU = str(DIST / "fmi2" / "Homeokinetic2.fmu")
pytestmark = pytest.mark.usefixtures("built_units")


def run(**kw):
    steps = []

    def logger(message):
        if message.startswith("fmi2DoStep"):
            steps.append(float(message.split("communicationStepSize=")[1].split(",")[0]))

    t = np.arange(0.0, 1.02, 0.02)
    signal = np.array(
        list(zip(t, 0.3 * np.sin(7 * t), 0.3 * np.cos(5 * t))),
        dtype=[("time", float), ("x[1]", float), ("x[2]", float)],
    )
    result = simulate_fmu(FMU, stop_time=1.0, input=signal, fmi_call_logger=logger, output=["C[1,1]"], **kw)
    return {round(h, 12) for h in steps}, result["C[1,1]"][-1]  # FMPy forms h from its times


def test_step_size_alone_leaves_the_communication_step_at_the_default_experiment():
    steps, c_default = run(step_size=0.02)
    assert steps == {0.01}  # the unit's DefaultExperiment stepSize, not 0.02
    steps, c_02 = run(output_interval=0.02)
    assert steps == {0.02}
    assert abs(c_default - c_02) > 1e-3  # twice the updates per second: another learned C
