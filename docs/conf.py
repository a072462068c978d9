"""Sphinx configuration of the homeo documentation (`make docs`).

The tutorials are the notebooks of `notebooks/` (reached through the `tutorials` link), rendered by
myst-nb. They are executed through myst-nb's cache: a notebook runs again only when its code
changed. HOMEO_DOCS_EXECUTE overrides the mode ("off" renders them without outputs: the test suite
does that, because it executes every notebook in its own test).
"""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import homeo  # noqa: E402
from homeo import fast  # noqa: E402

FAST = fast.fast()  # make docs: the tutorials' fast-mode runs; make docs-full (HOMEO_FAST=0): full length

project = "homeo"
author = "The homeo developers"
copyright = "the homeo developers"
release = version = homeo.__version__

# sphinx-mathjax-offline: MathJax 3 is copied from the package into _static/mathjax and the pages load
# it from there (the site's equations render without a network; its module name has dashes).
extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx-mathjax-offline", "homeo_docs"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "_ext"]
root_doc = "index"

# Markdown
# dollarmath: $…$ inline and $$…$$ display maths (in the pages and in the notebooks' Markdown cells);
# amsmath: \begin{align}… environments as display maths without $$ around them.
# substitution: {{ site_runs }} says on the pages which runs the tutorials show.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "substitution"]
myst_substitutions = {
    "site_runs": (
        "the fast-mode runs (`make docs`, `HOMEO_FAST=1`): short runs, whose numbers and figures are not "
        "those of a full-length run in JupyterLab — `make docs-full` builds this site from the full-length runs"
        if FAST
        else "the full-length runs (`make docs-full`): the numbers and figures a reader gets in JupyterLab"
    )
}
myst_heading_anchors = 3

# Notebooks
# One execution cache per mode: jupyter-cache keys a notebook on its code alone, not on HOMEO_FAST,
# so one cache would give `make docs-full` the fast runs of `make docs` (or the other way round).
nb_execution_mode = os.environ.get("HOMEO_DOCS_EXECUTE", "cache")
nb_execution_cache_path = str(HERE / "_build" / (".jupyter_cache" if FAST else ".jupyter_cache_full"))
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_in_temp = True
nb_merge_streams = True
nb_render_markdown_format = "myst"  # Markdown outputs (the unit tables) are tables, as in JupyterLab
# The lessons' sliders (sim.explore) need a live kernel: a page shows the figure of the first run,
# an ordinary output. Executed notebooks do carry widget state, and myst-nb would then load
# require.js and the widget manager from CDNs on those pages; none of it: the site stays offline.
nb_ipywidgets_js = {}

# API reference
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "description"
autodoc_inherit_docstrings = False

# Pages that other parts of the project may or may not have written yet are listed as globs in
# the toctrees; a glob that matches nothing is not an error.
suppress_warnings = ["toc.empty_glob"]

html_theme = "sphinx_book_theme"
html_title = "homeo"
html_theme_options = {
    "show_toc_level": 2,
    "use_download_button": True,
    "home_page_in_toc": True,
}
html_static_path = ["_static"]
html_css_files = ["homeo.css"]  # wide figures reach into the margin (docs/_static/homeo.css)
