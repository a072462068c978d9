"""The C units survive random FMI call sequences (NaN/Inf/huge values, wrong states, damaged
serialized states) under AddressSanitizer/UBSan and valgrind, and 10⁴ instantiate/free cycles
without memory growth. The harness is shown to catch a deliberate overrun and a deliberate leak."""

import sys
from pathlib import Path

import pytest

from homeo.fmu.fuzz import check_unit, format_result

sys.path.insert(0, str(Path(__file__).parent / "units"))
from faulty import build_faulty_fmu  # noqa: E402

ROOT = Path(__file__).parent.parent
GROWTH_KB = 256  # 10⁴ cycles leaking one 400-byte instance each would grow ≥ 3500 kB


def by_mode(results):
    return {r.mode.split()[0] + (" valgrind" if "valgrind" in r.mode else ""): r for r in results}


def assert_clean(results):
    for r in results:
        assert r.clean, f"{format_result(r)}\n{r.report}"
        if "rss_kb_end" in r.counters and "valgrind" not in r.mode:
            growth = r.counters["rss_kb_end"] - r.counters["rss_kb_at_10pct"]
            assert growth <= GROWTH_KB, format_result(r)


def test_valgrind_is_available(valgrind):
    pass


def test_harness_passes_a_correct_unit(tmp_path, valgrind):
    results = check_unit(
        build_faulty_fmu(tmp_path), seeds=range(2), ops=2000, cycles=10_000, valgrind_ops=300
    )
    assert_clean(results)
    fuzz = by_mode(results)["fuzz"]
    assert fuzz.counters["ok"] > 500 and fuzz.counters["error"] > 100  # both legal and refused calls happened
    assert by_mode(results)["cycles"].counters["cycles"] == 10_000


def test_harness_catches_an_overrun(tmp_path, valgrind):
    results = by_mode(
        check_unit(build_faulty_fmu(tmp_path, bug="overrun"), seeds=[0], ops=500, cycles=0, valgrind_ops=200)
    )
    assert not results["fuzz"].clean and "heap-buffer-overflow" in results["fuzz"].report
    assert not results["fuzz valgrind"].clean and "Invalid write" in results["fuzz valgrind"].report


def test_harness_catches_a_leak(tmp_path):
    results = by_mode(
        check_unit(build_faulty_fmu(tmp_path, bug="leak"), seeds=[0], ops=500, cycles=10_000, valgrind_ops=0)
    )
    assert not results["fuzz"].clean and "LeakSanitizer" in results["fuzz"].report
    c = results["cycles"].counters
    assert c["rss_kb_end"] - c["rss_kb_at_10pct"] > 4 * GROWTH_KB


def project_units():
    """Every unit the project builds (homeo.units), for FMI 2.0 and 3.0."""
    from homeo.units import all_units

    return [f"fmus/dist/{v}/{u.name}.fmu" for v in ("fmi2", "fmi3") for u in all_units()]


UNITS = project_units()


@pytest.mark.parametrize("fmu", UNITS)
def test_project_unit_is_robust(tmp_path, fmu, valgrind):
    """Random call sequences (ASan/UBSan, valgrind), 10⁴ cycles, and no mutable global state."""
    from homeo.fmu.fuzz import writable_globals

    path = ROOT / fmu
    assert path.is_file(), f"{fmu} is missing: build the units with `make units`"
    assert_clean(
        check_unit(
            path,
            seeds=[7],
            ops=1000,
            cycles=10_000,
            valgrind_ops=200,
            valgrind_cycles=0,
            work=tmp_path / "fuzz",
        )
    )
    assert writable_globals(path, tmp_path / "symbols") == []


def test_fmi3_harness_catches_an_overrun(tmp_path):
    """A project FMI 3 unit with one out-of-bounds write injected into its shipped sources."""
    import zipfile

    src = ROOT / "fmus/dist/fmi3/TripodPattern.fmu"
    bad = tmp_path / "TripodPattern.fmu"
    anchor = b'    CHECK_INSTANCE(instance);\n    return (fmi3Status)instance_get(INSTANCE(instance), "fmi3GetFloat64"'
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "sources/fmi3.c":
                assert anchor in data
                data = data.replace(anchor, b"    if (values) values[nValues] = 0.0;\n" + anchor)
            zout.writestr(item, data)
    (fuzz,) = check_unit(bad, seeds=[0], ops=500, cycles=0, valgrind_ops=0, work=tmp_path / "w")
    assert not fuzz.clean and "heap-buffer-overflow" in fuzz.report and "fmi3GetFloat64" in fuzz.report


def test_global_state_is_detected(tmp_path):
    """A unit with one static counter in its sources is reported."""
    import zipfile

    src = ROOT / "fmus/dist/fmi2/TripodPattern.fmu"
    bad = tmp_path / "TripodPattern.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "sources/model.c":
                data += b"\nint calls_so_far;\nstatic double last_phase = 1.0;\nvoid touch(void) { calls_so_far++; last_phase += 1.0; }\n"
            zout.writestr(item, data)
    from homeo.fmu.fuzz import writable_globals

    found = writable_globals(bad, tmp_path / "w")
    assert any(f.startswith("calls_so_far (.bss") for f in found) and any(
        f.startswith("last_phase (.data") for f in found
    )
