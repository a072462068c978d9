"""A plant FMU with homeo's sensor noise, as an FMI 2.0 co-simulation slave (pythonfmu).

The plant (`resources/plant.fmu`) runs inside through FMPy. The ports are the plant's: its Float64
inputs (the motors) pass through; its Float64 outputs come out, the sensors (every one but a scalar
`r`) with Gaussian noise of std `sensor_noise` added — the noise homeo's master adds to a plant's
sensors, from the same stream: the root `seed`'s first spawned SeedSequence child, one draw per
sensor at the start and after every doStep. The plant's parameters are parameters here too. The FMU
state is the plant's serialized FMU state, the noise generator and every variable.
"""

import base64
import json
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {c.name: c for c in Fmi2Causality}
_VARIABILITY = {v.name: v for v in Fmi2Variability}
OWN = ("sensor_noise", "seed")


class NoisyWorld(Fmi2Slave):
    """The plant with noisy sensors: motors in, the plant's outputs (sensors + noise) out."""

    author = "homeo"
    description = "A plant FMU with Gaussian sensor noise seeded from homeo's root seed"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.table = json.loads((Path(self.resources) / "variables.json").read_text())
        self.values = {v["name"]: v.get("start", 0.0) for v in self.table}
        for v in self.table:
            self._register(v)
        self.plant = None
        self._dir = None

    def _register(self, v):
        name = v["name"]
        var = _TYPES[v["type"]](
            name,
            causality=_CAUSALITY[v["causality"]],
            variability=_VARIABILITY[v["variability"]],
            description=v.get("description"),
            getter=lambda: self.values[name],
            setter=lambda value: self.values.__setitem__(name, value),
        )
        self.register_variable(var, nested=False)

    def exit_initialization_mode(self):
        """Instantiate and initialise the plant with the parameters, seed the noise, the outputs."""
        path = Path(self.resources) / "plant.fmu"
        self._dir = tempfile.mkdtemp(prefix="homeo_noisy_world_")
        with zipfile.ZipFile(path) as z:
            z.extractall(self._dir)
        md = read_model_description(str(path))
        self.refs = {v.name: v for v in md.modelVariables}
        self.plant = FMU2Slave(
            guid=md.guid, unzipDirectory=self._dir, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="plant",
        )  # fmt: skip
        self.plant.instantiate()
        self.plant.setupExperiment(startTime=0.0)
        for v in self.table:
            if v["causality"] == "parameter" and v["name"] not in OWN:
                self._set(v, self.values[v["name"]])
        self.plant.enterInitializationMode()
        self.plant.exitInitializationMode()
        seed = np.random.SeedSequence(int(self.values["seed"]), spawn_key=(0,))
        self.rng = np.random.default_rng(seed)
        self._observe()

    def _set(self, v, value):
        ref = [self.refs[v["name"]].valueReference]
        if v["type"] == "Real":
            self.plant.setReal(ref, [float(value)])
        elif v["type"] == "Integer":
            self.plant.setInteger(ref, [int(value)])
        else:
            self.plant.setBoolean(ref, [bool(value)])

    def _observe(self):
        """The plant's outputs, its sensors with one noise draw each (in declaration order)."""
        outs = [v["name"] for v in self.table if v["causality"] == "output"]
        values = self.plant.getReal([self.refs[n].valueReference for n in outs])
        sensors = [i for i, n in enumerate(outs) if n != "r"]
        noise = self.rng.standard_normal(len(sensors)) * self.values["sensor_noise"]
        for name, value in zip(outs, values):
            self.values[name] = float(value)
        for i, n in zip(sensors, noise):
            self.values[outs[i]] = float(values[i] + n)

    def do_step(self, current_time, step_size):
        ins = [v["name"] for v in self.table if v["causality"] == "input"]
        self.plant.setReal([self.refs[n].valueReference for n in ins], [self.values[n] for n in ins])
        self.plant.doStep(currentCommunicationPoint=current_time, communicationStepSize=step_size)
        self._observe()
        return True

    def terminate(self):
        if self.plant is not None:
            self.plant.terminate()
            self.plant.freeInstance()
            self.plant = None
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    def _get_fmu_state(self):
        state = self.plant.getFMUstate()
        raw = bytes(self.plant.serializeFMUstate(state))
        self.plant.freeFMUstate(state)
        return {
            "plant": base64.b64encode(raw).decode(),
            "rng": self.rng.bit_generator.state,
            "values": dict(self.values),
        }

    def _set_fmu_state(self, state):
        s = self.plant.deSerializeFMUstate(base64.b64decode(state["plant"]))
        self.plant.setFMUstate(s)
        self.plant.freeFMUstate(s)
        self.rng.bit_generator.state = state["rng"]
        self.values.update(state["values"])
