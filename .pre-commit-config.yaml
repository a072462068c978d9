# pre-commit hooks, offline: every hook is `repo: local` and runs the version pinned in
# constraints.txt from the project's virtual environment (make install; then .venv/bin/pre-commit
# install). The same checks as `make lint`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint, safe fixes applied)
        entry: .venv/bin/ruff check --fix --force-exclude
        language: system
        types_or: [python, pyi, jupyter]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types_or: [python, pyi, jupyter]
      - id: nbstripout
        name: nbstripout (notebooks are committed without outputs)
        entry: .venv/bin/nbstripout --keep-id
        language: system
        types: [jupyter]
