"""The Modelica Association's reference importer, fmusim (FMI 2.0 and 3.0), runs every homeo unit,
plant and the hexapod world FMU: 2 s at h = 0.02 with smooth inputs on every Float64 input, its
outputs equal FMPy's to the 16 digits it prints and its serialized FMU state at t = 2 equals FMPy's
byte for byte. FMPy is driven on fmusim's time grid, t_k = k·h and each step h_k = t_{k+1} − t_k
(so h_k differs from h in its last bits: the plants' drives and the hexapod's rewards, Δx / h_k,
see them). The hexapod FMU runs in fmusim with the host set-up of docs/fmu_reference.md
(LD_PRELOAD of libpython, PYTHONPATH with numpy and pybullet)."""

import csv
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from homeo.fmu.check import _Instance
from homeo.fmu.check import test_inputs as smooth_inputs
from sim.hexapod_fmu import host_environment
from tests.test_fmi_conformance import THIRD

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "fmus" / "dist"
FMUSIM = THIRD / "fmusim" / "fmusim"
H, STOP = 0.02, 2.0
STEPS = int(round(STOP / H))
UNITS = (
    "Homeokinetic", "Homeokinetic2", "HomeokineticLegs", "TripodPattern", "ActorCritic2",
    "CorrelationLearner", "LinearController", "CoupledPendulums", "LagPlant", "ServoLeg",
)  # fmt: skip
FLOATS = ("Real", "Float64")

pytestmark = pytest.mark.skipif(not FMUSIM.exists(), reason=f"no {FMUSIM}")


@pytest.fixture(scope="module")
def fmus(built_units, hexapod_fmu):
    from homeo.units.modelica_plant import build_shipped

    build_shipped()
    return {
        **{(n, v): DIST / f"fmi{v}" / f"{n}.fmu" for n in UNITS for v in (2, 3)},
        ("Hexapod", 2): hexapod_fmu,
    }


def float_inputs(md):
    return [v for v in md.modelVariables if v.causality == "input" and v.type in FLOATS]


def size(v):
    return int(np.prod(v.shape)) if getattr(v, "shape", None) else 1


def fmpy_run(fmu, md, us):
    """FMPy: the outputs after initialisation and after each step, and the serialized state at the end."""
    with tempfile.TemporaryDirectory() as tmp:
        zipfile.ZipFile(fmu).extractall(tmp)
        d = _Instance(tmp, md)
        try:
            rows = [d.outputs()]
            for k, u in enumerate(us):  # fmusim's grid: t_k = k·H, h_k = t_{k+1} − t_k
                if d.in_refs:
                    d.set_real(d.in_refs, u)
                d.do_step(k * H, (k + 1) * H - k * H)
                rows.append(d.outputs())
            state = d.get_state()
            raw = d.serialize_state(state)
            d.free_state(state)
        finally:
            d.close()
    return np.array(rows), raw


def fmusim_run(fmu, md, us, tmp):
    """fmusim with the same inputs: its output rows (t = 0 … STOP) and its final serialized state."""
    ins = float_inputs(md)
    header, cols, i = ["time"], [], 0
    for v in ins:
        header.append(v.name)
        cols.append(slice(i, i + size(v)))
        i += size(v)
    path = tmp / "in.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for k, u in enumerate(np.vstack([us, us[-1:]])):
            w.writerow([repr(k * H)] + [" ".join(repr(float(e)) for e in u[c]) for c in cols])
    out, state = tmp / "out.csv", tmp / "state.bin"
    cmd = [str(FMUSIM), "--interface-type", "cs", "--output-interval", str(H), "--stop-time", str(STOP),
           "--final-fmu-state-file", str(state), "--output-file", str(out)]  # fmt: skip
    if ins:
        cmd += ["--input-file", str(path)]
    env = host_environment() if md.modelName == "Hexapod" else None
    r = subprocess.run([*cmd, str(fmu)], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    with open(out) as f:
        table = list(csv.reader(f))
    names = [v.name for v in md.modelVariables if v.causality == "output" and v.type in FLOATS]
    index = [table[0].index(n) for n in names]
    rows = [np.concatenate([np.array(row[j].split(), dtype=float) for j in index]) for row in table[1:]]
    return np.array(rows), state.read_bytes()


@pytest.mark.parametrize(("name", "version"), [(n, v) for n in UNITS for v in (2, 3)] + [("Hexapod", 2)])
def test_fmusim_gives_fmpys_outputs_and_state(fmus, name, version, tmp_path):
    fmu = fmus[(name, version)]
    md = read_model_description(str(fmu))
    ins = float_inputs(md)
    low = [float(v.min) if v.min is not None else -np.inf for v in ins for _ in range(size(v))]
    high = [float(v.max) if v.max is not None else np.inf for v in ins for _ in range(size(v))]
    us = np.clip(smooth_inputs(sum(size(v) for v in ins), STEPS), low, high)
    expected, expected_state = fmpy_run(fmu, md, us)
    rows, state = fmusim_run(fmu, md, us, tmp_path)
    assert rows.shape == expected.shape
    assert np.max(np.abs(rows - expected)) <= 1e-15 * max(1.0, np.max(np.abs(expected)))
    if name != "LinearController":  # (its P and H start at 0: y = 0 whatever x)
        assert np.std(expected[1:], axis=0).max() > 1e-6  # the outputs move
    assert state == expected_state and len(state) > 100
