"""The command line prints its verification and reports user mistakes in one line."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True)


def test_gradcheck_prints_table_within_tolerance():
    r = run("gradcheck")
    assert r.returncode == 0, r.stderr
    assert "(18, 12)" in r.stdout and "ok: tolerance 1e-8" in r.stdout
    worst = float(r.stdout.split("worst relative error ")[1].split()[0])
    assert worst <= 1e-8
