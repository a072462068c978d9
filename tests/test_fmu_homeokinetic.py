"""The Homeokinetic unit against the numpy controller, its FMU state, independence of instances,
and the calls it must refuse (FMI 2.0 and 3.0, driven through FMPy)."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from homeo.errors import HomeoError
from homeo.fmu.build import DIST
from homeo.fmu.check import test_inputs as fixed_inputs
from homeo.fmu.session import Session
from homeo.homeokinetic import Homeokinetic

PARAMS = {"C_init_noise": 0.1, "seed": 3}
STEPS = 2000


pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: built once


def path(version, name="Homeokinetic"):
    return DIST / f"fmi{version}" / f"{name}.fmu"


def rel_err(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,n", [("Homeokinetic", 12), ("Homeokinetic2", 2)])
def test_unit_equals_numpy_controller(version, name, n):
    """2000 steps of a fixed input sequence: outputs every step and C, c, D, d at the end agree with
    homeo.homeokinetic.Homeokinetic to 1e-12, and the controller did learn."""
    xs = fixed_inputs(n, STEPS)
    unit = Session(path(version, name), params=PARAMS)
    ctrl = Homeokinetic(n, n, **PARAMS)
    C0 = ctrl.C.copy()
    np.testing.assert_array_equal(unit.get("C").reshape(n, n), C0)
    worst = 0.0
    for x in xs:
        worst = max(worst, rel_err(unit.step(x), ctrl.step(x)))
    assert worst <= 1e-12
    for name_, ours in ctrl.inspect().items():
        assert rel_err(unit.get(name_).reshape(ours.shape), ours) <= 1e-12, name_
    assert np.max(np.abs(ctrl.C - C0)) > 0.05  # it learned: the comparison is not of a constant
    if version == 3:
        assert len(unit.x_refs) == 1 and unit.n_x == n  # one array variable, n elements
    unit.close()


def test_fmi2_and_fmi3_builds_agree_bit_for_bit():
    xs = fixed_inputs(12, 300)
    a, b = Session(path(2), params=PARAMS), Session(path(3), params=PARAMS)
    ya, yb = np.array([a.step(x) for x in xs]), np.array([b.step(x) for x in xs])
    np.testing.assert_array_equal(ya, yb)
    np.testing.assert_array_equal(a.get("C"), b.get("C"))


def test_first_output_and_one_step_delay():
    """Before any step y = 0; after doStep(t_0, h) with x_0, y = tanh(C0 x_0 + c0)."""
    s = Session(path(3), params={"C_init": 0.8})
    np.testing.assert_array_equal(s.get("y"), np.zeros(12))
    x0 = fixed_inputs(12, 1)[0]
    np.testing.assert_allclose(s.step(x0), np.tanh(0.8 * x0), rtol=0, atol=1e-15)


@pytest.mark.parametrize("version", [2, 3])
def test_outputs_do_not_depend_on_the_last_bits_of_h(version):
    xs = fixed_inputs(12, 300)
    a = Session(path(version), params=PARAMS, h=0.01)
    b = Session(path(version), params=PARAMS, h=0.01 * (1 + 4e-16), t0=1e-17)
    np.testing.assert_array_equal(np.array([a.step(x) for x in xs]), np.array([b.step(x) for x in xs]))


def _run_with_state(version):
    xs = fixed_inputs(12, STEPS)
    s = Session(path(version), params=PARAMS)
    for x in xs[:1000]:
        s.step(x)
    return s, xs


@pytest.mark.parametrize("version", [2, 3])
def test_state_saved_at_step_1000_restores_bit_identically(version):
    s, xs = _run_with_state(version)
    get, set_, free = (
        (s.fmu.getFMUstate, s.fmu.setFMUstate, s.fmu.freeFMUstate)
        if version == 2
        else (s.fmu.getFMUState, s.fmu.setFMUState, s.fmu.freeFMUState)
    )
    state = get()
    first = np.array([s.step(x) for x in xs[1000:]])
    C_first = s.get("C")
    set_(state)
    s.k = 1000
    second = np.array([s.step(x) for x in xs[1000:]])
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(C_first, s.get("C"))
    assert not np.array_equal(first[0], first[-1])
    free(state)


FRESH = textwrap.dedent("""
    import sys
    import numpy as np
    from homeo.fmu.session import Session
    from homeo.fmu.check import test_inputs
    version, fmu, raw, out = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
    s = Session(fmu)
    data = open(raw, "rb").read()
    if version == 2:
        s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(data))
    else:
        s.fmu.setFMUState(s.fmu.deserializeFMUState(data))
    s.k = 1000
    xs = test_inputs(12, 2000)[1000:]
    np.save(out, np.array([s.step(x) for x in xs]))
""")


@pytest.mark.parametrize("version", [2, 3])
def test_serialized_state_continues_bit_identically_in_a_fresh_process(version, tmp_path):
    s, xs = _run_with_state(version)
    if version == 2:
        raw = s.fmu.serializeFMUstate(s.fmu.getFMUstate())
    else:
        raw = s.fmu.serializeFMUState(s.fmu.getFMUState())
    (tmp_path / "state.bin").write_bytes(bytes(raw))
    expected = np.array([s.step(x) for x in xs[1000:]])
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            FRESH,
            str(version),
            str(path(version)),
            str(tmp_path / "state.bin"),
            str(tmp_path / "out.npy"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(np.load(tmp_path / "out.npy"), expected)


def test_serialized_state_of_another_unit_is_refused():
    a = Session(path(2, "Homeokinetic2"))
    raw = bytes(a.fmu.serializeFMUstate(a.fmu.getFMUstate()))
    b = Session(path(2))
    with pytest.raises(FMICallException):
        b.fmu.deSerializeFMUstate(raw)
    assert "not a state of this build of Homeokinetic" in b.messages[-1][2]


@pytest.mark.parametrize("version", [2, 3])
def test_two_instances_in_one_process_are_independent(version):
    xs = fixed_inputs(12, 500)
    other = 0.3 * np.cos(np.arange(500)[:, None] * 0.07 + np.arange(12))
    alone = Session(path(version), params=PARAMS, instance_name="alone")
    y_alone = np.array([alone.step(x) for x in xs])
    alone.close()
    a = Session(path(version), params=PARAMS, instance_name="a")
    b = Session(path(version), params={"C_init": 1.1, "eps_C": 0.3}, instance_name="b")
    y_a = []
    for x, z in zip(xs, other):
        y_a.append(a.step(x))
        b.step(z)
    np.testing.assert_array_equal(np.array(y_a), y_alone)
    assert not np.array_equal(a.get("C"), b.get("C"))


def _raw_set_real(s, name, value):
    """Set one scalar element through the raw C function; returns the status."""
    import ctypes

    refs, _ = s.refs(name)
    if s.version == 2:
        return s.fmu.dll.fmi2SetReal(
            s.fmu.component, (ctypes.c_uint32 * 1)(refs[0]), 1, (ctypes.c_double * 1)(value)
        )
    n = s.refs(name)[1]
    values = (ctypes.c_double * n)(*([value] + [0.0] * (n - 1)))
    return s.fmu.dll.fmi3SetFloat64(s.fmu.component, (ctypes.c_uint32 * 1)(refs[0]), 1, values, n)


def _raw_do_step(s, t, h):
    import ctypes

    if s.version == 2:
        return s.fmu.dll.fmi2DoStep(s.fmu.component, t, h, 1)
    b, last = ctypes.c_bool(), ctypes.c_double()
    return s.fmu.dll.fmi3DoStep(
        s.fmu.component, t, h, True, ctypes.byref(b), ctypes.byref(b), ctypes.byref(b), ctypes.byref(last)
    )


@pytest.mark.parametrize("version", [2, 3])
def test_invalid_calls_return_error_with_logged_reason_and_move_to_the_error_state(version, capfd):
    xs = fixed_inputs(12, 50)
    ref = Session(path(version), params=PARAMS)
    expected = np.array([ref.step(x) for x in xs])
    s = Session(path(version), params=PARAMS)
    ys = []
    for k, x in enumerate(xs):
        if k == 20:
            cases = [
                (lambda: _raw_set_real(s, "eps_C", -0.1), "eps_C = -0.1, expected a value in [0, 10]"),
                (lambda: _raw_set_real(s, "x", float("nan")), "expected a finite value"),
                (lambda: _raw_set_real(s, "lam", float("inf")), "lam = inf, expected a finite value"),
                (lambda: _raw_set_real(s, "y", 0.5), "y is an output and cannot be set"),
                (lambda: _raw_set_real(s, "C_init", 0.5), "C_init is a fixed parameter"),
                (lambda k=k: _raw_do_step(s, k * s.h, 0.0), "h = 0, expected h > 0"),
                (lambda k=k: _raw_do_step(s, k * s.h, -0.01), "h = -0.01, expected h > 0"),
                (lambda k=k: _raw_do_step(s, (k + 3) * s.h, s.h), "expected 0.2"),
            ]
            saved = s.fmu.getFMUstate() if version == 2 else s.fmu.getFMUState()
            for call, reason in cases:
                before = len(s.messages)
                assert call() == 3  # fmi2Error / fmi3Error
                assert len(s.messages) == before + 1 and s.messages[-1][0] == 3
                assert reason in s.messages[-1][2], s.messages[-1][2]
                # the standard's error state: every later call is refused, naming the first error
                assert _raw_do_step(s, k * s.h, s.h) == 3
                assert "not allowed in the error state" in s.messages[-1][2]
                assert f"fmi{version}DoStep" in s.messages[-1][2] and reason in s.messages[-1][2]
                s.fmu.setFMUstate(saved) if version == 2 else s.fmu.setFMUState(saved)  # the way back
        ys.append(s.step(x))
    np.testing.assert_array_equal(np.array(ys), expected)  # the refused calls changed nothing
    with pytest.raises(HomeoError, match="wrong GUID/instantiationToken"):
        Session(path(version), guid="{00000000-1111-2222-3333-444444444444}")
    out = capfd.readouterr().out
    assert out == ""  # the unit prints nothing


def test_tunable_parameter_changes_take_effect_and_learning_off_freezes():
    xs = fixed_inputs(12, 200)
    s = Session(path(2), params=PARAMS)
    ctrl = Homeokinetic(12, 12, **PARAMS)
    for k, x in enumerate(xs):
        if k == 100:
            s.set("eps_C", 0.3)
            ctrl.set_param("eps_C", 0.3)
            s.set("learning", 0)
            ctrl.set_param("learning", 0)
            C_frozen = s.get("C")
        assert rel_err(s.step(x), ctrl.step(x)) <= 1e-12
    np.testing.assert_array_equal(s.get("C"), C_frozen)


def test_ldl_step_function_equals_numpy_rule():
    """The code-generated function object itself (LDL solves) against numpy, evaluated by CasADi."""
    from homeo.symbolic.homeokinetic import STEP_PARAMS
    from homeo.units.homeokinetic import step_function

    f = step_function(5, 3)
    ctrl = Homeokinetic(5, 3, C_init_noise=0.1, seed=1)
    rng = np.random.default_rng(0)
    for k in range(100):
        x = 0.5 * np.tanh(rng.standard_normal(5))
        st = ctrl.get_state()
        y = ctrl.step(x)
        out = f(
            st["C"],
            st["c"],
            st["D"],
            st["d"],
            st["x_prev"],
            st["y_prev"],
            x,
            *[ctrl.params[p] for p in STEP_PARAMS],
            1.0 if k >= 1 else 0.0,
        )
        assert rel_err(out[0].full(), ctrl.C) <= 1e-12 and rel_err(out[4].full().ravel(), y) <= 1e-12


@pytest.mark.parametrize("version", [2, 3])
def test_log_categories_are_honoured(version):
    quiet = Session(path(version))
    assert quiet.messages == []  # logging off: no event messages
    loud = Session(path(version), logging_on=True)
    assert any(cat == "logEvents" and "initialized at t = 0" in text for _, cat, text in loud.messages)
    loud.fmu.setDebugLogging(False, [])
    with pytest.raises(FMICallException):
        loud.fmu.setDebugLogging(True, ["logNoSuchCategory"])
    assert "unknown log category logNoSuchCategory" in loud.messages[-1][2]


def test_closed_loop_on_the_lag_plant_equals_numpy():
    """The 2 × 2 unit in the master's loop order (set x_k, doStep, read y, advance the plant) against
    the numpy controller in the same loop, 3000 steps with sensor noise: the loops stay together."""
    from sim.lag_plant import LagPlant

    plant_fmu, plant_np = LagPlant(n=2, seed=1), LagPlant(n=2, seed=1)
    unit, ctrl = Session(path(2, "Homeokinetic2"), h=0.02), Homeokinetic(2, 2)
    worst = 0.0
    for _ in range(3000):
        y_fmu = unit.step(plant_fmu.sense())
        y_np = ctrl.step(plant_np.sense())
        plant_fmu.advance(y_fmu)
        plant_np.advance(y_np)
        worst = max(worst, rel_err(y_fmu, y_np))
    assert worst <= 1e-12
    assert np.mean(np.diag(ctrl.C)) > 1.1  # the loop self-organised: C grew from C0 = I


def test_bench_command_prints_the_ratio():
    """The benchmark runs and reports unit and numpy side by side (its figures are not asserted)."""
    from homeo.fmu.step_bench import bench_fmu, format_bench

    r = bench_fmu(steps=50, repeats=1)
    text = format_bench(r)
    assert set(r.fmu_us) == {2, 3} and r.numpy_us > 0
    assert "numpy/unit" in text and "targets: unit ≤ 15 µs" in text
