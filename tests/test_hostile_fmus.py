"""Hostile input to the FMU archive checks and the Modelica build: every case is refused in one line
(exit status, a single line, no traceback), and nothing is written outside the folders given.

The hostile FMUs are real units (fmus/dist: Homeokinetic, FMI 2.0 and 3.0) with their zip rewritten:
an entry added under a second name for one path, a file where a folder is, names the file system
refuses, numbers that `str.isdigit` accepts but are no ASCII digits, an array of 10¹² elements, a
DOCTYPE hidden by another encoding. The Modelica cases build one small plant (LagPlant) beside a file
that crashes rumoca, and refuse the rest before any C is compiled.
"""

import os
import re
import subprocess
import sys
import zipfile
import zlib
from pathlib import Path

import pytest

from homeo.errors import HomeoError
from homeo.fmu import archive
from homeo.fmu.archive import inspect_fmu, safe_extract

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
FMI2 = ROOT / "fmus/dist/fmi2/Homeokinetic.fmu"
FMI3 = ROOT / "fmus/dist/fmi3/Homeokinetic.fmu"
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}


# ---------------------------------------------------------------------------------------------
# Rewriting a real unit
# ---------------------------------------------------------------------------------------------


def entries_of(fmu):
    """[(name, bytes)] of the zip `fmu`, in its order."""
    with zipfile.ZipFile(fmu) as z:
        return [(i.filename, z.read(i)) for i in z.infolist()]


def write_zip(path, entries):
    """A zip at `path` holding `entries` [(name, bytes)] exactly as given (duplicates included)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    return path


def description(entries):
    return dict(entries)["modelDescription.xml"].decode()


def with_description(entries, text, encoding="utf-8"):
    return [(n, text.encode(encoding) if n == "modelDescription.xml" else d) for n, d in entries]


DOCTYPE_MD = (
    '<?xml version="1.0"?><!DOCTYPE m [<!ENTITY e "entity">]>'
    '<fmiModelDescription fmiVersion="2.0" modelName="&e;" guid="{x}"><CoSimulation modelIdentifier='
    '"Homeokinetic"/><ModelVariables/></fmiModelDescription>'
)


def hostile_fmi2():
    """name -> (entries, words the refusal must contain), built from the FMI 2.0 unit."""
    good = entries_of(FMI2)
    md = description(good)
    first_vr = re.search(r'valueReference="(\d+)"', md)
    source = next(n for n, _ in good if n.startswith("sources/"))
    rest = source[len("sources/") :]
    binary = next(n for n, _ in good if n.startswith("binaries/"))
    return {
        "dot_slash_beside_description": (
            [*good, ("./modelDescription.xml", DOCTYPE_MD.encode())],
            ["'./modelDescription.xml' is the same path as 'modelDescription.xml'"],
        ),
        "dot_slash_before_description": (
            [("./modelDescription.xml", DOCTYPE_MD.encode()), *good],
            ["'modelDescription.xml' is the same path as './modelDescription.xml'"],
        ),
        "double_slash": ([*good, (f"sources//{rest}", b"int hostile;\n")], ["is the same path as", source]),
        "backslash": ([*good, (f"sources\\{rest}", b"int hostile;\n")], ["is the same path as", source]),
        "file_where_a_folder_is": (
            [*good, ("sources", b"a file named like the folder")],
            ["'sources' is a file", "puts files inside it"],
        ),
        "dot_entry": ([*good, (".", b"x")], ["zip entry '.' names no file", "refused"]),
        "dot_slash_dir_entry": ([*good, ("./", b"")], ["zip entry './' names no file"]),
        "binary_is_a_folder": (
            [(n, d) for n, d in good if not n.startswith("binaries/")] + [(f"{binary}/", b"")],
            [f"no binary for this platform (expected {binary};"],
        ),
        "absolute_name": ([*good, ("/tmp/homeo_hostile_absolute", b"x")], ["is an absolute path"]),
        "name_component_of_300_bytes": (
            [*good, ("resources/" + "n" * 300, b"x")],
            ["300-byte name component (at most 255 bytes)"],
        ),
        "name_of_2000_bytes": (
            [*good, ("resources/" + "/".join(["d" * 200] * 10), b"x")],
            ["is longer than 1024 bytes"],
        ),
        "value_reference_superscript_two": (
            with_description(good, md.replace(first_vr[0], 'valueReference="²"', 1)),
            ["has valueReference '²'", "ASCII digits"],
        ),
        "value_reference_above_32_bits": (
            with_description(good, md.replace(first_vr[0], 'valueReference="4294967296"', 1)),
            ["has valueReference '4294967296'", "at most 4294967295"],
        ),
        "value_reference_with_a_sign": (
            with_description(good, md.replace(first_vr[0], 'valueReference="+1"', 1)),
            ["has valueReference '+1'"],
        ),
        "doctype_in_utf16": (
            with_description(
                good, DOCTYPE_MD.replace('version="1.0"', 'version="1.0" encoding="UTF-16"'), "utf-16"
            ),
            ["declares a DOCTYPE/ENTITY"],
        ),
    }


def hostile_fmi3():
    """The same for the FMI 3.0 unit: array dimensions and value references."""
    good = entries_of(FMI3)
    md = description(good)
    dim = '<Dimension start="12"/>'
    assert dim in md
    structural = (
        '<UInt64 name="n" valueReference="900" causality="structuralParameter" variability="fixed" '
        'start="{}"/>'
    )
    y_elem = '<Float64 name="y" valueReference="2"'
    return {
        "dimension_of_10_to_the_12": (
            with_description(good, md.replace(dim, '<Dimension start="1000000000000"/>', 1)),
            ["<Dimension> of 'x' has start '1000000000000'", "at most 33554432"],
        ),
        "dimension_arabic_indic_digits": (
            with_description(good, md.replace(dim, '<Dimension start="١٢"/>', 1)),
            ["<Dimension> of 'x' has start '١٢'"],
        ),
        "structural_parameter_of_10_to_the_12": (
            with_description(
                good,
                md.replace(y_elem, structural.format(10**12) + y_elem, 1).replace(
                    dim, '<Dimension valueReference="900"/>', 1
                ),
            ),
            ["a structural parameter with start '1000000000000'"],
        ),
        "dimensions_multiplying_beyond_the_limit": (
            with_description(good, md.replace(dim, '<Dimension start="65536"/>' * 2, 1)),
            ["(65536 x 65536)", "expected at most 33554432"],
        ),
        "value_reference_fullwidth_digit": (
            with_description(good, md.replace('valueReference="1"', 'valueReference="１"', 1)),
            ["has valueReference '１'"],
        ),
    }


HOSTILE = {
    **{f"fmi2_{k}": v for k, v in hostile_fmi2().items()},
    **{f"fmi3_{k}": v for k, v in hostile_fmi3().items()},
}


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """The hostile FMU files, name -> path."""
    folder = tmp_path_factory.mktemp("hostile")
    return {name: write_zip(folder / f"{name}.fmu", entries) for name, (entries, _) in HOSTILE.items()}


def single_line(text):
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text, text
    return lines[0]


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_the_archive_check_refuses_in_one_line(hostile, case, tmp_path):
    fmu = hostile[case]
    r = subprocess.run(
        [PYTHON, "-m", "homeo.fmu.archive", str(fmu)], capture_output=True, text=True, env=ENV, cwd=tmp_path
    )
    assert r.returncode == 2 and r.stdout == "", (r.returncode, r.stdout, r.stderr)
    line = single_line(r.stderr)
    assert line.startswith(f"{fmu}: "), line
    for words in HOSTILE[case][1]:
        assert words in line, line
    assert list(tmp_path.iterdir()) == []  # the check writes nothing
    # and nothing is extracted from it either
    with pytest.raises(HomeoError):
        safe_extract(fmu, tmp_path / "out")
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").rglob("*")) == []


def test_fmu_check_refuses_every_hostile_file_in_one_line_each(hostile, tmp_path):
    """`homeo fmu check` on all of them at once: one FAILED verdict line per file (on stdout, as
    every verdict), exit status 1, nothing on stderr."""
    names = sorted(hostile)
    r = subprocess.run(
        [PYTHON, "-m", "sim.cli", "fmu", "check", *(str(hostile[n]) for n in names)],
        capture_output=True,
        text=True,
        env={**ENV, "TMPDIR": str(tmp_path)},
        cwd=tmp_path,
        timeout=300,
    )
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert r.stderr == "" and "Traceback" not in r.stdout
    lines = r.stdout.splitlines()
    assert len(lines) == len(names), r.stdout
    for name, line in zip(names, lines):
        assert line.startswith(f"FAILED {hostile[name]}: "), line
        for words in HOSTILE[name][1]:
            assert words in line, line
    assert list(tmp_path.iterdir()) == []  # its extraction folders are gone


def test_the_real_units_still_pass(tmp_path):
    """The checks refuse what they should, not the units themselves."""
    for fmu in (FMI2, FMI3):
        info = safe_extract(fmu, tmp_path / fmu.parent.name)
        assert info.description_sha256 and info.n_inputs == 12


def test_an_extracted_description_that_differs_from_the_checked_one_is_refused(tmp_path, monkeypatch):
    """Another writer changes the FMU in place between the check and the extraction, keeping every
    length and the CRC-32 (four bytes in an XML comment chosen so that it does not change): zipfile
    finds nothing wrong, the sha256 of the extracted modelDescription.xml does."""
    md = description(entries_of(FMI2))
    marker = "<!-- padding: ABCD -->"
    checked = md.replace("<ModelVariables>", marker + "<ModelVariables>", 1).encode()
    swapped = checked.replace(b'modelName="Homeokinetic"', b'modelName="HomeokinetiX"', 1)
    swapped = forge_crc(swapped, swapped.index(b"ABCD"), zlib.crc32(checked))
    assert len(swapped) == len(checked) and zlib.crc32(swapped) == zlib.crc32(checked) and swapped != checked
    fmu = tmp_path / "u.fmu"
    entries = [(n, checked if n == "modelDescription.xml" else d) for n, d in entries_of(FMI2)]
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_STORED) as z:  # stored: the bytes lie in the file as they are
        for name, data in entries:
            z.writestr(name, data)
    offset = fmu.read_bytes().index(checked)
    real = archive._first_bad_member

    def then_tamper(zf):
        with open(fmu, "r+b") as f:  # in place: the open handle of the check sees the change
            f.seek(offset)
            f.write(swapped)
        return real(zf)

    monkeypatch.setattr(archive, "_first_bad_member", then_tamper)
    with pytest.raises(HomeoError) as e:
        safe_extract(fmu, tmp_path / "out")
    assert "\n" not in str(e.value) and str(fmu) in str(e.value)
    assert "the extracted modelDescription.xml" in str(e.value) and "is not the one checked" in str(e.value)


def forge_crc(data, at, target):
    """`data` with the 4 bytes at `at` replaced so that its CRC-32 is `target` (CRC-32 is affine
    over GF(2): solve for the 32 bits)."""
    data = bytearray(data)
    data[at : at + 4] = bytes(4)
    base = zlib.crc32(bytes(data))
    columns = []
    for bit in range(32):
        probe = bytearray(data)
        probe[at + bit // 8] ^= 1 << (bit % 8)
        columns.append(zlib.crc32(bytes(probe)) ^ base)
    # Gaussian elimination on rows (column value, chosen bits)
    rows = [(columns[b], 1 << b) for b in range(32)]
    want, chosen = base ^ target, 0
    basis = []
    for value, bits in rows:
        for bv, bb in basis:
            if value ^ bv < value:
                value, bits = value ^ bv, bits ^ bb
        if value:
            basis.append((value, bits))
            basis.sort(reverse=True)
    for bv, bb in basis:
        if want ^ bv < want:
            want, chosen = want ^ bv, chosen ^ bb
    assert want == 0
    for bit in range(32):
        if chosen >> bit & 1:
            data[at + bit // 8] ^= 1 << (bit % 8)
    return bytes(data)


# ---------------------------------------------------------------------------------------------
# Integer parameters beyond the C type
# ---------------------------------------------------------------------------------------------


def without_seed_max(fmu, folder):
    """The unit `fmu` with the `max` of its Integer parameter `seed` removed (a unit that declares
    no range, as many foreign units do): only the C type bounds it then."""
    entries = entries_of(fmu)
    md = description(entries)
    at = md.index('name="seed"')
    end = md.index("/>", at)
    md = md[:at] + md[at:end].replace(' max="2147483647"', "") + md[end:]
    return write_zip(folder / f"{fmu.parent.name}_seed.fmu", with_description(entries, md))


def test_an_integer_parameter_beyond_a_c_int_is_refused_by_homeo_run(tmp_path):
    fmu = without_seed_max(FMI2, tmp_path)
    env_file = tmp_path / "environment.toml"
    env_file.write_text(
        f'name = "hostile"\nduration = 0.1\n[physics]\nsettle_time = 0.1\n[output]\nplots = false\n'
        f'gif = false\n[units.controller]\nfmu = "{fmu}"\n'
    )
    (tmp_path / "tmp").mkdir()
    r = subprocess.run(
        [PYTHON, "-m", "sim.cli", "run", str(env_file), "--out", str(tmp_path / "runs")]
        + ["--set", "units.controller.parameters.seed=99999999999"],
        capture_output=True,
        text=True,
        env={**ENV, "TMPDIR": str(tmp_path / "tmp")},
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("writing ")]
    line = single_line("\n".join(lines))
    assert "units.controller.parameters.seed: 99999999999 is outside the range" in line, line
    assert "[-2147483648, 2147483647]" in line, line
    assert list((tmp_path / "tmp").iterdir()) == []


@pytest.mark.parametrize("fmu", [FMI2, FMI3], ids=["fmi2", "fmi3"])
def test_an_integer_parameter_at_the_c_int_bounds_passes_and_one_beyond_does_not(tmp_path, fmu):
    from sim.units import FmuUnit

    path = without_seed_max(fmu, tmp_path)
    unit = FmuUnit("controller", path, parameters={"seed": 2**31 - 1})
    try:
        assert unit.parameters["seed"] == 2**31 - 1
    finally:
        unit.close()
    for value in (2**31, -(2**31) - 1, 99999999999):
        with pytest.raises(HomeoError) as e:
            FmuUnit("controller", path, parameters={"seed": value})
        assert "\n" not in str(e.value) and f"seed: {value} is outside the range" in str(e.value)


def test_a_plant_worlds_integer_parameter_beyond_a_c_int_is_refused(tmp_path):
    """The plant world checks its parameters with the same function: a plant FMU (LagPlant) given an
    Integer parameter without a range."""
    from sim.world import PlantWorld

    entries = entries_of(ROOT / "fmus/dist/fmi2/LagPlant.fmu")
    extra = (
        '<ScalarVariable name="n" valueReference="999" causality="parameter" variability="fixed">'
        '<Integer start="1"/></ScalarVariable>\n  </ModelVariables>'
    )
    md = description(entries).replace("</ModelVariables>", extra, 1)
    path = write_zip(tmp_path / "LagPlant.fmu", with_description(entries, md))
    with pytest.raises(HomeoError) as e:
        PlantWorld(path, parameters={"n": 99999999999})
    assert "\n" not in str(e.value)
    assert "world.parameters.n: 99999999999 is outside the range of the unit's Integer variable" in str(
        e.value
    )


def test_integer_ranges_follow_the_fmi_types():
    from homeo.fmu.access import check_integer, integer_range

    assert integer_range("Integer", False) == (-(2**31), 2**31 - 1)
    assert integer_range("Enumeration", False) == (-(2**31), 2**31 - 1)  # fmi2Integer
    assert integer_range("Enumeration", True) == (-(2**63), 2**63 - 1)  # fmi3Int64
    assert integer_range("UInt8", True) == (0, 255) and integer_range("UInt64", True) == (0, 2**64 - 1)
    assert integer_range("Float64", True) is None and check_integer("p", 1e300, "Real", False) == 1e300
    with pytest.raises(HomeoError, match=r"^p: 256 is outside the range of the unit's UInt8 .*\[0, 255\]$"):
        check_integer("p", 256, "UInt8", True)


# ---------------------------------------------------------------------------------------------
# Modelica builds isolated from the folder
# ---------------------------------------------------------------------------------------------

PLANTS = ROOT / "fmus/plants"
DEEP = (
    "model Deep\n  parameter Real a = {};\n  Real x(start = 0);\nequation\n  der(x) = a;\nend Deep;\n".format(
        "(" * 20000 + "1" + ")" * 20000
    )
)
WITH = "model {name}\n  parameter {kind} p{value};\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend {name};\n"


def snapshot(folder):
    """{relative path: (size, mtime)} of everything below `folder` (empty if it does not exist)."""
    folder = Path(folder)
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): (p.lstat().st_size, p.lstat().st_mtime_ns) for p in folder.rglob("*")}


def build(tmp_path, mo, *extra, env_extra=None):
    """`homeo fmu build --modelica mo --out tmp_path/out` from an empty working folder, with a
    private TMPDIR; returns the completed process."""
    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir(exist_ok=True)
    tmp.mkdir(exist_ok=True)
    return subprocess.run(
        [
            PYTHON,
            "-m",
            "sim.cli",
            "fmu",
            "build",
            "--modelica",
            str(mo),
            "--out",
            str(tmp_path / "out"),
            *extra,
        ],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**ENV, "TMPDIR": str(tmp), **(env_extra or {})},
        timeout=300,
    )


def fmus_build():
    """snapshot() of homeo's own build folder, fmus/build, but its cstep/ (the master's compiled
    step, compiled on first use by any run: another pytest-xdist worker may be compiling it now)."""
    return {p: s for p, s in snapshot(ROOT / "fmus/build").items() if p.split("/")[0] != "cstep"}


def test_a_build_reads_only_the_named_file_and_writes_only_into_out(tmp_path, built_units, hexapod_fmu):
    """LagPlant.mo beside Deep.mo (which crashes rumoca when read) and MODELICAPATH pointing at that
    folder too: the build succeeds, every file it writes is below --out (the stamps too). (The
    fixtures bring the stamps of homeo's units in fmus/build up to date first: no other worker
    writes them during the build.)"""
    project = tmp_path / "project"
    project.mkdir()
    (project / "LagPlant.mo").write_text((PLANTS / "LagPlant.mo").read_text())
    (project / "Deep.mo").write_text(DEEP)
    before = {"project": snapshot(project), "fmus": fmus_build()}
    r = build(tmp_path, project / "LagPlant.mo", env_extra={"MODELICAPATH": str(project)})
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert {"project": snapshot(project), "fmus": fmus_build()} == before
    assert snapshot(tmp_path / "cwd") == {} and snapshot(tmp_path / "tmp") == {}
    written = sorted(p for p in snapshot(tmp_path / "out") if not (tmp_path / "out" / p).is_dir())
    assert written == [
        ".build/fmi2/LagPlant.stamp",
        ".build/fmi3/LagPlant.stamp",
        "fmi2/LagPlant.fmu",
        "fmi3/LagPlant.fmu",
    ]
    assert inspect_fmu(tmp_path / "out/fmi2/LagPlant.fmu", require_ports=False).variables["x2"][1] == "output"


def _deep(folder):
    (folder / "Deep.mo").write_text(DEEP)
    return folder / "Deep.mo"


def _typed(kind, value):
    def make(folder):
        name = f"With{kind}"
        (folder / f"{name}.mo").write_text(WITH.format(name=name, kind=kind, value=value))
        return folder / f"{name}.mo"

    return make


def _pendulums(folder):
    (folder / "CoupledPendulums.mo").write_text((PLANTS / "CoupledPendulums.mo").read_text())
    return folder / "CoupledPendulums.mo"


def _fifo(folder):
    os.mkfifo(folder / "Pipe.mo")
    return folder / "Pipe.mo"


def _latin1(folder):
    (folder / "Latin.mo").write_bytes(
        WITH.format(name="Latin", kind="Real", value=' = 1 "d\xe9j\xe0"').encode("latin-1")
    )
    return folder / "Latin.mo"


MODELICA = {
    "nested_parentheses_crash_rumoca": (
        _deep,
        (),
        ["Deep.mo: rumoca crashed (SIGSEGV) compiling model Deep"],
    ),
    "string_parameter": (_typed("String", ' = "a"'), (), ["parameter 'p' is a String; expected Real"]),
    "boolean_parameter": (_typed("Boolean", " = true"), (), ["parameter 'p' is a Boolean; expected Real"]),
    "array_size_of_a_million": (
        _pendulums,
        ("--set", "N=1000000"),
        ["--set N=1000000: Integer parameters (array sizes) are at most 256"],
    ),
    "array_size_not_whole": (_pendulums, ("--set", "N=2.5"), ["--set N=2.5: N is an Integer parameter"]),
    "parameter_not_finite": (_pendulums, ("--set", "k=nan"), ["--set k=nan: expected a finite number"]),
    "a_folder": (lambda folder: folder, (), ["not a regular file"]),
    "a_fifo": (_fifo, (), ["Pipe.mo: not a regular file"]),
    "not_utf8": (_latin1, (), ["Latin.mo: cannot read the Modelica file (byte", "expected UTF-8 text"]),
    "model_name_a_path": (_pendulums, ("--model", "../x"), ["model '../x': expected a Modelica class name"]),
}


@pytest.mark.parametrize("case", sorted(MODELICA))
def test_a_hostile_modelica_build_is_one_line_and_writes_nothing(tmp_path, case):
    make, extra, words = MODELICA[case]
    project = tmp_path / "project"
    project.mkdir()
    mo = make(project)
    before = snapshot(project)
    r = build(tmp_path, mo, *extra)
    assert r.returncode == 2, (r.stdout, r.stderr)
    line = single_line(r.stderr)
    assert line.startswith(f"homeo fmu: {mo}: "), line
    for w in words:
        assert w in line, line
    assert r.stdout == ""
    assert not (tmp_path / "out").exists()
    assert (
        snapshot(project) == before and snapshot(tmp_path / "cwd") == {} and snapshot(tmp_path / "tmp") == {}
    )


def test_a_compile_that_takes_too_long_is_stopped_in_one_line(tmp_path):
    """An array size of 1000 in the file itself (no --set to refuse) takes rumoca minutes: the child is
    stopped at the time limit."""
    from homeo.modelica import load_plant

    mo = tmp_path / "CoupledPendulums.mo"
    mo.write_text(
        re.sub(r"Integer N = \d+", "Integer N = 1000", (PLANTS / "CoupledPendulums.mo").read_text())
    )
    assert "Integer N = 1000" in mo.read_text()
    with pytest.raises(HomeoError) as e:
        load_plant(mo, timeout=1.0)
    assert "\n" not in str(e.value)
    assert str(e.value).startswith(f"{mo}: rumoca did not finish compiling model CoupledPendulums within 1 s")
