"""`homeo fmu build --unit FILE.py`: a unit declared and written outside homeo (notebook 11) is built
by the same generator, glue and compiler as homeo's own, checked, and every mistake in the user's
files is one line on stderr naming the file (exit status 2)."""

import textwrap

import pytest

from homeo.fmu.check import check_fmu
from sim.cli import main

DECLARATION = """
from homeo.fmu.variables import Unit, Variable


def declare():
    return Unit(
        name="{name}",
        model="{model}",
        description="y = k x, a test unit written outside homeo",
        variables=(
            Variable("x", "input", "continuous", "sensors", shape=(3,), start=0.0),
            Variable("y", "output", "discrete", "y = k x", shape=(3,)),
            Variable("k", "parameter", "tunable", "gain", start=0.5, low=-10.0, high=10.0),
        ),
        sizes={{"n": 3, "m": 3}},
        step_rule="any",
    )
"""
MODEL_H = """
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H
#include "config.h"
typedef struct { int unused; } ModelState;
typedef struct { int unused; } ModelScratch;
#endif
"""
MODEL_C = """
#include "unit.h"
void model_initialize(Variables *v, ModelState *s) { (void)v; (void)s; }
int model_step(Variables *v, ModelState *s, ModelScratch *w, uint64_t k, char *why, size_t n) {
    (void)s; (void)w; (void)k; (void)why; (void)n;
    for (int i = 0; i < UNIT_N; i++) v->y[i] = v->k * v->x[i];
    return 0;
}
"""


def write_unit(folder, name="Gain", model="c_model", declaration=None, model_c=MODEL_C):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "declaration.py").write_text(declaration or DECLARATION.format(name=name, model=model))
    model_dir = folder / model
    model_dir.mkdir(exist_ok=True)
    (model_dir / "model.h").write_text(MODEL_H)
    if model_c is not None:
        (model_dir / "model.c").write_text(model_c)
    return folder / "declaration.py"


def test_a_unit_from_a_user_folder_is_built_beside_it_checked_and_runs(tmp_path, capsys):
    path = write_unit(tmp_path / "mine")
    assert main(["fmu", "build", "--unit", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    fmus = [tmp_path / "mine" / "dist" / f"fmi{v}" / "Gain.fmu" for v in (2, 3)]
    assert out == [f"built   {p}" for p in fmus]
    assert main(["fmu", "build", "--unit", str(path)]) == 0  # incremental, as homeo's own units
    assert capsys.readouterr().out.splitlines() == [f"current {p}" for p in fmus]
    for p in fmus:
        verdict = check_fmu(p)
        assert verdict.ok, verdict.line()
        assert "ports (controller, 3 → 3)" in verdict.line()

    import fmpy

    result = fmpy.simulate_fmu(
        str(fmus[0]),
        stop_time=0.05,
        output_interval=0.01,
        start_values={"k": 2.0},
        input=_inputs(fmpy),
        output=["y[1]", "y[3]"],
    )
    assert result["y[1]"][-1] == pytest.approx(2.0 * 0.25)  # the user's C ran: y = k x
    assert result["y[3]"][-1] == pytest.approx(2.0 * -0.5)


def _inputs(fmpy):
    import numpy as np

    rows = [(t, 0.25, 0.0, -0.5) for t in (0.0, 1.0)]
    return np.array(rows, dtype=[("time", float), ("x[1]", float), ("x[2]", float), ("x[3]", float)])


def test_out_chooses_the_folder(tmp_path, capsys):
    path = write_unit(tmp_path / "mine")
    assert main(["fmu", "build", "--unit", str(path), "--out", str(tmp_path / "elsewhere")]) == 0
    assert (tmp_path / "elsewhere" / "fmi2" / "Gain.fmu").is_file()
    assert not (tmp_path / "mine" / "dist").exists()


BROKEN = {
    "missing file": (None, "file not found"),
    "not python": ("declaration.txt", "expected a Python file (.py) with a declare() function"),
    "syntax error": ("def declare(:\n", "syntax error at line 1"),
    "import fails": ("import no_such_module_here\n", "importing it raised ModuleNotFoundError"),
    "no declare": ("x = 1\n", "defines no declare() function"),
    "declare raises": (
        "def declare():\n    return 1 / 0\n",
        "declare() raised ZeroDivisionError: division by zero",
    ),
    "wrong return": (
        "def declare():\n    return 'Gain'\n",
        "declare() returned str; expected a homeo.fmu.variables.Unit",
    ),
    "bad declaration": (
        DECLARATION.format(name="my gain", model="c_model"),
        "unit name 'my gain': expected a C identifier",
    ),
    "no model folder": (DECLARATION.format(name="Gain", model="nowhere"), "model folder"),
}


@pytest.mark.parametrize("case", BROKEN, ids=list(BROKEN))
def test_a_mistake_in_the_users_files_is_one_line(tmp_path, capsys, case):
    text, words = BROKEN[case]
    path = write_unit(tmp_path)
    if text is None:
        path = tmp_path / "nope.py"
    elif text.endswith(".txt"):
        path = tmp_path / text
        path.write_text("")
    else:
        path.write_text(textwrap.dedent(text))
    assert main(["fmu", "build", "--unit", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"homeo fmu: --unit {path}: "), err
    assert words in err, err
    assert not (tmp_path / "dist").exists()


def test_a_model_folder_without_model_c_is_named(tmp_path, capsys):
    path = write_unit(tmp_path, model_c=None)
    assert main(["fmu", "build", "--unit", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "model.c not found in" in err, err


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--modelica", "plant.mo"], "--unit and --modelica: build one at a time"),
        (["--set", "N=4"], "--set and --model apply to --modelica only"),
    ],
)
def test_options_of_the_modelica_build_are_refused_with_a_unit(tmp_path, capsys, extra, words):
    path = write_unit(tmp_path)
    assert main(["fmu", "build", "--unit", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
