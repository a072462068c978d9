"""A container FMU made by fmucontainer around a controller unit behaves exactly like the unit, in
FMPy and in the co-simulation master through environment.toml."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.fmu.check import test_inputs as fixed_inputs
from homeo.fmu.container import container_description, make_container
from homeo.fmu.session import Session
from sim.config import load_config
from sim.demo import DEFAULT_ENVIRONMENT
from sim.run import run_environment


@pytest.fixture(scope="module")
def container(tmp_path_factory, built_units):
    path, log = make_container(
        DIST / "fmi2" / "Homeokinetic.fmu", tmp_path_factory.mktemp("c") / "HomeokineticContainer.fmu", 0.02
    )
    return path


def outputs(fmu, xs, h):
    s = Session(fmu, h=h)
    ys = np.array([s.step(x) for x in xs])
    s.close()
    return ys


def test_description_exposes_the_ports():
    text = container_description("u.fmu", 2, 3, reward=True).splitlines()
    assert text[0] == "rule;from_fmu;from_port;to_fmu;to_port" and text[1] == "FMU;u.fmu;;;"
    assert (
        "INPUT;;x[2];u.fmu;x[2]" in text and "INPUT;;r;u.fmu;r" in text and "OUTPUT;u.fmu;y[3];;y[3]" in text
    )
    assert len(text) == 2 + 2 + 1 + 3


def test_container_is_valid_and_steps_like_the_unit(container):
    assert validate_fmu(str(container)) == []
    xs = fixed_inputs(12, 400)
    bare = outputs(DIST / "fmi2" / "Homeokinetic.fmu", xs, 0.02)
    packed = outputs(container, xs, 0.02)
    assert np.std(bare[-100:]) > 0.01
    assert np.array_equal(bare, packed)


def test_container_through_environment_toml_gives_the_same_run(container):
    bare = run_environment(load_config(DEFAULT_ENVIRONMENT, duration=4.0))
    mine = run_environment(load_config(DEFAULT_ENVIRONMENT, duration=4.0, controller=container))
    assert np.array_equal(bare.rows, mine.rows)


def test_bad_input_is_named(tmp_path, built_units):
    with pytest.raises(HomeoError, match="FMI 3.0 unit; the container packs FMI 2.0 units"):
        make_container(DIST / "fmi3" / "Homeokinetic.fmu", tmp_path / "c.fmu", 0.02)
    with pytest.raises(HomeoError, match="expected a file name ending in .fmu"):
        make_container(DIST / "fmi2" / "Homeokinetic.fmu", tmp_path / "c.zip", 0.02)
    with pytest.raises(HomeoError, match="step size 0: expected a positive"):
        make_container(DIST / "fmi2" / "Homeokinetic.fmu", tmp_path / "c.fmu", 0)
