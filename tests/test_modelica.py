"""Modelica plants become FMUs (homeo.modelica, homeo.units.modelica_plant, `homeo fmu build --modelica`).

Checked against independent computations: rumoca's own simulator (`Model.simulate`, its RK solver
at rtol 1e-10) and closed-form solutions. The FMUs integrate with RK4, 10 internal steps per
communication step of 0.02 s; the tolerances below are what that integrator reaches (its error
is ~1e-10 on these plants; 1e-7 leaves room for rumoca's own).
"""

import subprocess
import sys
from pathlib import Path

import fmpy
import fmpy.validation
import numpy as np
import pytest
import rumoca

from homeo.units.modelica_plant import PLANTS, build_modelica
from sim.cli import main

TOLERANCE = 1e-7
H = 0.02

OSCILLATOR = """model DrivenOscillator "a damped oscillator pushed by a force and by a clock"
  parameter Real w0(unit = "rad/s") = 3 "natural frequency";
  parameter Real zeta = 0.1 "damping ratio";
  parameter Real a = 0.5 "amplitude of the clock's push";
  parameter Real x0(unit = "m") = 0.2 "start position";
  input Real F(min = -2, max = 2, start = 0) "force per mass";
  output Real x(unit = "m", start = x0) "position";
  output Real v(unit = "m/s", start = 0) "velocity";
equation
  der(x) = v;
  der(v) = -w0 ^ 2 * x - 2 * zeta * w0 * v + F + a * sin(2 * time);
end DrivenOscillator;
"""


def reference(source, model, binding, t_end, names):
    """rumoca's simulate() of `model` with its inputs bound by `binding` (a modifier), at h."""
    wrapped = f"{source}\nmodel Reference\n  extends {model}({binding});\nend Reference;\n"
    m = rumoca.Session().loads(wrapped, model="Reference")
    r = m.simulate(t=(0, t_end), dt=H, config=rumoca.SimConfig(solver="rk-like", rtol=1e-10, atol=1e-12))
    t = np.asarray(r.time)
    keep = np.concatenate([[True], np.diff(t) > 0])  # event times appear twice
    return t[keep], {n: np.asarray(r[n])[keep] for n in names}


def run_fmu(path, t_end, start_values, names):
    r = fmpy.simulate_fmu(
        str(path),
        stop_time=t_end,
        output_interval=H,
        start_values=start_values,
        output=names,
        fmi_type="CoSimulation",
    )
    return r["time"], {n: r[n] for n in names}


def worst(t_ref, ref, t, got):
    return max(float(np.max(np.abs(np.interp(t, t_ref, ref[n]) - got[n]))) for n in ref)


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    """A .mo written here (not a shipped plant), built by the command line."""
    folder = tmp_path_factory.mktemp("oscillator")
    mo = folder / "DrivenOscillator.mo"
    mo.write_text(OSCILLATOR)
    assert main(["fmu", "build", "--modelica", str(mo), "--out", str(folder / "dist")]) == 0
    return folder / "dist"


@pytest.fixture(scope="module")
def plants(tmp_path_factory):
    """The shipped plants (fmus/plants/*.mo), FMI 2.0, built into a temporary folder."""
    dist = tmp_path_factory.mktemp("plants")
    for mo in sorted(PLANTS.glob("*.mo")):
        build_modelica(mo, dist=dist, build=dist / "build", versions=(2,))
    return dist / "fmi2"


@pytest.mark.parametrize("version", [2, 3])
def test_a_new_model_becomes_valid_fmus_that_match_rumoca(oscillator, version):
    path = oscillator / f"fmi{version}" / "DrivenOscillator.fmu"
    assert fmpy.validation.validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["x"].causality == "output" and by_name["x"].unit == "m"
    assert by_name["v"].description == "velocity" and by_name["F"].causality == "input"
    assert by_name["x"].description == "position (start value from the parameters)"
    assert by_name["w0"].variability == "tunable" and float(by_name["w0"].start) == 3.0
    assert by_name["v"].initial == "exact" and float(by_name["v"].start) == 0.0
    assert by_name["x"].initial == "calculated"  # its start is the parameter x0
    t_ref, ref = reference(OSCILLATOR, "DrivenOscillator", "F = 0.7, w0 = 2.5, x0 = -0.1", 5.0, ["x", "v"])
    t, got = run_fmu(path, 5.0, {"F": 0.7, "w0": 2.5, "x0": -0.1}, ["x", "v"])
    assert got["x"][0] == -0.1  # the start follows the parameter
    assert worst(t_ref, ref, t, got) < TOLERANCE


def test_fmu_check_passes_on_a_modelica_plant(oscillator):
    r = subprocess.run(
        [sys.executable, "-m", "sim.cli", "fmu", "check", *map(str, sorted(oscillator.glob("fmi*/*.fmu")))],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count("ok") == 2


def test_lag_plant_matches_the_closed_form(plants):
    """der(x) = (M y − x)/τ with constant y: x(t) = M y (1 − e^(−t/τ)) from x(0) = 0."""
    t, got = run_fmu(plants / "LagPlant.fmu", 1.0, {"y1": 0.5, "y2": -0.3, "tau": 0.1}, ["x1", "x2"])
    My = np.array([0.5 + 0.1 * -0.3, -0.3 + 0.1 * 0.5])
    for k, name in enumerate(("x1", "x2")):
        assert np.max(np.abs(got[name] - My[k] * (1 - np.exp(-t / 0.1)))) < 1e-9


def test_coupled_pendulums_match_rumoca(plants):
    source = (PLANTS / "CoupledPendulums.mo").read_text()
    names = ["phi[1]", "phi[2]", "omega[1]", "omega[2]"]
    t_ref, ref = reference(source, "CoupledPendulums", "u = {0.9, -0.4}", 4.0, names)
    t, got = run_fmu(plants / "CoupledPendulums.fmu", 4.0, {"u[1]": 0.9, "u[2]": -0.4}, names)
    assert np.ptp(got["phi[1]"]) > 0.5  # it swings
    assert worst(t_ref, ref, t, got) < TOLERANCE


def test_a_free_pendulum_spins_up_as_the_closed_form(plants):
    """Without gravity and spring, I ω' = τ − d ω: ω(t) = (τ/d)(1 − e^(−d t / I)), I = m l²."""
    params = {"g": 0.0, "k": 0.0, "u[1]": 1.0, "u[2]": -0.5}
    t, got = run_fmu(plants / "CoupledPendulums.fmu", 2.0, params, ["omega[1]", "omega[2]"])
    inertia, d, tau = 0.1 * 0.25**2, 0.01, 0.2
    for name, u in (("omega[1]", 1.0), ("omega[2]", -0.5)):
        exact = (tau * u / d) * (1 - np.exp(-d * t / inertia))
        assert np.max(np.abs(got[name] - exact)) < 1e-9


def test_servo_leg_matches_rumoca_and_settles_at_its_set_point(plants):
    source = (PLANTS / "ServoLeg.mo").read_text()
    names = ["q1", "q2", "w1", "w2"]
    t_ref, ref = reference(source, "ServoLeg", "y1 = 0.8, y2 = -0.6", 3.0, names)
    # The servos are stiff (the knee's ω ≈ 45 rad/s): 10 internal steps leave 1e-3 rad/s on the
    # velocities; the error falls as RK4's (h/n)⁴ (16× per halving), and 160 steps reach the tolerance.
    errors = {}
    for n in (10, 20, 160):
        t, got = run_fmu(plants / "ServoLeg.fmu", 3.0, {"y1": 0.8, "y2": -0.6, "internal_steps": n}, names)
        errors[n] = worst(t_ref, ref, t, got)
    assert 12 < errors[10] / errors[20] < 24 and errors[160] < TOLERANCE, errors
    # without gravity the servos' equilibrium is exactly the set-point limit·y
    _, still = run_fmu(plants / "ServoLeg.fmu", 20.0, {"y1": 0.8, "y2": -0.6, "g": 0.0}, ["q1", "q2"])
    assert abs(still["q1"][-1] - 0.8 * np.pi / 4) < 1e-9 and abs(still["q2"][-1] + 0.6 * np.pi / 4) < 1e-9


def test_an_array_size_is_set_at_build(tmp_path):
    built = build_modelica(
        PLANTS / "CoupledPendulums.mo", overrides={"N": 3}, dist=tmp_path, build=tmp_path, versions=(2,)
    )
    md = fmpy.read_model_description(str(built[0].path))
    assert [v.name for v in md.modelVariables if v.causality == "output"] == ["phi[1]", "phi[2]", "phi[3]"]


BAD = {
    "syntax": (
        "model Broken\n  Real x(start = 1)\nequation\n  der(x) = -x;\nend Broken;\n",
        "Broken.mo:3:1: Modelica syntax error: unexpected `equation`",
    ),
    "algebraic output": (
        "model Algebraic\n  Real x(start = 1);\n  output Real y;\nequation\n  der(x) = -x;\n  y = 2 * x;\n"
        "end Algebraic;\n",
        "an algebraic variable or output",
    ),
    "when": (
        "model Sampled\n  Real x(start = 1);\n  discrete Real z(start = 0);\nequation\n  der(x) = -x + z;\n"
        "  when sample(0, 0.1) then\n    z = pre(z) + 1;\n  end when;\nend Sampled;\n",
        "an event (`when`",
    ),
    "initial equation": (
        "model Started\n  output Real x;\ninitial equation\n  x = 2;\nequation\n  der(x) = -x;\nend Started;\n",
        "an `initial equation` section",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_modelica_is_one_line_and_writes_nothing(tmp_path, case, capsys):
    source, expected = BAD[case]
    name = source.split()[1]
    mo = tmp_path / f"{name}.mo"
    mo.write_text(source)
    out = tmp_path / "dist"
    assert main(["fmu", "build", "--modelica", str(mo), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and str(mo) in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_a_missing_file_and_an_unknown_parameter_are_one_line(tmp_path, capsys):
    assert main(["fmu", "build", "--modelica", str(tmp_path / "Nope.mo"), "--out", str(tmp_path / "d")]) == 2
    assert "Modelica file not found" in capsys.readouterr().err
    mo = PLANTS / "LagPlant.mo"
    assert main(["fmu", "build", "--modelica", str(mo), "--set", "M=3", "--out", str(tmp_path / "d")]) == 2
    assert "has no parameter 'M'" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_shipped_plants_load_each_from_its_own_text():
    """Every plant is one model in one file named after it (rumoca reads each from its text)."""
    files = sorted(p.name for p in Path(PLANTS).glob("*.mo"))
    assert files == ["CoupledPendulums.mo", "LagPlant.mo", "ServoLeg.mo"]
