"""Sphinx helpers of the homeo documentation: pages generated from the code so they cannot drift.

Both directives are for MyST pages: they write MyST (headings, fenced directives) and parse it in
place.

- ``homeo-cli``: the command-line reference, one section per (sub)command, from the argparse parser
  that `homeo` itself uses (`sim.cli.build_parser`).
- ``homeo-api <package>``: the API reference of every module of a package, found by walking it,
  rendered by autodoc from the docstrings.
- docstrings are written as plain text shaped like the maths (indented equation blocks, ∘, ᵀ, |v|,
  **params); `plain_docstring` turns each into reStructuredText that shows it as written: indented
  blocks become literal blocks, characters with a meaning in reStructuredText are escaped, and
  `single backticks` become code.
"""

import argparse
import importlib
import os
import pkgutil
import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

# ---------------------------------------------------------------------------------------------
# The CLI reference
# ---------------------------------------------------------------------------------------------


def iter_commands(parser, words=()):
    """Yield (words, parser) for a parser and, depth first, every subcommand under it."""
    yield words, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from iter_commands(sub, (*words, name))


class CliDirective(SphinxDirective):
    """Render `homeo --help` and the help of every subcommand, each in its own section."""

    has_content = False

    def run(self):
        from sim.cli import build_parser

        parser = build_parser()
        lines = []
        for words, sub in iter_commands(parser):
            title = " ".join(("homeo", *words))
            lines += [f"{'#' * min(2 + max(len(words) - 1, 0), 4)} `{title}`", "", "````text"]
            lines += sub.format_help().rstrip().splitlines()
            lines += ["````", ""]
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="sim.cli.build_parser"), node)
        return node.children


# ---------------------------------------------------------------------------------------------
# The API reference
# ---------------------------------------------------------------------------------------------


def iter_modules(package):
    """The names of `package` and all its modules and subpackages, sorted."""
    pkg = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(pkg.__path__, prefix=package + "."):
        names.append(info.name)
    return sorted(names)


class ApiDirective(SphinxDirective):
    """``homeo-api <package>``: one section per module, with autodoc's automodule and its members."""

    required_arguments = 1
    has_content = False

    def run(self):
        lines = []
        for name in iter_modules(self.arguments[0]):
            # autodoc writes reStructuredText, so it runs inside eval-rst
            lines += [
                f"## `{name}`",
                "",
                "```{eval-rst}",
                f".. automodule:: {name}",
                "   :members:",
                "```",
                "",
            ]
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=f"api of {self.arguments[0]}"), node)
        return node.children


# ---------------------------------------------------------------------------------------------
# Plain-text docstrings to reStructuredText
# ---------------------------------------------------------------------------------------------

_BULLET = re.compile(r"^([-*+]|\d+\.)(\s+)(\S.*)$")
# Line starts that reStructuredText would read as markup (option or field lists, enumerators,
# explicit markup): a backslash in front keeps them prose.
_MARKUP_START = re.compile(
    r"^(-\S|\+\S|:\w[^:]*:(\s|$)|\(?[a-zA-Z#]\)\s|\(\w+\)\s|[a-zA-Z#]\.\s|[ivxlcdmIVXLCDM]+[.)]\s|\.\.(\s|$)|__\s|_\w)"
)
_RULE = re.compile(r"^\s*([=\-~^#*])\1{2,}\s*$")
_CODE = re.compile(r"(?<![`:\w])`([^`\n]+)`(?![`\w])")
_TRAILING_UNDERSCORE = re.compile(r"(\S)_(?=[\s\-.,:;!?/'\")\]}>]|$)")


def escape_text(line):
    """Escape a line of prose: backslashes, *, |, a trailing _ and stray backticks; `x` → ``x``;
    a line start that would be list or explicit markup."""
    prefix = "\\" if _MARKUP_START.match(line) else ""
    return prefix + _escape_inline(line)


def _escape_inline(line):
    parts = []
    pos = 0
    for m in _CODE.finditer(line):
        parts.append(_escape_plain(line[pos : m.start()]))
        parts.append("``" + m.group(1).strip() + "``" if m.group(1).strip() else "")
        pos = m.end()
    parts.append(_escape_plain(line[pos:]))
    return "".join(parts)


def _escape_plain(text):
    text = text.replace("\\", "\\\\")
    for ch in "*|`":
        text = text.replace(ch, "\\" + ch)
    return _TRAILING_UNDERSCORE.sub(r"\1\\_", text)


def plain_to_rst(lines):
    """Convert a prepared (dedented) docstring to reStructuredText that displays as written.

    Paragraphs stay paragraphs; a bullet list stays a list (its continuation lines may be indented);
    any other indented block becomes a literal block; "-----" rules under a word become a rubric.
    """
    out = []
    in_literal = False
    in_list = False
    marker, item_indent = "", 0
    for line in lines:
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if not stripped:
            out.append("")
            in_list = False
            continue
        if _RULE.match(line) and out and out[-1].strip():
            out[-1] = f".. rubric:: {out[-1].strip()}"
            out.append("")
            continue
        if in_literal and indent > 0:
            out.append("    " + line)
            continue
        if in_literal:
            in_literal = False
            if out[-1].strip():
                out.append("")
        bullet = _BULLET.match(line) if indent == 0 else None
        if bullet:
            if out and out[-1].strip() and (not in_list or bullet.group(1) != marker.strip()):
                out.append("")  # a list starts (or another kind of list: a new marker)
            in_list = True
            marker = bullet.group(1) + " "
            item_indent = len(marker)
            out.append(marker + escape_text(bullet.group(3)))
            continue
        if in_list and indent > 0:  # a continuation line, aligned with the item's text
            out.append(" " * item_indent + escape_text(line.lstrip()))
            continue
        if indent > 0:
            if out and out[-1].strip():
                out.append("")
            out += [".. code-block:: text", ""]
            out.append("    " + line)
            in_literal = True
            continue
        if in_list:
            out.append("")
            in_list = False
        out.append(escape_text(line))
    return out


def plain_docstring(app, what, name, obj, options, lines):
    """autodoc-process-docstring: replace `lines` in place by their reStructuredText form."""
    lines[:] = plain_to_rst(list(lines))


# ---------------------------------------------------------------------------------------------
# Toctree globs for pages that may not exist yet
# ---------------------------------------------------------------------------------------------

_GLOB = re.compile(r"[*?\[]")


def _toctree_entries(text):
    """Yield (line index, entry) for every document entry inside the file's ```{toctree} fences."""
    in_toctree = False
    for i, line in enumerate(text):
        stripped = line.strip()
        if stripped.startswith("```{toctree}"):
            in_toctree = True
        elif in_toctree and stripped.startswith("```"):
            in_toctree = False
        elif in_toctree and stripped and not stripped.startswith(":"):
            yield i, stripped


def expand_globs(app, docname, source):
    """source-read: expand the toctree globs of a page into explicit entries, once per page.

    A document is listed once in the page: explicit entries anywhere in the page come first, then
    each glob takes, in order, the matching documents that are not listed yet. A glob that matches
    nothing disappears (Sphinx would warn, without a warning type `suppress_warnings` could name).
    So pages that other parts of the project write later appear by themselves — a last toctree
    with the entry `*` collects every top-level page not listed above it.
    """
    from sphinx.util.matching import patfilter
    from sphinx.util.osutil import SEP

    base = docname.rsplit(SEP, 1)[0] + SEP if SEP in docname else ""
    lines = source[0].splitlines(keepends=True)
    entries = list(_toctree_entries(lines))
    remaining = set(app.env.found_docs) - {docname}
    remaining -= {base + e for _, e in entries if not _GLOB.search(e)}
    for i, entry in entries:
        if _GLOB.search(entry):
            matched = sorted(patfilter(remaining, base + entry))
            remaining -= set(matched)
            indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
            lines[i] = "".join(f"{indent}{name[len(base) :]}\n" for name in matched)
    source[0] = "".join(lines)


# ---------------------------------------------------------------------------------------------
# The notebooks' links to the docs
# ---------------------------------------------------------------------------------------------


def tutorial_links(app, docname, source):
    """source-read: a notebook links a docs page as `../docs/theory/x.md`, the path from
    `notebooks/` that JupyterLab follows; on the site the notebooks are `docs/tutorials/`, so the
    same page is `../theory/x.md`. Links between notebooks (`03_homeokinesis.ipynb`) need nothing."""
    if docname.startswith("tutorials/"):
        source[0] = source[0].replace("](../docs/", "](../")


# ---------------------------------------------------------------------------------------------
# Links through the tutorials symlink
# ---------------------------------------------------------------------------------------------


def _relfn2path_through_symlinks(self, filename, docname=None):
    """BuildEnvironment.relfn2path without following symlinks. Sphinx resolves the path a link
    names (`Path.resolve()`), and docs/tutorials is a symlink to notebooks/: every link into or
    out of a tutorial — `tutorials/03_homeokinesis.ipynb` from a theory page, `04_….ipynb` or
    `../theory/x.md` from a notebook — became a path outside docs/ and "Unknown source document".
    The path is normalised instead (`..` removed), which keeps it inside the source folder."""
    file_name = Path(filename)
    if file_name.parts[:1] in {("/",), ("\\",)}:
        abs_fn = Path(os.path.normpath(self.srcdir.joinpath(*file_name.parts[1:])))
    else:
        doc_dir = self.doc2path(docname or self.docname, base=False).parent
        abs_fn = Path(os.path.normpath(self.srcdir.joinpath(doc_dir, file_name)))
    try:
        rel_fn = abs_fn.relative_to(self.srcdir)
    except ValueError:  # outside the source folder: as Sphinx does, the absolute path
        rel_fn = abs_fn
    return rel_fn.as_posix(), os.fspath(abs_fn)


def setup(app):
    from sphinx.environment import BuildEnvironment

    BuildEnvironment.relfn2path = _relfn2path_through_symlinks
    app.connect("source-read", expand_globs)
    app.connect("source-read", tutorial_links)
    app.add_directive("homeo-cli", CliDirective)
    app.add_directive("homeo-api", ApiDirective)
    app.connect("autodoc-process-docstring", plain_docstring)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
