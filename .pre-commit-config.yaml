# What `make lint` runs, before each commit: `pre-commit install` once (pre-commit is not a
# dependency of the project; `pip install pre-commit`).  The hooks use the project's own
# .venv (made by `make test` or `make lint`), so the versions are the ones pyproject.toml pins.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
