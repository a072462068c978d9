"""The docs' own extension: plain-text docstrings become reStructuredText that builds without
warnings. (The whole site is built in tests/test_notebooks.py, from the executed notebooks.)"""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import homeo_docs  # noqa: E402


def text_of(path):
    return re.sub(r"<[^>]+>", " ", path.read_text(encoding="utf-8"))


def test_plain_docstrings_become_safe_rst():
    lines = [
        "The rule (Eq. 11):",
        "    ΔC = ε [χ (Dν)ᵀ − 2 (χ∘g∘ζ) xᵀ],  |v| * 2",
        "Back to prose with **params,",
        "a `name`, |v| and x_ here.",
        "- a list item",
        "  continued",
        "Parameters",
        "----------",
        "end",
    ]
    rst = homeo_docs.plain_to_rst(lines)
    assert rst[:4] == ["The rule (Eq. 11):", "", ".. code-block:: text", ""]
    assert rst[4] == "        ΔC = ε [χ (Dν)ᵀ − 2 (χ∘g∘ζ) xᵀ],  |v| * 2"  # literal, unescaped
    assert "\\*\\*params" in rst[6] and "``name``" in rst[7] and "\\|v\\|" in rst[7] and "x\\_ here" in rst[7]
    assert ".. rubric:: Parameters" in rst


NASTY = '''"""A module whose docstrings use everything plain text allows and reStructuredText misreads.

The rule (Eq. 11):
    dC = chi (D nu)^T - 2 (chi*g*zeta) x^T,   |v| = sqrt(v'v)
Back to prose with **params, a `name`, |v|, x_ and [1]_ here.
--workers N spreads the seeds
:not a field: of anything
(a) an enumeration that goes on
without a blank line
i. a roman one
- a list
  continued
    and over-indented
* another list
1. numbered
after the lists
Parameters
----------
x : the input
    described here
.. not a comment
__dunder__ and _private
"""


def f(x):
    """One line; then an indented block without a blank line:
        y = f(x) * 2 | 3
    Returns `y`."""
    return x
'''


def test_any_plain_docstring_builds_without_warnings(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (tmp_path / "nasty_module.py").write_text(NASTY)
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path[:0] = [{str(tmp_path)!r}, {str(ROOT / 'docs' / '_ext')!r}]\n"
        "extensions = ['sphinx.ext.autodoc', 'homeo_docs']\n"
    )
    (src / "index.rst").write_text("API\n===\n\n.. automodule:: nasty_module\n   :members:\n")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            str(src),
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    text = text_of(tmp_path / "out" / "index.html")
    for shown in (
        "--workers N spreads",
        "(a) an enumeration",
        "**params",
        "x_ and [1]_ here",
        "|v|",
        "__dunder__",
        ".. not a comment",
        "y = f(x) * 2 | 3",
    ):
        assert shown.replace("&", "&amp;") in text.replace("&#8217;", "'"), shown
