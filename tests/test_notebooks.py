"""Every notebook of the series runs top to bottom, headless, in fast mode; none is committed with
outputs; notebooks stay thin (functions are defined only in cells tagged as exercises); and the
documentation site, built with warnings as errors, renders the executed notebooks and covers the code.

The notebooks are executed with nbclient (what nbmake and myst-nb use), each in a fresh kernel whose
working directory is a temporary folder: a notebook must not depend on where it is started from.
The site is built once, from a copy of docs/ whose tutorials are the executed copies, with myst-nb's
execution off: each notebook runs once in the suite, yet the pages are checked with their outputs
(figures, animations, tables) as `make docs` renders them.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

from sim.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT = 600
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import homeo_docs  # noqa: E402


class Executed:
    """Executes each notebook at most once (on first request) and keeps the executed copy."""

    def __init__(self, folder, scratch):
        self.folder, self.scratch, self.errors = folder, scratch, {}

    def __call__(self, path):
        if path.name not in self.errors:
            nb = nbformat.read(path, as_version=4)
            work = self.scratch / path.stem
            work.mkdir()
            with pytest.MonkeyPatch.context() as mp:
                mp.setenv("HOMEO_FAST", "1")
                mp.setenv("MPLBACKEND", "Agg")
                mp.setenv("OMP_NUM_THREADS", "1")
                mp.setenv("HOMEO_PROGRESS", "0")  # no progress widgets in the pages built from these
                try:
                    NotebookClient(
                        nb,
                        timeout=CELL_TIMEOUT,
                        kernel_name="python3",
                        resources={"metadata": {"path": str(work)}},
                    ).execute()
                    self.errors[path.name] = None
                except CellExecutionError as e:
                    self.errors[path.name] = str(e)[-4000:]
            nbformat.write(nb, self.folder / path.name)
        return self.errors[path.name]


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    return Executed(tmp_path_factory.mktemp("executed"), tmp_path_factory.mktemp("cwd"))


def test_there_is_a_series():
    names = [p.name for p in NOTEBOOKS]
    assert names, "no notebooks"
    assert all(n[:2].isdigit() and n[2] == "_" for n in names), names
    assert len({n[:2] for n in names}) == len(names), "two notebooks share a number"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name} cell {i} has outputs: clear them before committing"
            assert cell.execution_count is None, f"{path.name} cell {i} has an execution count"
    assert "widgets" not in nb.metadata, f"{path.name} carries widget state"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_thin_functions_live_in_the_library(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        # A %%writefile cell writes a file of the reader's own (lesson 11's unit declaration), not
        # a helper of the notebook: it is the code the lesson teaches the reader to write.
        if cell.source.startswith("%%writefile"):
            continue
        if cell.cell_type == "code" and "exercise" not in cell.metadata.get("tags", []):
            defs = [line for line in cell.source.splitlines() if line.lstrip().startswith(("def ", "class "))]
            assert not defs, f"{path.name} cell {i} defines {defs[0].strip()!r}: move it into homeo/ or sim/"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_runs_top_to_bottom_in_fast_mode(path, executed):
    error = executed(path)
    assert error is None, error
    nb = nbformat.read(executed.folder / path.name, as_version=4)
    shown = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert shown, f"{path.name} shows nothing"


# ---------------------------------------------------------------------------------------------
# The documentation site, with the executed notebooks as its tutorials
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def site(tmp_path_factory, executed):
    for path in NOTEBOOKS:
        executed(path)
    base = tmp_path_factory.mktemp("site")
    src = base / "docs"
    shutil.copytree(ROOT / "docs", src, symlinks=True, ignore=shutil.ignore_patterns("_build"))
    (src / "tutorials").unlink()
    shutil.copytree(executed.folder, src / "tutorials")
    shutil.copy(ROOT / "README.md", base / "README.md")  # getting_started includes a part of it
    out = base / "html"
    env = {**os.environ, "HOMEO_DOCS_EXECUTE": "off", "HOMEO_FAST": "1", "MPLBACKEND": "Agg"}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-E",
            "-b",
            "html",
            str(src),
            str(out),
            "-d",
            str(base / "doctrees"),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return out


def text_of(path):
    return re.sub(r"<[^>]+>", " ", path.read_text(encoding="utf-8"))


def test_site_has_every_notebook_as_a_tutorial_with_its_figures(site):
    index = (site / "index.html").read_text(encoding="utf-8")
    for nb in NOTEBOOKS:
        page = site / "tutorials" / (nb.stem + ".html")
        assert page.exists(), nb.name
        assert f"tutorials/{nb.stem}.html" in index, nb.name
    html = (site / "tutorials" / "02_hexapod.html").read_text(encoding="utf-8")
    assert html.count("<img") >= 5  # the robot, the feet, the servo, P, the legs, the animation
    html = (site / "tutorials" / "01_fmu.html").read_text(encoding="utf-8")
    assert "<table" in html  # the unit's variables, a Markdown output, render as a table


REMOTE = re.compile(r"<(?:script|link)\b[^>]*\b(?:src|href)=\"(?:https?:)?//[^\"]*\"")


def test_site_loads_nothing_from_the_network(site):
    # MathJax is served from _static, and the executed notebooks' widget state (the sliders of
    # sim.explore, which need a live kernel) must not bring myst-nb's require.js and widget manager
    # from CDNs (nb_ipywidgets_js = {} in docs/conf.py). Links to other sites are fine.
    loads = {}
    for page in site.rglob("*.html"):
        for tag in REMOTE.findall(page.read_text(encoding="utf-8")):
            if "<link" not in tag or "stylesheet" in tag or "preload" in tag:
                loads.setdefault(str(page.relative_to(site)), []).append(tag)
    assert not loads, loads
    assert "widget-state+json" in (site / "tutorials" / "02_hexapod.html").read_text(encoding="utf-8")


def test_site_has_every_theory_page(site):
    for page in (ROOT / "docs" / "theory").glob("*.md"):
        assert (site / "theory" / (page.stem + ".html")).exists(), page.name


def test_cli_reference_lists_every_command_and_option(site):
    text = text_of(site / "cli.html")
    for words, parser in homeo_docs.iter_commands(build_parser()):
        assert " ".join(("homeo", *words)) in text
        for action in parser._actions:
            for option in action.option_strings:
                assert option in text, (words, option)


@pytest.mark.parametrize("package", ["homeo", "sim"])
def test_api_reference_has_every_module(site, package):
    html = (site / "api" / f"{package}.html").read_text(encoding="utf-8")
    for name in homeo_docs.iter_modules(package):
        assert f'id="module-{name}"' in html, name
