"""Building the units: validation by FMPy and fmu-manipulation-toolbox, reproducible and incremental
builds, sources that `fmpy compile` rebuilds, every FMI function exported, no mutable globals, and
the docs tables generated from the declarations."""

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.fmu import build as B
from homeo.fmu.check import check_all
from homeo.fmu.check import test_inputs as fixed_inputs
from homeo.fmu.docs import committed_tables, reference_tables
from homeo.fmu.session import Session
from homeo.fmu.variables import Unit, Variable
from homeo.units import all_units, homeokinetic

ALL = [B.DIST / f"fmi{v}" / f"{u.name}.fmu" for u in all_units() for v in (2, 3)]


pytestmark = pytest.mark.usefixtures("built_units")  # fmus/dist up to date (tests/conftest.py)


def test_every_unit_passes_fmpy_validate_fmutool_determinism_and_state_checks():
    verdicts = check_all(ALL)
    assert len(verdicts) == len(ALL) >= 6
    for v in verdicts:
        assert v.ok, v.line()
        assert {"fmpy validate", "fmutool -check", "state round trip (serialized too)"} <= set(v.passed), (
            v.line()
        )


def test_check_command_gives_one_line_per_unit_and_fails_a_broken_file(tmp_path):
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(broken, "w") as z, zipfile.ZipFile(ALL[0]) as good:
        for name in good.namelist():
            data = good.read(name)
            if name == "modelDescription.xml":
                data = data.replace(b'causality="output"', b'causality="outptu"')
            z.writestr(name, data)
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "fmu", "check", str(ALL[1]), str(broken)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = r.stdout.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 2, r.stdout + r.stderr
    assert lines[0].startswith("ok") and lines[1].startswith("FAILED") and "Broken.fmu" in lines[1]


def test_building_twice_gives_byte_identical_files(tmp_path):
    """A fresh build in another folder equals the build in fmus/dist byte for byte."""
    a = B.build_all(dist=tmp_path / "a", build=tmp_path / "sa", force=True)
    assert len(a) == len(ALL)
    for x, previous in zip(a, ALL):
        assert x.rebuilt and x.path.name == previous.name
        assert x.path.read_bytes() == previous.read_bytes(), x.path
    again = B.build_all(dist=tmp_path / "a", build=tmp_path / "sa")
    assert not any(r.rebuilt for r in again)  # incremental: nothing changed, nothing rebuilt
    with zipfile.ZipFile(a[0].path) as z:
        infos = z.infolist()
        assert [i.filename for i in infos] == sorted(i.filename for i in infos)
        assert {i.date_time for i in infos} == {(1980, 1, 1, 0, 0, 0)}


def test_token_is_a_hash_of_the_content():
    files, token = B.unit_contents(homeokinetic.declare("Homeokinetic2", 2, 2), 2)
    assert token in files["modelDescription.xml"] and token in files["sources/config.h"]
    _, same = B.unit_contents(homeokinetic.declare("Homeokinetic2", 2, 2), 2)
    _, other_size = B.unit_contents(homeokinetic.declare("Homeokinetic2", 3, 3), 2)
    _, other_version = B.unit_contents(homeokinetic.declare("Homeokinetic2", 2, 2), 3)
    assert token == same and len({token, other_size, other_version}) == 3
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-5[0-9a-f]{3}-[0-9a-f]{4}-[0-9a-f]{12}\}", token)


@pytest.mark.parametrize("version", [2, 3])
def test_source_only_copy_rebuilt_with_fmpy_compile_gives_the_same_outputs(version, tmp_path):
    original = B.DIST / f"fmi{version}" / "Homeokinetic.fmu"
    copy = tmp_path / "Homeokinetic.fmu"
    with zipfile.ZipFile(original) as src, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in src.namelist():
            if not name.startswith("binaries/"):
                dst.writestr(name, src.read(name))
    r = subprocess.run(
        [str(Path(sys.executable).with_name("fmpy")), "compile", str(copy)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    with zipfile.ZipFile(copy) as z:
        assert any(n.startswith("binaries/") for n in z.namelist())
    xs = fixed_inputs(12, 300)
    a, b = Session(original), Session(copy)
    ya, yb = np.array([a.step(x) for x in xs]), np.array([b.step(x) for x in xs])
    assert np.max(np.abs(ya - yb)) <= 1e-12
    assert np.max(np.abs(a.get("C") - b.get("C"))) <= 1e-12


def _declared_functions(version):
    header = (B.fmi_headers() / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);", header))


@pytest.mark.parametrize("version", [2, 3])
def test_every_fmi_function_of_the_version_is_exported(version, tmp_path):
    declared = _declared_functions(version)
    assert len(declared) > 40
    for unit in all_units():
        with zipfile.ZipFile(B.DIST / f"fmi{version}" / f"{unit.name}.fmu") as z:
            lib = tmp_path / f"{unit.name}.so"
            lib.write_bytes(z.read(f"binaries/{B.PLATFORMS[version][0]}/{unit.name}.so"))
        out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True).stdout
        exported = {line.split()[-1] for line in out.splitlines() if " T " in line}
        assert declared <= exported, sorted(declared - exported)
        assert exported <= declared, sorted(exported - declared)  # nothing else leaks out


def test_no_mutable_global_or_static_data(tmp_path):
    """Object files of every unit have no symbols in writable sections (.data, .bss, and
    .data.rel.local for pointers that could be changed): all state lives in the instance."""
    for unit in all_units():
        files, _ = B.unit_contents(unit, 3)
        src = tmp_path / unit.name
        src.mkdir()
        for name, text in files.items():
            if name.startswith("sources/"):
                (src / name[len("sources/") :]).write_text(text)
        for c in sorted(src.glob("*.c")):
            obj = c.with_suffix(".o")
            subprocess.run(
                ["gcc", "-std=c99", "-O2", "-c", f"-I{B.fmi_headers()}", "-I.", c.name, "-o", obj.name],
                cwd=src,
                check=True,
                capture_output=True,
            )
            table = subprocess.run(
                ["objdump", "-t", obj.name], cwd=src, capture_output=True, text=True
            ).stdout
            writable = (".data", ".bss", ".data.rel", ".data.rel.local", "*COM*")
            mutable = [ln for ln in table.splitlines() if " O " in ln and ln.split()[3] in writable]
            assert not mutable, f"{unit.name}/{c.name}: {mutable}"


def test_docs_tables_match_the_declarations():
    assert committed_tables() == reference_tables(), "run `homeo fmu docs` and commit docs/fmu_reference.md"


def test_unit_tables_cover_every_variable():
    tables = reference_tables()
    for unit in all_units():
        for v in unit.variables:
            assert f"| `{v.name}` |" in tables.split(f"### {unit.name}")[1]


def test_numpy_parameters_are_the_unit_parameters():
    from homeo.homeokinetic import PARAMS

    unit = homeokinetic.declare("Homeokinetic", 12, 12)
    params = [v for v in unit.variables if v.causality == "parameter"]
    assert [(v.name, v.start, v.low, v.high) for v in params] == [
        (p.name, p.default, p.low, p.high) for p in PARAMS
    ]


@pytest.mark.parametrize(
    "variable,message",
    [
        (Variable("y", "output", "discrete", "out", start=0.0), "calculated and take no start value"),
        (Variable("k", "parameter", "tunable", "rate"), "parameters need a start value"),
        (Variable("k", "parameter", "tunable", "rate", start=2.0, high=1.0), "start 2.0 outside"),
        (Variable("k", "parameter", "discrete", "rate", start=0.0), "parameters are fixed or tunable"),
        (Variable("a-b", "input", "continuous", "bad", start=0.0), "expected a unique C identifier"),
        (Variable("k", "input", "continuous", "", start=0.0), "expected a description"),
    ],
)
def test_bad_declarations_are_refused_naming_the_variable(variable, message):
    with pytest.raises(HomeoError, match=re.escape(message)):
        Unit("Bad", "bad", "a bad unit", (variable,))


def test_a_unit_without_outputs_gets_a_valid_fmi2_description(tmp_path):
    """An observer-only unit (no outputs) must still validate: no empty ModelStructure lists."""
    import dataclasses

    from fmpy import read_model_description

    from homeo.fmu.generate import model_description
    from homeo.units import correlation

    unit = correlation.declare()
    variables = tuple(
        dataclasses.replace(v, causality="local") if v.causality == "output" else v for v in unit.variables
    )
    silent = dataclasses.replace(unit, variables=variables)
    path = tmp_path / "modelDescription.xml"
    path.write_text(model_description(silent, 2, ["model.c"]))
    assert "<Outputs>" not in path.read_text()
    md = read_model_description(str(path), validate=True)
    assert not md.outputs
