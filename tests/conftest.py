"""Shared fixtures: the units built once per session (`built_units`), and a tool the README's
prerequisites name and the machine lacks fails the tests that need it with one line naming it (no
traceback)."""

import shutil

import pytest


def require_tool(name, purpose):
    """Fail the calling test with one line if the program `name` is not on PATH."""
    if shutil.which(name) is None:
        pytest.fail(
            f"{name} is not installed; {purpose}. The README's prerequisites name it "
            f"(Debian: apt-get install {name})",
            pytrace=False,
        )


@pytest.fixture(scope="session")
def valgrind():
    """valgrind memcheck on PATH: the leak and memory checks of the units' shipped binaries."""
    require_tool("valgrind", "the memory checks of the units' shipped binaries run under it")


@pytest.fixture(scope="session")
def built_units():
    """Every unit of homeo.units built for FMI 2.0 and 3.0 into fmus/dist, once for the whole session
    (an up-to-date build only compares hashes, 0.1 s); the tests that load homeo's FMUs use it."""
    from homeo.fmu.build import build_all

    return build_all()


@pytest.fixture(scope="session")
def hexapod_fmu():
    """The hexapod world FMU, fmus/dist/fmi2/Hexapod.fmu (sim.hexapod_fmu), built once per session."""
    from sim.hexapod_fmu import build_hexapod

    return build_hexapod().path
