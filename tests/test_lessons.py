"""The tutorial series as a course, read from the committed notebooks (nothing is executed here):
every lesson has an exercise whose skeleton states the task, not the formula, and a hidden solution;
every lesson links to the lessons before and after it and to a docs page, and every relative link
resolves from notebooks/ (what JupyterLab follows; the site rewrites ../docs/, docs/_ext)."""

import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _cells(path, kind=None):
    nb = nbformat.read(path, as_version=4)
    return [c for c in nb.cells if kind is None or c.cell_type == kind]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_lesson_has_an_exercise_and_a_hidden_solution(path):
    cells = _cells(path, "code")
    exercises = [c for c in cells if "exercise" in c.metadata.get("tags", [])]
    solutions = [c for c in cells if "hide-cell" in c.metadata.get("tags", []) and "solutions." in c.source]
    assert exercises, f"{path.name}: no cell tagged 'exercise'"
    assert solutions, f"{path.name}: no hidden solution (a 'hide-cell' cell that uses homeo.solutions)"
    for cell in solutions:
        assert cell.metadata.get("jupyter", {}).get("source_hidden"), f"{path.name}: solution not collapsed"
    for cell in exercises:
        assert "check_" in cell.source, f"{path.name}: the exercise cell does not run its check"
        for line in cell.source.splitlines():
            if "your turn" in line:
                comment = line.split("#", 1)[1]
                assert "=" not in comment and "np." not in comment, (
                    f"{path.name}: {line.strip()!r} gives it away"
                )


def _links(path):
    return [m for c in _cells(path, "markdown") for m in LINK.findall(c.source)]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_lesson_links_its_neighbours_and_a_docs_page(path):
    links = _links(path)
    i = NOTEBOOKS.index(path)
    if i > 0:
        assert NOTEBOOKS[i - 1].name in links, f"{path.name}: no link to the previous lesson"
    if i + 1 < len(NOTEBOOKS):
        assert NOTEBOOKS[i + 1].name in links, f"{path.name}: no link to the next lesson"
    assert any(link.startswith("../docs/") for link in links), f"{path.name}: no link to a docs page"
    for link in links:
        if "://" in link or link.startswith("#"):
            continue
        target = (path.parent / link.split("#")[0]).resolve()
        assert target.exists(), f"{path.name}: the link {link} leads nowhere"
