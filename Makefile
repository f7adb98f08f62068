# Two entry points: `make demo` (the paper run) and `make test` (lint, format, types, tests).
# Both create .venv with the system's python3 (3.11+) when it is missing; neither installs system packages.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: demo test test-fast bench lint types urdf clean browser docs figures notebooks

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Installs are stamped so a second `make` does not reinstall; pyproject changes re-trigger them. The sources are
# byte-compiled after the (editable) install, as a wheel's install does: a command does not compile ~100 modules
# each time it starts where PYTHONDONTWRITEBYTECODE keeps Python from caching them (0.2 s of `ctc simulate`).
$(VENV)/.demo-installed: pyproject.toml CMakeLists.txt ctc/engines/_kernel.cpp | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[plots,viz,robots]'
	$(BIN)/python -m compileall -q ctc
	touch $@

$(VENV)/.test-installed: pyproject.toml CMakeLists.txt ctc/engines/_kernel.cpp | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m compileall -q ctc
	touch $@ $(VENV)/.demo-installed

# The paper run: the cross-check table, then Figs. 2-5, the record and the HTML animation in $(OUT)/.
demo: $(VENV)/.demo-installed
	$(BIN)/ctc check
	$(BIN)/python scripts/reproduce_paper.py --out $(OUT)

# What CI runs: lint, format, types, dead code (vulture), then every test. The browser tests need Chromium (`sudo make browser`):
# without it they skip with that hint, except under CI (CI=true), where they fail.
test: $(VENV)/.test-installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/vulture ctc vulture_whitelist.py --min-confidence 80
	$(BIN)/python -m pytest

# The tests without the slow ones (browser renders, random robot families, whole scripts): about a minute.
test-fast: $(VENV)/.test-installed
	$(BIN)/python -m pytest -m "not slow"

# The speed and memory figures (full sizes: about a minute; run it alone on the machine).
bench: $(VENV)/.test-installed
	$(BIN)/python -m compileall -q ctc
	$(BIN)/python scripts/benchmark.py --out bench.json

lint: $(VENV)/.test-installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/vulture ctc vulture_whitelist.py --min-confidence 80

types: $(VENV)/.test-installed
	$(BIN)/mypy

# The site (MkDocs + Material, offline, strict: a broken link or reference fails) into site/; open site/index.html.
docs: $(VENV)/.test-installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# The figures the site shows: every example run with its figures written into docs/figures/<example>/, and the
# animation's picture (headless Chromium: `sudo make browser`).
figures: $(VENV)/.test-installed
	for example in examples/*.py; do CTC_EXAMPLES_OUT=docs/figures MPLBACKEND=Agg $(BIN)/python $$example || exit 1; done
	$(BIN)/python scripts/viewer_screenshot.py docs/figures/viewer/paper_animation.png
	find docs/figures -mindepth 1 ! -name '*.png' ! -type d -delete && find docs/figures -mindepth 1 -type d -empty -delete

# The notebooks: examples/*.ipynb from the scripts (jupytext pairs; edit the .py, then run this).
notebooks: $(VENV)/.test-installed
	$(BIN)/jupytext --sync examples/*.py

urdf: $(VENV)/.test-installed
	$(BIN)/python scripts/make_two_link_urdf.py

clean:
	rm -rf $(VENV) $(OUT) build site examples_out *.egg-info

# Debian's headless Chromium for the browser tests (tests/test_viewer.py renders the exported animation).
# A system package: installed with apt-get, as root, only if missing. CI runs it before `make test`.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" -ne 0 ]; then echo "chromium is missing: run 'sudo make browser' (apt-get install chromium)" >&2; exit 1; fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; }
	@chromium --version 2>/dev/null
