"""FMI conformance as a strict importer sees it, checked with tools homeo's authors did
not write: the Modelica Association's Reference FMUs through `homeo fmu check`, `homeo run` and the
archive checks; the FMI Compliance Checker on every homeo FMI 2.0 unit; a master that splits
communication steps; the standard's state machine (stop time, error state, FMI version names)."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from homeo.fmu.archive import inspect_fmu
from homeo.fmu.check import _Instance
from homeo.fmu.session import Session

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "fmus" / "dist"


def third_party():
    """The Modelica Association's Reference FMUs and Compliance Checker, used in place: HOMEO_THIRD_PARTY,
    else `../shared/third_party` beside the checkout, else the workplace's `/work/shared/third_party`
    (a clone made elsewhere, e.g. in /tmp, still finds them)."""
    for candidate in (
        os.environ.get("HOMEO_THIRD_PARTY"),
        ROOT.parent / "shared" / "third_party",
        "/work/shared/third_party",
    ):
        if candidate and Path(candidate).is_dir():
            return Path(candidate)
    return ROOT.parent / "shared" / "third_party"


THIRD = third_party()
REFERENCE = sorted((THIRD / "reference-fmus").glob("fmi*/*.fmu"))
CHECKER = THIRD / "fmi-compliance-checker" / "fmuCheck.linux64"
HOMEO = ROOT / ".venv" / "bin" / "homeo"
UNITS = (
    "Homeokinetic",
    "Homeokinetic2",
    "HomeokineticLegs",
    "TripodPattern",
    "ActorCritic2",
    "CorrelationLearner",
    "LinearController",
)
# Reference FMUs homeo refuses, and why (one precise reason each)
REFUSED = {"Clocks": "no <CoSimulation> element", "Roberts": "zip entry 'extra/' appears twice"}

needs_reference = pytest.mark.skipif(not REFERENCE, reason=f"no Reference FMUs in {THIRD}")


def homeo(*args):
    return subprocess.run([str(HOMEO), *map(str, args)], capture_output=True, text=True, timeout=600)


@needs_reference
def test_every_reference_fmu_gets_a_one_line_verdict():
    r = homeo("fmu", "check", *REFERENCE)
    lines = r.stdout.splitlines()
    assert len(lines) == len(REFERENCE) and "Traceback" not in r.stdout + r.stderr, r.stdout + r.stderr
    for path, line in zip(REFERENCE, lines):
        assert str(path) in line
        if path.stem in REFUSED:
            assert line.startswith("FAILED") and REFUSED[path.stem] in line, line
        else:  # StateSpace included: arrays sized by structural parameters
            assert line.startswith("ok ") and "lifecycle" in line and "determinism" in line, line
            assert "ports (the FMU does not claim the port convention" in line, line
    assert r.returncode == 1  # some failed


@needs_reference
def test_ports_are_checked_on_request_and_when_claimed():
    r = homeo("fmu", "check", "--ports", THIRD / "reference-fmus" / "fmi2" / "Dahlquist.fmu")
    assert r.stdout.startswith("FAILED") and "checked with --ports" in r.stdout and "inputs x[1]" in r.stdout
    r = homeo("fmu", "check", DIST / "fmi3" / "ActorCritic2.fmu", DIST / "fmi2" / "CorrelationLearner.fmu")
    assert (
        "ports (controller, 2 → 2, reward r)" in r.stdout and "ports (observer, 12 → 0, reward r)" in r.stdout
    )


@needs_reference
@pytest.mark.parametrize("name", ["fmi2/BouncingBall", "fmi3/StateSpace", "fmi3/Clocks", "fmi3/Roberts"])
def test_run_refuses_a_reference_fmu_clearly_and_writes_nothing(tmp_path, name):
    fmu = THIRD / "reference-fmus" / f"{name}.fmu"
    r = homeo("run", "--controller", fmu, "--out", tmp_path / "runs", "--duration", "0.1")
    assert r.returncode == 2 and r.stdout == "", r.stdout
    assert len(r.stderr.strip().splitlines()) == 1 and str(fmu) in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "runs").exists()


@needs_reference
def test_archive_checks_accept_the_reference_fmus_except_two():
    for path in REFERENCE:
        r = subprocess.run(
            [sys.executable, "-m", "homeo.fmu.archive", str(path)], capture_output=True, text=True
        )
        if path.stem in REFUSED:
            assert r.returncode == 2 and REFUSED[path.stem] in r.stdout + r.stderr
        else:
            assert r.returncode == 0, r.stdout + r.stderr


@needs_reference
def test_reward_port_is_found_by_declaration_not_by_name():
    """StateSpace's structural parameter r is no reward port; an r input of another type is refused."""
    info = inspect_fmu(THIRD / "reference-fmus" / "fmi3" / "StateSpace.fmu", require_ports=False)
    assert info.r_ref is None and not any(p.startswith("r ") for p in info.port_problems)
    assert inspect_fmu(DIST / "fmi2" / "ActorCritic2.fmu").r_ref is not None


# ---- the FMI Compliance Checker ------------------------------------------------------------------


def _checker_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.skipif(not CHECKER.exists(), reason=f"no {CHECKER}")
@pytest.mark.parametrize("name", UNITS)
def test_compliance_checker_finds_nothing_and_agrees_with_fmpy(tmp_path, name):
    fmu = DIST / "fmi2" / f"{name}.fmu"
    out = tmp_path / "out.csv"
    r = subprocess.run(
        [str(CHECKER), "-h", "0.01", "-s", "2", "-o", str(out), str(fmu)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    report = r.stdout + r.stderr
    assert "0 Warning(s)" in report and "0 Error(s)" in report and "0 warning(s) and error(s)" in report, (
        report
    )
    header, rows = _checker_rows(out)
    md = read_model_description(str(fmu))
    d = _Instance(str(Session(fmu).unzipdir), md)  # FMPy's calls, the default inputs, as the checker
    ours = np.array([d.outputs()] + [d.step() for _ in range(200)])
    d.close()
    names = [v.name for v in md.modelVariables if v.causality == "output"]
    theirs = rows[:, [header.index(n) for n in names]]
    assert theirs.shape == ours.shape
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9)  # the checker accumulates time


# ---- a master that splits communication steps ---------------------------------------------------


def _drive(fmu, plan, params=None):
    """doSteps of the sizes in `plan` from t = 0, inputs x_j held over the j-th pair of the plan's
    coarse steps; returns {end time (rounded): outputs}, or the refusal message."""
    s = Session(fmu, params=params)
    n = s.n_x
    t, out = 0.0, {}
    try:
        for h in plan:
            if n:
                s.set("x", 0.4 * np.sin(0.3 * int(t / 0.02 + 1e-9) + np.arange(n)))
            s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            if s.n_y:
                out[round(t, 9)] = s.get("y")
    except FMICallException:
        return s.messages[-1][2]
    finally:
        s.close() if not s.messages or s.messages[-1][0] != 3 else s.fmu.freeInstance()
    return out


SPLIT = {  # per unit: its step parameters for the test, and what a split master gets (docs/fmu_reference.md)
    "Homeokinetic": ({}, "refused"),
    "Homeokinetic2": ({}, "refused"),
    "HomeokineticLegs": ({}, "refused"),
    "CorrelationLearner": ({}, "refused"),
    "TripodPattern": ({"dt": 0.01}, "same"),
    "ActorCritic2": ({"dt": 0.01}, "same"),
    "LinearController": ({"P": np.eye(12), "gamma": 0.0}, "same"),
}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", sorted(SPLIT))
def test_a_master_that_splits_steps_gets_the_declared_refusal_or_the_same_result(name, version):
    params, expected = SPLIT[name]
    fmu = DIST / f"fmi{version}" / f"{name}.fmu"
    split = [0.02, 0.01, 0.01] * 20  # h and h/2 alternating, as a master splitting at input events
    fine = [0.01] * 80
    a = _drive(fmu, split, params)
    if expected == "refused":
        assert isinstance(a, str) and "expected a whole multiple of the model step" in a, a
        assert f"fmi{version}DoStep" in a and "h = 0.01" in a and "= 0.02" in a
        return
    b = _drive(fmu, fine, params)
    common = sorted(set(a) & set(b))
    assert len(common) == len(split)  # every end of a split master's step
    for t in common:
        np.testing.assert_array_equal(a[t], b[t])


# ---- the standard's state machine ----------------------------------------------------------------


@pytest.mark.parametrize("version", [2, 3])
def test_stop_time_is_honoured(version, tmp_path):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from homeo.fmu.access import fmi2_callbacks, fmi3_logger

    fmu = DIST / f"fmi{version}" / "Homeokinetic2.fmu"
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu), str(tmp_path / "unit"))
    messages = []
    log = lambda status, category, text: messages.append(text)  # noqa: E731
    ident = md.coSimulation.modelIdentifier
    if version == 2:
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName="u")
        callbacks = fmi2_callbacks(log)
        f.instantiate(callbacks=callbacks)
        f.setupExperiment(startTime=0.0, stopTime=0.05)
        f.enterInitializationMode()
    else:
        f = FMU3Slave(
            guid=md.instantiationToken, unzipDirectory=unzip, modelIdentifier=ident, instanceName="u"
        )
        f.instantiate(logMessage=fmi3_logger(log))
        f.enterInitializationMode(startTime=0.0, stopTime=0.05)
    f.exitInitializationMode()
    for k in range(5):
        f.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
    with pytest.raises(FMICallException):
        f.doStep(currentCommunicationPoint=0.05, communicationStepSize=0.01)
    assert f"fmi{version}DoStep" in messages[-1] and "ends after the stop time 0.05" in messages[-1]
    with pytest.raises(FMICallException):  # the error state: every call refused, naming the first error
        f.terminate()
    assert "not allowed in the error state" in messages[-1] and "stop time" in messages[-1]
    f.reset()  # the way out the standard gives
    f.freeInstance()


def test_messages_name_the_function_of_the_fmi_version_in_use():
    s = Session(DIST / "fmi2" / "Homeokinetic2.fmu")
    with pytest.raises(FMICallException):
        s.fmu.deSerializeFMUstate(b"not a state")
    assert s.messages[-1][2].startswith("fmi2DeSerializeFMUstate: ")
    s3 = Session(DIST / "fmi3" / "Homeokinetic2.fmu")
    with pytest.raises(FMICallException):
        s3.fmu.deserializeFMUState(b"not a state")
    assert s3.messages[-1][2].startswith("fmi3DeserializeFMUState: ")


def test_intermediate_variable_requests_are_ignored():
    import ctypes

    from homeo.fmu.access import fmi3_logger

    fmu = DIST / "fmi3" / "Homeokinetic2.fmu"
    md = read_model_description(str(fmu))
    s = Session(fmu)
    lib = s.fmu.dll
    messages = []
    types = s.fmu._functions["fmi3InstantiateCoSimulation"].argtypes
    logger = types[10](fmi3_logger(lambda st, cat, text: messages.append(text)))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
    vrs = (ctypes.c_uint32 * 2)(1, 2)
    c = lib.fmi3InstantiateCoSimulation(
        b"u",
        md.instantiationToken.encode(),
        b"",
        False,
        False,
        False,
        False,
        vrs,
        ctypes.c_size_t(2),
        None,
        logger,
        types[11](),
    )
    assert c, messages
    assert any("2 intermediate variables requested; ignored" in m for m in messages)
    lib.fmi3FreeInstance(ctypes.c_void_p(c))
    s.close()


@pytest.mark.parametrize("version", [2, 3])
def test_units_and_unit_definitions_are_declared(version):
    md = read_model_description(str(DIST / f"fmi{version}" / "TripodPattern.fmu"))
    units = {u.name for u in md.unitDefinitions}
    assert {"Hz", "s", "rad"} <= units
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["frequency"].unit == "Hz" and by_name["dt"].unit == "s" and by_name["phase"].unit == "rad"


@pytest.mark.parametrize("name", ["ActorCritic2", "CorrelationLearner"])
def test_fmpy_simulate_fmu_cannot_drive_mixed_scalar_and_array_inputs(name):
    """FMPy's limitation documented in docs/fmu_reference.md: its Input class stacks every Float64
    input signal into one table. If this starts passing, FMPy was fixed: update the docs."""
    import fmpy

    fmu = DIST / "fmi3" / f"{name}.fmu"
    md = read_model_description(str(fmu))
    ins = [v for v in md.modelVariables if v.causality == "input"]
    dtype = [("time", float)] + [(v.name, float, v.shape) if v.shape else (v.name, float) for v in ins]
    signal = np.zeros(3, dtype=dtype)
    signal["time"] = [0.0, 0.01, 0.02]
    with pytest.raises(ValueError, match="all input arrays must have the same shape"):
        fmpy.simulate_fmu(str(fmu), stop_time=0.02, output_interval=0.01, input=signal)
    fmpy.simulate_fmu(str(fmu), stop_time=0.02, output_interval=0.01)  # without inputs it runs
