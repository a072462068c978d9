"""Shared fixtures: the units built once per session (`built_units`), and a tool the README's
prerequisites name and the machine lacks fails the tests that need it with one line naming it (no
traceback).

`make test` runs the suite on two pytest-xdist workers (`-n 2`; `--dist loadgroup` comes from
pyproject.toml): each worker is a session of its own, so the session fixtures that build into fmus/
take a lock shared by the workers (the second finds the first's build up to date), and the tests of
a file that share one of its module-scoped fixtures are kept on one worker
(`pytest_collection_modifyitems`), which builds it once.
"""

import fcntl
import shutil
from contextlib import contextmanager

import pytest


def require_tool(name, purpose):
    """Fail the calling test with one line if the program `name` is not on PATH."""
    if shutil.which(name) is None:
        pytest.fail(
            f"{name} is not installed; {purpose}. The README's prerequisites name it "
            f"(Debian: apt-get install {name})",
            pytrace=False,
        )


def pytest_collection_modifyitems(config, items):
    """Each test that uses a module-scoped fixture of its file gets the mark xdist_group(<file>): under
    `--dist loadgroup` those tests run on one worker, so that the fixture (a fast-mode study, the
    executed notebooks) is computed once, not once per worker. Other tests are spread one by one."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        for defs in info.name2fixturedefs.values():
            if defs and defs[-1].scope == "module":
                item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
                break


@contextmanager
def workers_lock(tmp_path_factory, name):
    """An exclusive lock named `name`, shared by the pytest-xdist workers of this run (a file in
    the run's common temporary folder); a plain run takes it alone."""
    path = tmp_path_factory.getbasetemp().parent / f"{name}.lock"
    with open(path, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def valgrind():
    """valgrind memcheck on PATH: the leak and memory checks of the units' shipped binaries."""
    require_tool("valgrind", "the memory checks of the units' shipped binaries run under it")


@pytest.fixture(scope="session")
def built_units(tmp_path_factory):
    """Every unit of homeo.units built for FMI 2.0 and 3.0 into fmus/dist, once for the whole session
    (an up-to-date build only compares hashes, 0.1 s); the tests that load homeo's FMUs use it."""
    from homeo.fmu.build import build_all

    with workers_lock(tmp_path_factory, "fmus"):
        return build_all()


@pytest.fixture(scope="session")
def hexapod_fmu(tmp_path_factory):
    """The hexapod world FMU, fmus/dist/fmi2/Hexapod.fmu (sim.hexapod_fmu), built once per session."""
    from sim.hexapod_fmu import build_hexapod

    with workers_lock(tmp_path_factory, "fmus"):
        return build_hexapod().path


@pytest.fixture(scope="session")
def fig3_fast(built_units):
    """Fig. 3 in fast mode on two local workers, `fig3(Fig3Config.fast(), Sweep(workers=2))` (a
    Fig3Result), computed once for the tests that read it (each marked xdist_group("fig3_fast"), so
    that they run on one worker)."""
    from sim.experiments import fig3
    from sim.sweep import Sweep

    return fig3.fig3(fig3.Fig3Config.fast(), Sweep(workers=2))
