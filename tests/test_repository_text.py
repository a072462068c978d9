"""Every tracked text file reads without the tracker: no issue, pull-request or bare hash number
in code, C sources, settings, docs, notebooks or tests (this file included). A reader of the
repository cannot look those numbers up; a sentence says what it means instead."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The word issue(s) followed by a number (with or without a hash or "no."); PR or pull request
# followed by a number; a hash followed by one to three digits alone (so that colours such as
# #1f77b4 or #000000 do not count).
TRACKER = re.compile(
    r"\bissues?\s*(?:#|no\.?\s*)?\d+"
    r"|\b(?:PR|pull\s+request)\s*#?\d+"
    r"|(?<![\w&#])#\d{1,3}(?![\w-])",
    re.IGNORECASE,
)


def tracked_files():
    """Every path `git ls-files` lists, relative to the repository's root."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True)
    return [p for p in out.stdout.split("\0") if p]


def text_of(path):
    """The file's text, or None for a binary file (a NUL byte, or not UTF-8) or a missing one."""
    try:
        data = (ROOT / path).read_bytes()
    except (FileNotFoundError, IsADirectoryError):
        return None
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def tracker_references(name, text):
    """'name:line: the line' for each line of `text` that cites a tracker number."""
    return [
        f"{name}:{k}: {line.strip()[:120]}"
        for k, line in enumerate(text.splitlines(), start=1)
        if TRACKER.search(line)
    ]


def test_no_tracked_file_cites_a_tracker_number():
    found = []
    for path in tracked_files():
        text = text_of(path)
        if text is not None:
            found += tracker_references(path, text)
    assert found == [], "tracker references:\n" + "\n".join(found)


def test_the_check_finds_what_it_looks_for():
    """Planted lines (built here so that this file itself stays clean) are found, with their line;
    ordinary text, colours and C preprocessor lines are not."""
    word = "issue"
    planted = [
        f"a sentence ({word} 14, item 3)",
        f"as {word.capitalize()}s " + "#" + "12 asked",
        f"see {word}17",
        "fixed in " + "PR" + " 5",
        "done in " + "#" + "14.",
        f"x = 1  # {word} no. 9",
    ]
    clean = [
        "an issue with the solver",
        "color = '#1f77b4'",
        "#include <stdio.h>",
        "&#8217;",
        "# 12 joints",
        "C_max 4 (of 4, 6 on seeds 100-105)",
    ]
    text = "\n".join(clean[:3] + planted + clean[3:])
    hits = tracker_references("f.md", text)
    assert [h.split(":")[1] for h in hits] == [str(k) for k in range(4, 4 + len(planted))], hits
    assert hits[0] == f"f.md:4: a sentence ({word} 14, item 3)"
