"""homeo.fmu.instance.Instance, the one FMU instance class: the FMI calls of its life cycle in the
standard's order, each seen by the call logger; a refused call raises naming the function and the
instance is still freed; its FMU state equals FMPy's; a unit the master cannot instantiate is one
line naming the file and the unit."""

import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from homeo.fmu.check import test_inputs as fixed_inputs
from homeo.fmu.session import Session
from sim.units import FmuUnit

DIST = Path(__file__).resolve().parents[1] / "fmus" / "dist"


def unit(version):
    return DIST / f"fmi{version}" / "Homeokinetic2.fmu"


@pytest.mark.parametrize("version", [2, 3])
def test_every_call_of_the_life_cycle_passes_the_gate_in_the_standards_order(built_units, version):
    calls = []
    s = Session(unit(version), params={"eps_C": 0.2}, call_log=lambda f, status: calls.append((f, status)))
    s.step(np.array([0.1, -0.2]))
    s.close()
    f = f"fmi{version}"
    init = [f"{f}SetupExperiment"] if version == 2 else []
    set_real, get_real = (
        (f"{f}SetReal", f"{f}GetReal") if version == 2 else (f"{f}SetFloat64", f"{f}GetFloat64")
    )
    expected = [
        "fmi2Instantiate" if version == 2 else "fmi3InstantiateCoSimulation",
        *init,
        f"{f}EnterInitializationMode",
        set_real,
        f"{f}ExitInitializationMode",
    ]
    expected += [set_real, f"{f}DoStep", get_real, f"{f}Terminate", f"{f}FreeInstance"]
    assert [name for name, _ in calls] == expected
    assert all(status == 0 for _, status in calls)


@pytest.mark.parametrize("version", [2, 3])
def test_a_refused_call_names_the_function_and_the_instance_is_freed(built_units, version):
    calls = []
    with pytest.raises(FMICallException, match=f"fmi{version}Set(Real|Float64) failed with status 3"):
        Session(unit(version), params={"eps_C": -1.0}, call_log=lambda f, status: calls.append((f, status)))
    assert calls[-3][1] == 3  # the refused set, in initialization mode
    assert [name for name, _ in calls[-2:]] == [f"fmi{version}Terminate", f"fmi{version}FreeInstance"]


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_state_through_bytes_is_fmpys_and_restores_exactly(built_units, version):
    xs = fixed_inputs(2, 60)
    s = Session(unit(version))
    for x in xs[:30]:
        s.step(x)
    state = s.get_state()
    data = s.serialize_state(state)
    f = s.fmu
    theirs = f.getFMUstate() if version == 2 else f.getFMUState()
    same = f.serializeFMUstate(theirs) if version == 2 else f.serializeFMUState(theirs)
    assert data == same and len(data) > 100
    first = [s.step(x) for x in xs[30:]]
    s.free_state(state)
    restored = s.deserialize_state(data)
    s.set_state(restored)
    s.free_state(restored)
    s.k = 30
    again = [s.step(x) for x in xs[30:]]
    np.testing.assert_array_equal(first, again)
    s.close()


def test_integer_values_are_set_and_read_as_integers(built_units):
    s = Session(unit(2), params={"seed": 12345})
    assert s.get("seed") == 12345.0 and s.get("learning") == 1.0
    s.set("learning", 0)
    assert s.get("learning") == 0.0
    s.close()


def test_a_unit_that_refuses_instantiation_is_one_line_naming_file_and_unit(built_units, tmp_path):
    """A copy of the unit whose modelDescription carries another GUID: the unit's own refusal."""
    copy = tmp_path / "Other.fmu"
    with zipfile.ZipFile(unit(2)) as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                guid = text.split('guid="', 1)[1].split('"', 1)[0]
                data = text.replace(guid, "{00000000-1111-2222-3333-444444444444}").encode()
            dst.writestr(item, data)
    before = {p.name for p in Path(tempfile.gettempdir()).glob("homeo_controller_*")}
    with pytest.raises(HomeoError) as e:
        FmuUnit("controller", copy)
    line = str(e.value)
    assert line.count("\n") == 0 and line.startswith(f"{copy}: unit 'controller': instantiate refused: ")
    assert "wrong GUID/instantiationToken" in line, line
    after = {p.name for p in Path(tempfile.gettempdir()).glob("homeo_controller_*")}
    assert after <= before  # the extracted unit was removed
