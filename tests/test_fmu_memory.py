"""1000 instantiate/free cycles of every unit (FMI 2.0 and 3.0) leak nothing and touch no memory
they do not own, under valgrind; a small C driver (tests/fmu_cycles.c) makes the calls."""

import subprocess
import zipfile
from pathlib import Path

import pytest

from homeo.fmu import build as B
from homeo.units import all_units

CYCLES = 1000
HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def driver(tmp_path_factory, valgrind, built_units):
    exe = tmp_path_factory.mktemp("cycles") / "fmu_cycles"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O1",
            "-g",
            f"-I{B.fmi_headers()}",
            str(HERE / "fmu_cycles.c"),
            "-ldl",
            "-o",
            str(exe),
        ],
        check=True,
    )
    return exe


def memcheck(driver, tmp_path, version, name, cycles, *extra):
    unit = next(u for u in all_units() if u.name == name)
    fmu = B.DIST / f"fmi{version}" / f"{name}.fmu"
    with zipfile.ZipFile(fmu) as z:
        lib = tmp_path / f"{name}.so"
        lib.write_bytes(z.read(f"binaries/{B.PLATFORMS[version][0]}/{name}.so"))
        md = z.read("modelDescription.xml").decode()
    token = md.split('guid="' if version == 2 else 'instantiationToken="', 1)[1].split('"', 1)[0]
    n = unit.variable("x").count
    return subprocess.run(
        [
            "valgrind",
            "--leak-check=full",
            "--show-leak-kinds=definite,indirect,possible",
            "--errors-for-leak-kinds=definite,indirect,possible",
            "--error-exitcode=3",
            str(driver),
            str(version),
            str(lib),
            token,
            str(n),
            str(cycles),
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_check_catches_a_leaked_instance(driver, tmp_path):
    r = memcheck(driver, tmp_path, 2, "TripodPattern", 10, "leak")
    assert r.returncode == 3 and "definitely lost" in r.stderr


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", ["Homeokinetic", "TripodPattern"])
def test_instantiate_free_cycles_leak_nothing_under_valgrind(driver, tmp_path, version, name):
    r = memcheck(driver, tmp_path, version, name, CYCLES)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"{CYCLES} cycles ok" in r.stdout
    assert "ERROR SUMMARY: 0 errors" in r.stderr
    assert "definitely lost: 0 bytes" in r.stderr or "All heap blocks were freed" in r.stderr
