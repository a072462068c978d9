"""The repository keeps itself clean: `make lint` (ruff lint and format, notebooks without outputs)
passes on the tree, and the offline pre-commit hooks of .pre-commit-config.yaml fix what they find."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import require_tool

ROOT = Path(__file__).parent.parent
BIN = Path(sys.prefix) / "bin"


def run(*cmd, cwd=ROOT, env=None):
    return subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env)


def test_ruff_lint_is_clean():
    r = run(BIN / "ruff", "check", ".")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr


def test_ruff_format_is_clean():
    r = run(BIN / "ruff", "format", "--check", ".")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr


def test_notebooks_have_no_outputs_for_nbstripout():
    r = run(BIN / "nbstripout", "--keep-id", "--verify", *sorted(ROOT.glob("notebooks/*.ipynb")))
    assert r.returncode == 0, r.stdout + r.stderr


def notebook_with_output():
    """A one-cell notebook that has been run: an output and an execution count."""
    cell = {
        "cell_type": "code",
        "id": "c00",
        "metadata": {},
        "execution_count": 3,
        "source": ["print(1)"],
        "outputs": [{"output_type": "stream", "name": "stdout", "text": ["1\n"]}],
    }
    meta = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    return {"cells": [cell], "metadata": meta, "nbformat": 4, "nbformat_minor": 5}


def test_pre_commit_hooks_run_offline_and_fix(tmp_path):
    """In a scratch repository with this project's configuration: the hooks reformat a badly
    formatted file, drop an unused import and strip a notebook's outputs, with no network."""
    require_tool("git", "pre-commit works on a git repository")
    repo = tmp_path / "repo"
    repo.mkdir()
    for name in (".pre-commit-config.yaml", "pyproject.toml"):
        shutil.copy(ROOT / name, repo / name)
    (repo / ".venv").symlink_to(sys.prefix)
    (repo / "bad.py").write_text("import os\nx = {  'a':1 }\n")
    (repo / "nb.ipynb").write_text(json.dumps(notebook_with_output(), indent=1) + "\n")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    assert run("git", "init", "-q", cwd=repo).returncode == 0
    assert (
        run(
            *git, "add", "bad.py", "nb.ipynb", ".pre-commit-config.yaml", "pyproject.toml", cwd=repo
        ).returncode
        == 0
    )
    env = {"PATH": f"{BIN}:/usr/bin:/bin", "HOME": str(tmp_path), "PRE_COMMIT_HOME": str(tmp_path / "cache")}
    r = run(BIN / "pre-commit", "run", "--all-files", cwd=repo, env=env)
    assert r.returncode == 1, r.stdout + r.stderr  # files were changed: the commit would stop
    assert (repo / "bad.py").read_text() == 'x = {"a": 1}\n'
    nb = json.loads((repo / "nb.ipynb").read_text())
    assert nb["cells"][0]["outputs"] == [] and nb["cells"][0]["execution_count"] is None
    assert nb["cells"][0]["id"] == "c00"
    again = run(BIN / "pre-commit", "run", "--all-files", cwd=repo, env=env)
    assert again.returncode == 0, again.stdout + again.stderr  # fixed: now it passes
