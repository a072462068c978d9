"""Broken and hostile FMU files are refused with one line naming the file and what was expected,
before any importer sees them, and nothing is ever written outside the extraction folder."""

import shutil
import stat
import tempfile
import zipfile
from pathlib import Path

import pytest

from homeo.errors import HomeoError
from homeo.fmu.archive import inspect_fmu, safe_extract


def description_fmi2(n=3, m=2, reward=True, interface="CoSimulation", version="2.0", ident="Unit"):
    """A minimal FMI 2.0 modelDescription.xml following the port convention."""
    rows, vr = [], 0
    for i in range(1, n + 1):
        rows.append(
            f'<ScalarVariable name="x[{i}]" valueReference="{vr}" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>'
        )
        vr += 1
    for j in range(1, m + 1):
        rows.append(
            f'<ScalarVariable name="y[{j}]" valueReference="{vr}" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>'
        )
        vr += 1
    if reward:
        rows.append(
            f'<ScalarVariable name="r" valueReference="{vr}" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>'
        )
    iface = (
        f'<{interface} modelIdentifier="{ident}" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>'
    )
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="{version}" modelName="{ident}" '
        f'guid="{{00000000-0000-0000-0000-000000000001}}">{iface}<ModelVariables>{"".join(rows)}</ModelVariables>'
        f"<ModelStructure/></fmiModelDescription>"
    )


def description_fmi3(n=4, m=4):
    """A minimal FMI 3.0 modelDescription.xml with array ports x, y and a structural size for y."""
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName="Unit" '
        'instantiationToken="{tok}"><CoSimulation modelIdentifier="Unit" canGetAndSetFMUState="true" '
        'canSerializeFMUState="true"/><ModelVariables>'
        f'<UInt64 name="m" valueReference="9" causality="structuralParameter" variability="fixed" start="{m}"/>'
        f'<Float64 name="x" valueReference="1" causality="input" start="0"><Dimension start="{n}"/></Float64>'
        '<Float64 name="y" valueReference="2" causality="output"><Dimension valueReference="9"/></Float64>'
        '<Float64 name="r" valueReference="3" causality="input" start="0"/>'
        "</ModelVariables><ModelStructure/></fmiModelDescription>"
    )


def make_fmu(path, entries):
    """Write a zip at `path` from a dict name -> bytes/str (or ZipInfo -> data via a list of pairs)."""
    items = entries.items() if isinstance(entries, dict) else entries
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in items:
            z.writestr(name, data)
    return path


def good_entries(version="2.0"):
    if version == "2.0":
        return {
            "modelDescription.xml": description_fmi2(),
            "binaries/linux64/Unit.so": b"\x7fELF" + bytes(64),
            "sources/unit.c": "int x;\n",
        }
    return {
        "modelDescription.xml": description_fmi3(),
        "binaries/x86_64-linux/Unit.so": b"\x7fELF" + bytes(64),
    }


def refused(path, *fragments):
    """Assert that inspecting `path` raises one line naming the file and containing each fragment."""
    with pytest.raises(HomeoError) as e:
        inspect_fmu(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert str(path) in msg
    for f in fragments:
        assert f in msg, msg
    return msg


def files_under(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_good_fmi2_is_described(tmp_path):
    info = inspect_fmu(make_fmu(tmp_path / "u.fmu", good_entries()))
    assert (info.fmi_version, info.model_identifier, info.n_inputs, info.n_outputs) == ("2.0", "Unit", 3, 2)
    assert info.x_refs == (0, 1, 2) and info.y_refs == (3, 4) and info.r_ref == 5
    assert info.binary == "binaries/linux64/Unit.so" and info.has_sources
    assert info.can_get_set_state and info.can_serialize_state
    assert len(info.sha256) == 64


def test_good_fmi3_arrays_are_described(tmp_path):
    info = inspect_fmu(make_fmu(tmp_path / "u.fmu", good_entries("3.0")))
    assert (info.fmi_version, info.n_inputs, info.n_outputs) == ("3.0", 4, 4)
    assert info.x_refs == (1,) and info.y_refs == (2,) and info.r_ref == 3
    assert info.guid == "{tok}" and not info.has_sources
    assert info.can_get_set_state and info.can_serialize_state  # FMI 3.0 spells them ...FMUState


def test_safe_extract_writes_the_fmu_inside_dest(tmp_path):
    fmu = make_fmu(tmp_path / "u.fmu", good_entries())
    dest = tmp_path / "out"
    safe_extract(fmu, dest)
    assert files_under(dest) == [
        "binaries",
        "binaries/linux64",
        "binaries/linux64/Unit.so",
        "modelDescription.xml",
        "sources",
        "sources/unit.c",
    ]
    assert (dest / "binaries/linux64/Unit.so").stat().st_mode & stat.S_IXUSR


def test_missing_file(tmp_path):
    refused(tmp_path / "absent.fmu", "no such FMU file")


def test_not_a_zip(tmp_path):
    p = tmp_path / "text.fmu"
    p.write_text("this is not an archive\n")
    refused(p, "not a zip archive")


def test_empty_file(tmp_path):
    p = tmp_path / "empty.fmu"
    p.write_bytes(b"")
    refused(p, "not a zip archive")


def test_truncated_zip(tmp_path):
    full = make_fmu(tmp_path / "full.fmu", good_entries()).read_bytes()
    p = tmp_path / "cut.fmu"
    p.write_bytes(full[: len(full) // 2])
    refused(p, "truncated or damaged zip")


def test_damaged_member_data(tmp_path):
    entries = {"modelDescription.xml": description_fmi2(), "binaries/linux64/Unit.so": b"A" * 4000}
    p = tmp_path / "u.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as z:
        for k, v in entries.items():
            z.writestr(k, v)
    data = bytearray(p.read_bytes())
    i = data.index(b"A" * 100)
    data[i + 50] ^= 0xFF  # one flipped byte inside the stored binary: the CRC no longer matches
    p.write_bytes(bytes(data))
    refused(p, "binaries/linux64/Unit.so", "damaged")


@pytest.mark.parametrize(
    "evil", ["../escaped.txt", "binaries/../../escaped.txt", "..\\escaped.txt", "ABSOLUTE"]
)
def test_escaping_entries_are_refused_and_nothing_is_written_outside(tmp_path, evil):
    box = tmp_path / "box"
    box.mkdir()
    outside = tmp_path
    if evil == "ABSOLUTE":
        # a folder of its own with a short absolute name: the message names an entry of at most 80
        # characters in full (a pytest-xdist worker's tmp_path may be longer than that)
        outside = Path(tempfile.mkdtemp(prefix="homeo-abs-"))
        evil = str(outside / "escaped.txt")
        assert len(evil) <= 80, evil
    fmu = make_fmu(box / "evil.fmu", {**good_entries(), evil: "pwned"})
    dest = box / "out"
    before = files_under(tmp_path)
    try:
        for call in (inspect_fmu, lambda p: safe_extract(p, dest)):
            with pytest.raises(HomeoError) as e:
                call(fmu)
            assert "refused" in str(e.value) and repr(evil) in str(e.value)
        assert not (outside / "escaped.txt").exists() and not (tmp_path / "escaped.txt").exists()
        if outside != tmp_path:
            assert files_under(outside) == []
    finally:
        if outside != tmp_path:
            shutil.rmtree(outside, ignore_errors=True)
    # Nothing new anywhere: not outside, not even a partial extraction inside.
    assert files_under(tmp_path) == before + (["box/out"] if dest.exists() else [])
    assert not dest.exists() or files_under(dest) == []


def test_symlink_entry_is_refused(tmp_path):
    link = zipfile.ZipInfo("binaries/linux64/Unit.so")
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    p = tmp_path / "link.fmu"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("modelDescription.xml", description_fmi2())
        z.writestr(link, "/etc/passwd")
    refused(p, "symbolic link", "refused")
    with pytest.raises(HomeoError):
        safe_extract(p, tmp_path / "out")
    assert not (tmp_path / "out" / "binaries").exists()


def test_duplicate_entry_is_refused(tmp_path):
    p = tmp_path / "dup.fmu"
    with pytest.warns(UserWarning):  # zipfile warns about the duplicate name it is asked to write
        make_fmu(p, [*good_entries().items(), ("modelDescription.xml", description_fmi2(n=1))])
    refused(p, "appears twice")


def test_no_model_description(tmp_path):
    refused(make_fmu(tmp_path / "u.fmu", {"binaries/linux64/Unit.so": b"x"}), "no modelDescription.xml")


def test_malformed_model_description_names_the_line(tmp_path):
    bad = description_fmi2().replace("</ModelVariables>", "</ModelVariable>")
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": bad}),
        "not well-formed",
        "line 2",
    )


def test_wrong_root_element(tmp_path):
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": "<model/>"}),
        "<model>",
        "expected <fmiModelDescription>",
    )


def test_entity_declarations_are_refused(tmp_path):
    bomb = (
        '<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;">]>'
        '<fmiModelDescription fmiVersion="2.0">&b;</fmiModelDescription>'
    )
    refused(make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": bomb}), "DOCTYPE")


def test_fmi_1_is_refused(tmp_path):
    md = description_fmi2(version="1.0")
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}),
        "fmiVersion is '1.0'",
        "expected '2.0' or '3.0'",
    )


def test_model_exchange_only(tmp_path):
    md = description_fmi2(interface="ModelExchange")
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}),
        "Model Exchange only",
        "CoSimulation",
    )


def test_no_binary_for_this_platform_with_sources_hints_fmpy_compile(tmp_path):
    p = make_fmu(
        tmp_path / "u.fmu",
        {
            "modelDescription.xml": description_fmi2(),
            "binaries/win64/Unit.dll": b"MZ",
            "sources/unit.c": "int x;\n",
        },
    )
    refused(p, "no binary for this platform", "binaries/linux64/Unit.so", "win64", f"fmpy compile {p}")


def test_no_binary_and_no_sources(tmp_path):
    p = make_fmu(tmp_path / "u.fmu", {"modelDescription.xml": description_fmi2()})
    msg = refused(p, "no binary for this platform", "no binaries", "ships no sources")
    assert "fmpy compile" not in msg


def test_missing_outputs_say_which_and_list_the_ports(tmp_path):
    md = description_fmi2(n=2, m=0, reward=False)
    msg = refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}),
        "missing port variables",
        "outputs y[1]..y[m]",
        "inputs: x[1], x[2]",
        "outputs: none",
    )
    assert "inputs x" not in msg  # the inputs it has are not reported missing


def test_ports_with_other_names_are_listed(tmp_path):
    md = description_fmi2(n=2, m=2).replace('name="x[', 'name="u[').replace('name="y[', 'name="v[')
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}),
        "inputs x[1]..x[n]",
        "outputs y[1]..y[m]",
        "inputs: u[1], u[2], r",
        "outputs: v[1], v[2]",
    )


def test_port_with_wrong_causality(tmp_path):
    md = description_fmi2(n=2, m=1).replace(
        'name="y[1]" valueReference="2" causality="output"',
        'name="y[1]" valueReference="2" causality="local"',
    )
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}), "y[1] as a Real output"
    )


def test_fmi3_scalar_where_array_expected(tmp_path):
    md = description_fmi3().replace('<Dimension start="4"/>', "")
    refused(
        make_fmu(tmp_path / "u.fmu", {**good_entries("3.0"), "modelDescription.xml": md}),
        "input Float64 array 'x'",
    )


def test_ports_not_required_for_a_plain_check(tmp_path):
    md = description_fmi2(n=0, m=0, reward=False)
    info = inspect_fmu(
        make_fmu(tmp_path / "u.fmu", {**good_entries(), "modelDescription.xml": md}), require_ports=False
    )
    assert info.n_inputs == 0 and info.n_outputs == 0


@pytest.mark.parametrize("case", ["not a zip", "escaping entry", "model exchange only"])
def test_the_run_loader_refuses_before_any_importer_sees_the_file(tmp_path, monkeypatch, case):
    import fmpy.fmi2
    import fmpy.fmi3

    import sim.units

    seen = []
    monkeypatch.setattr(sim.units, "read_description", lambda *a, **k: seen.append(a))
    monkeypatch.setattr(fmpy.fmi2, "FMU2Slave", lambda *a, **k: seen.append(a))  # homeo.fmu.instance's
    monkeypatch.setattr(fmpy.fmi3, "FMU3Slave", lambda *a, **k: seen.append(a))
    p = tmp_path / "unit.fmu"
    if case == "not a zip":
        p.write_bytes(b"garbage")
    elif case == "escaping entry":
        make_fmu(p, {**good_entries(), "../../outside.txt": "x"})
    else:
        make_fmu(p, {**good_entries(), "modelDescription.xml": description_fmi2(interface="ModelExchange")})
    with pytest.raises(HomeoError) as e:
        sim.units.FmuUnit("controller", p)
    assert str(p) in str(e.value) and seen == []
    assert not (tmp_path.parent / "outside.txt").exists()


def test_the_fmpy_compile_hint_works(tmp_path):
    """A project unit without its linux binary is refused with the hint; following it fixes the unit."""
    import subprocess
    import sys
    from pathlib import Path

    src = Path(__file__).parent.parent / "fmus/dist/fmi2/TripodPattern.fmu"
    p = tmp_path / "TripodPattern.fmu"
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(p, "w") as b:
        for item in a.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                b.writestr(item, a.read(item))
    msg = refused(p, "no binary for this platform", "fmpy compile")
    command = msg.split("`")[1].split()
    fmpy = Path(sys.executable).with_name(command[0])
    subprocess.run([str(fmpy), *command[1:]], check=True, capture_output=True)
    info = inspect_fmu(p)
    assert info.binary == "binaries/linux64/TripodPattern.so" and (info.n_inputs, info.n_outputs) == (12, 12)


def test_zip_bomb_limits(tmp_path, monkeypatch):
    import homeo.fmu.archive as archive

    p = make_fmu(tmp_path / "big.fmu", {**good_entries(), "resources/zeros.bin": bytes(200_000)})
    monkeypatch.setattr(archive, "MAX_TOTAL_BYTES", 100_000)
    refused(p, "unpacks to", "expected at most 100000")
    monkeypatch.setattr(archive, "MAX_TOTAL_BYTES", 1 << 30)
    monkeypatch.setattr(archive, "MAX_ENTRIES", 3)
    refused(p, "zip has 4 entries; expected at most 3")


def test_archive_command_checks_without_loading(tmp_path, capsys):
    from homeo.fmu.archive import main

    good = make_fmu(tmp_path / "good.fmu", good_entries())
    bad = tmp_path / "bad.fmu"
    bad.write_text("no")
    assert main([str(good), str(bad)]) == 2
    out, err = capsys.readouterr()
    assert "FMI 2.0 co-simulation unit Unit, 3 inputs x, 2 outputs y, reward r" in out
    assert err.strip() == f"{bad}: not a zip archive (starts with b'no'); an FMU must be a zip file"


def test_encrypted_entry_is_refused(tmp_path):
    """An entry flagged as encrypted (general-purpose bit 0 in its local and central headers)."""
    import struct

    p = make_fmu(tmp_path / "enc.fmu", good_entries())
    data = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo("binaries/linux64/Unit.so")
    data[info.header_offset + 6] |= 1
    at = data.find(b"PK\x01\x02")
    while at != -1:
        n = struct.unpack("<H", data[at + 28 : at + 30])[0]
        if data[at + 46 : at + 46 + n] == info.filename.encode():
            data[at + 8] |= 1
        at = data.find(b"PK\x01\x02", at + 4)
    p.write_bytes(bytes(data))
    refused(p, "zip entry 'binaries/linux64/Unit.so' is encrypted")


def test_randomly_damaged_fmus_give_one_line_or_pass(tmp_path):
    """1500 random damages of a project FMU (bytes overwritten, truncated, modelDescription.xml
    mutated): every outcome is a one-line HomeoError naming the file, or a clean pass — never
    another exception (this found zlib errors and unknown XML encodings escaping as tracebacks)."""
    import io
    import random
    from pathlib import Path

    src = (Path(__file__).parent.parent / "fmus/dist/fmi3/TripodPattern.fmu").read_bytes()
    with zipfile.ZipFile(io.BytesIO(src)) as z:
        entries = [(i, z.read(i)) for i in z.infolist()]
    md = dict((i.filename, d) for i, d in entries)["modelDescription.xml"]
    rng = random.Random(8)  # the seed is fixed: the same 1500 files every run
    p = tmp_path / "damaged.fmu"
    outcomes = {"refused": 0, "passed": 0}
    for n in range(1500):
        if n % 3 == 0:
            data = bytearray(src)
            for _ in range(rng.randint(1, 8)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        elif n % 3 == 1:
            data = src[: rng.randrange(len(src))]
        else:
            m = bytearray(md)
            for _ in range(rng.randint(1, 20)):
                j = rng.randrange(len(m))
                m[j : j + rng.randint(0, 5)] = bytes(rng.randrange(32, 127) for _ in range(rng.randint(0, 5)))
            buf = io.BytesIO()
            with zipfile.ZipFile(buf, "w") as z:
                for info, d in entries:
                    z.writestr(info, bytes(m) if info.filename == "modelDescription.xml" else d)
            data = buf.getvalue()
        p.write_bytes(bytes(data))
        try:
            inspect_fmu(p)
            outcomes["passed"] += 1
        except HomeoError as e:
            assert "\n" not in str(e) and str(p) in str(e)
            outcomes["refused"] += 1
    assert outcomes["refused"] > 1000 and sum(outcomes.values()) == 1500


@pytest.mark.parametrize("importer", ["ecos", "libcosim"])
def test_third_party_importers_get_only_checked_files(tmp_path, importer):
    """libcosim, given a zip entry `../../x`, writes x outside its extraction folder and runs the unit
    (measured); ecospy segfaults on broken zips. The subprocess runner checks the file first."""
    import numpy as np

    from homeo.fmu.importers import run_in_subprocess

    box = tmp_path / "a" / "b"
    box.mkdir(parents=True)
    evil = make_fmu(box / "evil.fmu", {**good_entries(), "../../escaped.txt": "outside"})
    with pytest.raises(HomeoError, match=r"contains '\.\.'"):
        run_in_subprocess(importer, evil, np.zeros((2, 3)))
    assert [p.name for p in tmp_path.rglob("escaped.txt")] == []
