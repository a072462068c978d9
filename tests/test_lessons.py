"""The tutorial series as a course, read from the committed notebooks (nothing is executed here):
every lesson has an exercise whose skeleton states the task, not the formula, and a hidden solution;
every lesson links to the lessons before and after it and to a docs page, and every relative link
resolves from notebooks/ (what JupyterLab follows; the site rewrites ../docs/, docs/_ext).

And the prose cannot drift from the runs: a Markdown cell that states a quantity or a comparison
("tenfold", "doubles", "faster than", "more than", "above 0.5", "3 ×", …) must be followed by a code
cell that asserts it (the notebook tests run every lesson in fast mode, `make docs-full` at full
length, so the assertion holds at both lengths or the build fails)."""

import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
LINK = re.compile(r"\]\(([^)\s]+)\)")

# Words that state a quantity or a comparison of outcomes. An "N × M" shape is not one.
QUANTITY = re.compile(
    r"""(?ix)\b(
    \w+fold | twice | double[sd]? | doubling | halve[sd]? | triple[sd]?
    | (?:faster|slower|more|less|fewer|larger|smaller|greater|higher|lower|longer|shorter|better|worse)\s+than
    | at\s+least | at\s+most | as\s+(?:fast|often|much|many|far)\s+as
    | (?:above|below|within|near|about|nearly|almost|around|exceeds?)\s+[−+-]?\$?\d+(?:\.\d+)?
    | \d+(?:\.\d+)?\s*(?:%|×(?!\s*\$?\d)|times\b)
    | several\s+times | orders?\s+of\s+magnitude
    )"""
)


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


def _prose(source):
    """A Markdown cell's sentences: code spans, fenced blocks and link targets removed."""
    source = re.sub(r"```.*?```", " ", source, flags=re.S)
    source = re.sub(r"`[^`]*`", " ", source)
    source = re.sub(r"\]\([^)]*\)", "]", source)
    return source.replace("$", "")  # maths reads as prose: "$0.25$ %" is "0.25 %"


def quantity_words(source):
    """The quantity and comparison words of a Markdown cell (what the drift test looks for)."""
    return [m.group(0) for m in QUANTITY.finditer(_prose(source))]


def test_quantity_words_are_found():
    assert quantity_words("grows more than tenfold") == ["more than", "tenfold"]
    assert quantity_words("halves the step; 3 × the speed, above 0.5 m/s") == ["halves", "3 ×", "above 0.5"]
    assert quantity_words("longer by $0.25$ %") == ["0.25 %"]
    assert quantity_words("a 12 × 12 matrix, `x more than y`, [a](more_than_2.md)") == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_stated_quantity_is_asserted_by_the_next_code_cell(path):
    cells = _cells(path)
    loose = []
    for i, cell in enumerate(cells):
        words = quantity_words(cell.source) if cell.cell_type == "markdown" else []
        if words:
            after = next((c for c in cells[i + 1 :] if c.cell_type == "code"), None)
            if after is None or not re.search(r"^\s*assert\b", after.source, re.M):
                loose.append(f"Markdown cell {i} ({cell.get('id')}) says {words} but no assertion follows")
    assert not loose, f"{path.name}: " + "; ".join(loose)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_lesson_opens_with_objectives_and_closes_with_a_recap_and_its_sources(path):
    cells = _cells(path)
    markdown = [c for c in cells if c.cell_type == "markdown"]
    assert any(c.source.startswith("## What you will learn") for c in markdown[:3]), (
        f"{path.name}: no '## What you will learn' near the top"
    )
    recap = [i for i, c in enumerate(cells) if c.cell_type == "markdown" and c.source.startswith("## Recap")]
    assert recap, f"{path.name}: no '## Recap'"
    after = [c for c in cells[recap[-1] + 1 :] if c.cell_type == "code"]
    assert after and re.search(r"^\s*assert\b", after[0].source, re.M), (
        f"{path.name}: the recap's numbers are not printed and asserted by the next code cell"
    )
    assert "../docs/references.md" in _links(path), f"{path.name}: no link to the references"


ALGORITHMS = {
    "Algorithm 1": ("03_homeokinesis.ipynb", "homeokinesis.md"),
    "Algorithm 2": ("07_pretraining.ipynb", "actor_critic.md"),
    "Algorithm 3": ("08_correlation.ipynb", "correlation.md"),
}
FENCE = re.compile(r"```text\n(Algorithm \d.*?)```", re.S)


@pytest.mark.parametrize("name", ALGORITHMS)
def test_each_algorithm_has_one_pseudocode_box_in_its_lesson_and_on_its_theory_page(name):
    lesson, page = ALGORITHMS[name]
    in_lesson = [b for c in _cells(ROOT / "notebooks" / lesson, "markdown") for b in FENCE.findall(c.source)]
    on_page = FENCE.findall((ROOT / "docs" / "theory" / page).read_text(encoding="utf-8"))
    ours = [b for b in in_lesson if b.startswith(name)]
    assert len(ours) == 1, f"{lesson}: {len(ours)} boxes for {name}"
    assert ours == [b for b in on_page if b.startswith(name)], f"{page}: not the box of {lesson}"


def test_the_references_give_at_least_four_dois():
    text = (ROOT / "docs" / "references.md").read_text(encoding="utf-8")
    dois = set(re.findall(r"https://doi\.org/(10\.\d{4,}/[^)\s]+)", text))
    assert len(dois) >= 4, dois
