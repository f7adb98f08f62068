# The checks of `make test` before each commit: `pip install pre-commit && pre-commit install`.
# Local hooks on the project's .venv (`make test` builds it): nothing is fetched from the network.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (files from pyproject)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: pytest-fast
        name: pytest -m "not slow"
        entry: .venv/bin/python -m pytest -q -m "not slow"
        language: system
        pass_filenames: false
        stages: [pre-push]
