# homeo — the two commands of the README are `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint install units lab docs docs-full bench fuzz soak lock clean

# One virtual environment, installed from the exact versions in constraints.txt.
$(STAMP): pyproject.toml constraints.txt
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "homeo needs Python >= 3.11 (set PYTHON=...)"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV) || { echo "could not create $(VENV): on Debian install python3-venv"; exit 1; }
	$(PY) -m pip install --quiet --upgrade pip -c constraints.txt
	$(PY) -m pip install --quiet -c constraints.txt -e '.[test,notebooks,docs]'
	@touch $(STAMP)

install: $(STAMP)

# The FMUs are rebuilt when their sources or declarations change (the builder itself is incremental).
units: $(STAMP)
	@if $(PY) -c 'import homeo.fmu.build' 2>/dev/null; then $(VENV)/bin/homeo fmu build --quiet; fi

demo: units
	$(VENV)/bin/homeo demo --story

# On two pytest-xdist workers, one per core (--dist loadgroup, from pyproject.toml's addopts, keeps
# the tests that share a module-scoped fixture on one worker: tests/conftest.py).
test: units
	OMP_NUM_THREADS=1 MPLBACKEND=Agg $(PY) -m pytest -q -n 2

# The checks of .pre-commit-config.yaml over the whole tree, changing nothing (the suite runs them too).
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/nbstripout --keep-id --verify notebooks/*.ipynb

# JupyterLab on the reader's copy of the tutorial series, lab/ (ignored by git): filled from
# notebooks/ on the first run; later runs copy only a lesson missing from lab/ (delete yours to get
# it afresh) and never overwrite one. The exercises, the edits and the files the lessons write stay
# in lab/; the tracked notebooks stay as they are. The server's root is the repository (so that the
# lessons' links to ../docs/ open) and it starts in lab/. LAB_ARGS=--no-browser on a headless machine.
# Jupyter refuses to run as root unless told: in a root container (CI, docker) it is told.
lab: $(STAMP)
	@mkdir -p lab
	@for nb in notebooks/*.ipynb; do test -e "lab/$${nb#notebooks/}" || cp -v "$$nb" lab/; done
	$(VENV)/bin/jupyter lab --notebook-dir=. --FileContentsManager.preferred_dir=lab $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# The site, warnings as errors, into docs/_build/html: `make docs` from the tutorials' fast-mode runs
# (what the test suite checks; minutes), `make docs-full` from their full-length runs (HOMEO_FAST=0:
# what a reader gets in JupyterLab; 7 minutes the first time, under load). Each mode has its own
# myst-nb execution cache (a notebook runs again only when it changed; docs/conf.py), and a build in
# the other mode than the last one starts the pages afresh (docs/_build/html/.homeo-runs says which).
# No MPLBACKEND here: the notebooks' kernels must keep their inline backend so that the figures
# appear on the pages; no progress widgets on the pages (HOMEO_PROGRESS=0).
HOMEO_FAST ?= 1
SITE_RUNS = $(if $(filter 0,$(HOMEO_FAST)),full,fast)
docs: units
	@test "$$(cat docs/_build/html/.homeo-runs 2>/dev/null)" = "$(SITE_RUNS)" || rm -rf docs/_build/html
	env -u MPLBACKEND HOMEO_FAST=$(HOMEO_FAST) HOMEO_PROGRESS=0 $(VENV)/bin/sphinx-build -W --keep-going -b html docs docs/_build/html
	@echo $(SITE_RUNS) > docs/_build/html/.homeo-runs

docs-full:
	$(MAKE) docs HOMEO_FAST=0

bench: units
	$(VENV)/bin/homeo bench all

# The long forms of the reliability checks (docs/reliability.md): every unit under random FMI call
# sequences with ASan/UBSan and valgrind, and 30 simulated minutes of the full loop.
fuzz: units
	$(PY) -m homeo.fmu.fuzz fmus/dist/fmi2/*.fmu fmus/dist/fmi3/*.fmu --seeds 20 --ops 20000 --cycles 10000 --valgrind-ops 5000

soak: units
	OMP_NUM_THREADS=1 $(PY) -m sim.soak --duration 1800 --sample 60

lock: $(STAMP)
	{ echo "# Exact versions for reproducible installs (make installs with -c constraints.txt)."; echo "# Regenerate: make lock"; $(PY) -m pip freeze --exclude-editable | grep -v -i '^homeo'; } > constraints.txt

clean:
	rm -rf fmus/dist fmus/build docs/_build
