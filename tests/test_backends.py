"""FMUs by default, numpy as the reference: every rule as a unit of either backend through the one
adapter, the same numbers on the same inputs, and each figure family in fast mode on both backends
within the tolerances of docs/backends.md."""

import numpy as np
import pytest

from homeo.errors import HomeoError
from homeo.linear_controller import designed_matrix, normalise
from sim.backends import make_unit

pytestmark = pytest.mark.usefixtures("built_units")  # tests/conftest.py: homeo's units, built once

# (rule, n, params, role): every rule the experiments run, with parameters by the rule's names
RULES = [
    ("linear_controller", 12, {"P": normalise(designed_matrix(), 2.0), "gamma": 0.3}, "controller"),
    ("homeokinetic", 12, {"eps_C": 0.1, "seed": 5}, "controller"),
    ("homeokinetic", 2, {"eps_C": 0.2, "eps_A": 0.1, "seed": 3}, "controller"),
    ("homeokinetic_legs", 12, {"eps_C": 0.2, "C_init_noise": 0.1, "seed": 5}, "controller"),
    ("actor_critic", 2, {"grid": 7, "phase": 0, "seed": 4, "dt": 0.01}, "observer"),
    ("correlation", 12, {"lag": 3, "tau_W": 50.0, "eps_W": 0.01}, "observer"),
]
LOCALS = {
    "linear_controller": (),
    "homeokinetic": ("C", "c"),
    "homeokinetic_legs": ("C", "c"),
    "actor_critic": ("W_A", "w_V"),
    "correlation": ("W", "W_bar"),
}


def rel_err(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("rule, n, params, role", RULES, ids=[f"{r[0]}{r[1]}" for r in RULES])
def test_each_rule_as_fmu_and_as_numpy_unit_gives_the_same_numbers(rule, n, params, role):
    """Same inputs through the master's interface (set_inputs, do_step, outputs, read_local): the
    FMU and the numpy rule in `NumpyUnit` agree to 1e-12 (relative to max(1, |numpy|), as the unit
    tests measure) over 300 steps."""
    if (
        rule == "actor_critic"
    ):  # the FMU backend's unit is sim.units.ActorCriticFmu (no grid: it is built 7 × 7)
        from sim.experiments.low_dim import ACTOR_CRITIC

        params = {**ACTOR_CRITIC, **params}
        fmu = make_unit(rule, n, n, {k: v for k, v in params.items() if k != "grid"}, "fmu", role=role)
    else:
        fmu = make_unit(rule, n, n, params, "fmu", role=role)
    ref = make_unit(rule, n, n, params, "numpy", role=role)
    rng = np.random.default_rng(1)
    worst = 0.0
    try:
        for k in range(300):
            x = 0.6 * np.sin(0.07 * k + np.arange(n)) + 0.05 * rng.standard_normal(n)  # a slow pattern
            y, r = np.tanh(np.cos(0.07 * k + np.arange(n))), np.sin(0.01 * k) + 0.3 * rng.standard_normal()
            for unit in (fmu, ref):
                unit.set_inputs(x, y if role == "observer" else None, r)
                unit.do_step(k * 0.01, 0.01)
            if role == "controller":
                worst = max(worst, rel_err(fmu.outputs, ref.outputs))
            if k % 50 == 49:
                for name in LOCALS[rule]:
                    worst = max(worst, np.max(np.abs(fmu.read_local(name) - ref.read_local(name))))
    finally:
        fmu.close()
    assert worst <= 1e-12
    assert ref.outputs.size == (n if role == "controller" else 0)


def test_tunable_parameters_change_both_backends_during_the_run():
    P, H = normalise(designed_matrix(), 2.0), np.random.default_rng(0).standard_normal((12, 12))
    units = [make_unit("linear_controller", 12, 12, {"P": P, "gamma": 0.0}, b) for b in ("fmu", "numpy")]
    x = np.linspace(-0.5, 0.5, 12)
    outs = []
    for unit in units:
        unit.set_parameter("H", H)
        unit.set_parameter("gamma", 0.25)
        unit.set_inputs(x)
        unit.do_step(0.0, 0.02)
        outs.append(unit.outputs.copy())
        unit.close()
    np.testing.assert_allclose(outs[0], np.tanh((0.75 * P + 0.25 * H) @ x), atol=1e-14)
    np.testing.assert_allclose(outs[1], outs[0], atol=1e-14)


def test_bad_backend_and_sizes_are_one_line_errors(tmp_path):
    with pytest.raises(HomeoError, match="backend 'c': expected one of fmu, numpy"):
        make_unit("homeokinetic", 2, 2, backend="c")
    with pytest.raises(HomeoError, match="no unit is built for 3 × 3"):
        make_unit("homeokinetic", 3, 3)
    with pytest.raises(HomeoError, match=r"Mine.fmu: no such FMU file \(the homeokinetic unit"):
        make_unit("homeokinetic", 2, 2, fmu=tmp_path / "Mine.fmu")


# ---------------------------------------------------------------------------------------------
# Each figure family in fast mode on both backends (docs/backends.md states the tolerances)
# ---------------------------------------------------------------------------------------------

SPEED_TOL = 0.15  # m/s: mean speeds and their interval ends
MATRIX_TOL = 0.05  # rad, and the rotation sense (dimensionless): properties of a learned H
EXACT = ("upright", "is_tripod", "sign_agreement", ".lag", "walks")  # outcomes that must be equal


def _flat(d, key=""):
    """(dotted key, value) of every number and flag in a nested summary."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _flat(v, f"{key}.{k}")
    elif isinstance(d, (list, tuple)) and len(d) == 2 and all(isinstance(v, float) for v in d):
        yield from ((f"{key}[{i}]", v) for i, v in enumerate(d))
    elif isinstance(d, (bool, int, float, np.generic)):
        yield key, d


def _tolerance(key):
    if any(s in key for s in EXACT):
        return 0.0
    if "speed" in key or "ci95" in key:
        return SPEED_TOL
    if "leading_angle" in key or "rotation_sense" in key:
        return MATRIX_TOL
    return None  # foot-phase correlations of loops that do not walk, counts of windows: not compared


def compare(a, b):
    """The keys of two figure summaries that differ by more than their tolerance."""
    b = dict(_flat(b))
    out = []
    for key, va in _flat(a):
        tol = _tolerance(key)
        va, vb = float(va), float(b[key])
        if tol is not None and not (abs(va - vb) <= tol or (np.isnan(va) and np.isnan(vb))):
            out.append((key, va, vb))
    return out


@pytest.mark.parametrize("name", ["fig4", "fig9"])
def test_high_dimensional_figure_on_fmus_and_on_numpy_agree_in_fast_mode(name):
    """fig4 runs every unit of the family (designed P, both homeokinetic explorations, the learner,
    the learned matrices in closed loop), fig9 the LinearController with γ and H changed during the
    run next to the CorrelationLearner observing."""
    from sim.experiments.correlation import make_config
    from sim.experiments.registry import experiment

    run = experiment(name).run
    fmu, ref = (run(make_config(True, backend=b))["summary"] for b in ("fmu", "numpy"))
    assert compare(fmu, ref) == []
    assert fmu != ref  # two realisations: the contacts amplify the last bits (docs/backends.md)


def test_low_dimensional_fig2_on_fmus_and_on_numpy():
    """Fig. 2's observers do not act: with the same driver the ActorCritic2 unit and the numpy rule
    learn the same maps to 1e-12; with the numpy driver too, the exploration is another realisation
    and the maps agree within the tolerance of docs/backends.md."""
    from dataclasses import replace

    from sim.experiments.fig2 import Fig2Config, fig2, summarise

    def run(learner, driver):
        c = Fig2Config.fast()
        return summarise(
            fig2(replace(c, task=replace(c.task, backends={"homeokinetic": driver, "actor_critic": learner})))
        )

    fmu, mixed, ref = run("fmu", "fmu"), run("numpy", "fmu"), run("numpy", "numpy")
    for r in ("lift", "speed"):
        a, b, c = fmu["rewards"][r], mixed["rewards"][r], ref["rewards"][r]
        assert a["flipped_centres"] == b["flipped_centres"] == c["flipped_centres"]
        assert abs(a["fit_error"] - b["fit_error"]) <= 1e-12
        np.testing.assert_allclose(a["V_range"], b["V_range"], atol=1e-12)
        assert abs(a["fit_error"] - c["fit_error"]) <= 0.01
        np.testing.assert_allclose(a["V_range"], c["V_range"], atol=0.01)


def test_low_dimensional_runs_on_fmus_and_on_numpy_agree():
    """Fig. 3's runs (condition R: the actor-critic drives from t = 0; H: pre-training, switch, RL)
    on the FMUs (the default) and on numpy: the same switch, propagation and direction, window
    speeds within 0.05 m/s (docs/backends.md; fast fig3 measured ≤ 0.01 m/s)."""
    from sim.experiments.low_dim import LowDimConfig, run_condition

    for condition in ("R", "H"):
        fmu = run_condition(LowDimConfig(duration=15.0, pretrain=5.0), 1, condition)
        ref = run_condition(
            LowDimConfig(
                duration=15.0, pretrain=5.0, backends=dict.fromkeys(("homeokinetic", "actor_critic"), "numpy")
            ),
            1,
            condition,
        )
        assert (fmu.switch_time, fmu.flipped) == (ref.switch_time, ref.flipped)
        assert np.max(np.abs(fmu.v5 - ref.v5)) <= 0.05
        assert np.array_equal(fmu.W_A_init, ref.W_A_init)


def test_bench_experiment_times_both_backends_and_prints_the_ratio(capsys):
    from sim.cli import main

    assert main(["bench", "experiment", "--figure", "fig9", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "homeo reproduce fig9 (fast mode, seed 0)" in out
    assert "FMU backend" in out and "numpy backend" in out and "ratio numpy / FMU" in out


# ---------------------------------------------------------------------------------------------
# A foreign FMU swapped into an experiment
# ---------------------------------------------------------------------------------------------

GUID = "{6f2c1a40-0000-4000-8000-00000000f012}"


def foreign_description(n=12):
    """modelDescription.xml of tests/units/foreign_linear.c: x[1..n], y[1..n], tunable H[i,j]."""
    rows = [
        f'<ScalarVariable name="x[{i}]" valueReference="{i - 1}" causality="input" '
        f'variability="continuous"><Real start="0"/></ScalarVariable>'
        for i in range(1, n + 1)
    ]
    rows += [
        f'<ScalarVariable name="y[{i}]" valueReference="{n + i - 1}" causality="output" '
        f'variability="continuous" initial="calculated"><Real/></ScalarVariable>'
        for i in range(1, n + 1)
    ]
    rows += [
        f'<ScalarVariable name="H[{i},{j}]" valueReference="{2 * n + n * (i - 1) + j - 1}" '
        f'causality="parameter" variability="tunable"><Real start="0"/></ScalarVariable>'
        for i in range(1, n + 1)
        for j in range(1, n + 1)
    ]
    outputs = "".join(f'<Unknown index="{n + i}"/>' for i in range(1, n + 1))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" '
        f'modelName="ForeignLinear" guid="{GUID}" generationTool="tests/test_backends.py, by hand">'
        '<CoSimulation modelIdentifier="ForeignLinear"/>'
        f"<ModelVariables>{''.join(rows)}</ModelVariables>"
        f"<ModelStructure><Outputs>{outputs}</Outputs></ModelStructure></fmiModelDescription>"
    )


@pytest.fixture(scope="module")
def foreign_fmu(tmp_path_factory):
    """tests/units/foreign_linear.c compiled with gcc against FMPy's copy of the FMI 2.0 headers
    and zipped with its modelDescription: a unit neither homeo's generator nor its glue made."""
    import shutil
    import subprocess
    import zipfile
    from pathlib import Path

    from homeo.fmu.build import fmi_headers

    if shutil.which("gcc") is None:
        pytest.fail("gcc is not installed; the README's prerequisites name it", pytrace=False)
    tmp = tmp_path_factory.mktemp("foreign")
    source = Path(__file__).parent / "units" / "foreign_linear.c"
    lib = tmp / "ForeignLinear.so"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O2",
            "-shared",
            "-fPIC",
            f"-I{fmi_headers()}",
            str(source),
            "-o",
            str(lib),
            "-lm",
        ],
        check=True,
        capture_output=True,
    )
    path = tmp / "ForeignLinear.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", foreign_description())
        z.write(lib, "binaries/linux64/ForeignLinear.so")
        z.write(source, "sources/foreign_linear.c")
    return path


def test_a_foreign_fmu_swapped_into_an_experiment_runs_it(foreign_fmu, tmp_path):
    """An experiment file naming a hand-written FMU in `[units.linear_controller] fmu` (a path
    relative to the file) runs fig5 (fast) with it in place of homeo's LinearController: every
    closed loop of the figure goes through it, meta.json records it, and since it sums H x in the
    same order as homeo's unit the numbers are the same."""
    import json
    import shutil

    from sim.experiments.reproduce import reproduce_correlation

    mine = tmp_path / "mine"
    mine.mkdir()
    shutil.copy(foreign_fmu, mine / "Foreign.fmu")
    (mine / "fig5_foreign.toml").write_text('[units.linear_controller]\nfmu = "Foreign.fmu"\n')
    ours = reproduce_correlation("fig5", out=tmp_path / "ours", fast=True)[1]
    folder, theirs, _ = reproduce_correlation(
        "fig5", out=tmp_path / "theirs", fast=True, config=mine / "fig5_foreign.toml"
    )
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["units"]["linear_controller12"]["fmu"] == str((mine / "Foreign.fmu").resolve())
    assert meta["units"]["linear_controller12"]["model_identifier"] == "ForeignLinear"
    assert meta["units"]["homeokinetic12"]["model_identifier"] == "Homeokinetic"
    assert theirs["designed"]["mean_speed"] > 0.5  # the designed P walks on the foreign unit
    assert json.dumps(theirs, sort_keys=True) == json.dumps(ours, sort_keys=True)


def test_a_missing_foreign_fmu_is_one_line(tmp_path):
    from sim.experiments.reproduce import reproduce_correlation

    with pytest.raises(HomeoError, match=r"fmu_linear_controller: file not found: .*Mine.fmu$"):
        reproduce_correlation(
            "fig9", out=tmp_path, fast=True, settings=[f"fmu_linear_controller={tmp_path}/Mine.fmu"]
        )
