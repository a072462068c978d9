"""The faster CasADi templates of fmus/glue/casadi_kernels.c (issue 15) give the same bits as
CasADi's own: the homeokinetic step generated both ways, compiled with the units' flags, driven
through the same chained steps (ordinary ones, zero clip bounds, NaN and infinite sensors), prints
the same outputs; a template CasADi changed is refused at generation."""

import shutil
import subprocess
from pathlib import Path

import pytest

from homeo.errors import HomeoError
from homeo.fmu import generate
from homeo.fmu.build import CFLAGS
from homeo.symbolic.homeokinetic import controller_step

HERE = Path(__file__).parent

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _run(tmp, files, n, m, steps):
    for name, text in files.items():
        (tmp / name).write_text(text)
    exe = tmp / "driver"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")]
    sources = [str(HERE / "kernels_driver.c"), str(tmp / "homeokinetic_step.c")]
    subprocess.run(["gcc", *flags, "-I", str(tmp), *sources, "-lm", "-o", str(exe)], check=True)
    run = subprocess.run([str(exe), str(n), str(m), str(steps)], check=True, capture_output=True, text=True)
    return run.stdout


@pytest.mark.parametrize("n, m", [(12, 12), (5, 3), (18, 18)])
def test_replaced_templates_give_the_same_bits(tmp_path, n, m):
    f = controller_step(n, m, "MX", linsol="ldl")
    theirs, ours = tmp_path / "casadi", tmp_path / "kernels"
    theirs.mkdir()
    ours.mkdir()
    plain, fast = generate.casadi_code(f, fast=False), generate.casadi_code(f)
    assert plain["homeokinetic_step.c"] != fast["homeokinetic_step.c"]
    a = _run(theirs, plain, n, m, 600)
    b = _run(ours, fast, n, m, 600)
    assert len(a.splitlines()) > 600
    assert a == b


def test_every_replacement_is_used_by_the_homeokinetic_step():
    text = generate.casadi_code(controller_step(12, 12, "MX", linsol="ldl"))["homeokinetic_step.c"]
    for name, (_, replacement) in generate.kernels().items():
        assert replacement in text, name


def test_a_changed_template_is_refused():
    text = generate.casadi_code(controller_step(3, 3, "MX", linsol="ldl"), fast=False)["homeokinetic_step.c"]
    changed = text.replace("casadi_int i, j, k;\n  if (tr) {", "casadi_int i, j, k;\n  if (tr != 0) {", 1)
    assert changed != text
    with pytest.raises(HomeoError, match="template of casadi_mtimes_dense has sha256"):
        generate.fast_kernels(changed, "homeokinetic_step.c")
