"""PyBullet's console lines never reach a notebook cell, a page or a terminal.

The Bullet library prints from C: its build time on stderr when pybullet is imported and "argv[0]="
on stdout when a client connects. In a Jupyter kernel fd 1 and fd 2 are pipes that ipykernel
forwards into the cell's output (while `sys.stdout.fileno()` is a copy of the kernel's original
stdout), so those lines appeared on every executed page until `sim.hexapod` silenced the
descriptors themselves. Each test first shows that the line does appear without the silencing, so
a pass is not the absence of something that never happens.
"""

import subprocess
import sys

import nbformat
import pytest
from nbclient import NotebookClient

NOISE = ("argv[0]=", "pybullet build time")


# C's stdout is block-buffered on a pipe and ipykernel forwards the pipes from a thread: the cell
# flushes C's buffers and waits a little, so whatever was printed has reached the cell's output.
SETTLE = "\nimport ctypes, time\nctypes.CDLL(None).fflush(None)\ntime.sleep(1.0)"


def _kernel_outputs(tmp_path, source):
    """The text a cell running `source` shows, in a kernel that forwards fd 1 and 2 as Jupyter Lab's and
    myst-nb's do (ipykernel skips that when it sees PYTEST_CURRENT_TEST, so the kernel is started
    without it)."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source + SETTLE)])
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("PYTEST_CURRENT_TEST", raising=False)
        NotebookClient(
            nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
        ).execute()
    return "".join(o.get("text", "") for o in nb.cells[0].outputs if o.output_type == "stream")


def test_a_bare_connection_prints_in_a_kernel_and_the_hexapods_does_not(tmp_path):
    bare = _kernel_outputs(
        tmp_path,
        "import pybullet\n"
        "from pybullet_utils.bullet_client import BulletClient\n"
        "c = BulletClient(connection_mode=pybullet.DIRECT)  # what sim.hexapod.Hexapod connects with\n"
        "print('connected')",
    )
    assert "argv[0]=" in bare and "pybullet build time" in bare, bare  # what there is to silence
    quiet = _kernel_outputs(
        tmp_path,
        "from sim.hexapod import Hexapod, PhysicsParams\n"
        "print('before')\n"
        "h = Hexapod(physics=PhysicsParams(settle_time=0.0))\n"
        "h2 = Hexapod(physics=PhysicsParams(settle_time=0.0))\n"
        "h.close(); h2.close()\n"
        "print('after')",
    )
    assert not any(n in quiet for n in NOISE), quiet
    assert quiet == "before\nafter\n", quiet  # the cell's own prints survive, in order


def test_a_script_connecting_prints_only_its_own_lines():
    code = (
        "import sys\n"
        "print('before', flush=False)\n"
        "from sim.hexapod import Hexapod, PhysicsParams\n"
        "h = Hexapod(physics=PhysicsParams(settle_time=0.0))\n"
        "h.close()\n"
        "print('after')\n"
        "print('err', file=sys.stderr)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "before\nafter\n", r.stdout
    assert r.stderr == "err\n", r.stderr
