"""The faster CasADi templates of fmus/glue/casadi_kernels.c give the same bits as
CasADi's own: the homeokinetic step generated both ways, compiled with the units' flags, driven
through the same chained steps (ordinary ones, zero clip bounds, NaN and infinite sensors), prints
the same outputs; a template CasADi changed is refused at generation. The fast code also factorises
a matrix solved twice once (`generate.share_factorisations`), so the bits compared cover it too."""

import re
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


def test_a_matrix_solved_twice_is_factorised_once():
    """The step solves with RRᵀ + λI forward and in the adjoint (and with DᵀD + λI once): three
    solves, two factorisations after `share_factorisations`; the bits are compared above."""
    f = controller_step(12, 12, "MX", linsol="ldl")
    plain, fast = (generate.casadi_code(f, fast=b)["homeokinetic_step.c"] for b in (False, True))
    assert plain.count("casadi_ldl(casadi_s") == 3
    assert fast.count("casadi_ldl(casadi_s") == 2 and fast.count("casadi_ldl_solve(rr") == 3


def test_a_solve_after_a_write_to_its_matrix_factorises_again():
    text = generate.casadi_code(controller_step(3, 3, "MX", linsol="ldl"))["homeokinetic_step.c"]
    first = text.index("lt_shared1[")
    matrix = text[text.rindex("ss = ", 0, first) + 5 : text.index(";", text.rindex("ss = ", 0, first))]
    plain = generate.casadi_code(controller_step(3, 3, "MX", linsol="ldl"), fast=False)["homeokinetic_step.c"]
    solves = [m.start() for m in re.finditer(rf"  ss = {matrix};\n", plain)]
    assert len(solves) == 2
    written = plain[: solves[1]] + f"  {matrix}[0] = 1.;\n" + plain[solves[1] :]
    assert generate.share_factorisations(written).count("casadi_ldl(casadi_s") == 3
    assert generate.share_factorisations(plain).count("casadi_ldl(casadi_s") == 2
