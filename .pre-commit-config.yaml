# For contributors: `.venv/bin/pre-commit install` once (after `make venv`), then every
# commit runs these on the staged files. All hooks are local and use the project's venv,
# so they need no network and run the pinned versions of requirements.txt.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --fix --force-exclude
        language: system
        types_or: [python, jupyter]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types_or: [python, jupyter]
      - id: jupytext-sync
        name: jupytext --sync (each notebook and its py:percent twin)
        entry: .venv/bin/jupytext --sync
        language: system
        files: ^notebooks/.*\.(ipynb|py)$
      - id: nbstripout
        name: nbstripout (no outputs or papermill records in committed notebooks)
        entry: .venv/bin/nbstripout --keep-id --extra-keys "metadata.papermill cell.metadata.papermill cell.metadata.execution"
        language: system
        files: ^notebooks/.*\.ipynb$
