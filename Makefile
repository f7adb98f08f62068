# Two entry points: `make demo` (the paper run) and `make test` (the test suite).
# Both create .venv with the system's python3 (3.11+) when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: demo test bench lint urdf clean browser

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Installs are stamped so a second `make` does not reinstall; pyproject changes re-trigger them.
$(VENV)/.demo-installed: pyproject.toml CMakeLists.txt ctc/engines/_kernel.cpp | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[viz,robots]'
	touch $@

$(VENV)/.test-installed: pyproject.toml CMakeLists.txt ctc/engines/_kernel.cpp | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.demo-installed

# The paper run: the cross-check table, then Figs. 2-5, the record and the HTML animation in $(OUT)/.
demo: $(VENV)/.demo-installed
	$(BIN)/ctc check
	$(BIN)/python scripts/reproduce_paper.py --out $(OUT)

# The browser test renders the exported animation in headless Chromium: `browser` installs it if missing.
test: $(VENV)/.test-installed browser
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

# The speed and memory figures of issue 6 (full sizes: about a minute; run it alone).
bench: $(VENV)/.test-installed
	$(BIN)/python scripts/benchmark.py --json bench.json

lint: $(VENV)/.test-installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

urdf: $(VENV)/.demo-installed
	$(BIN)/python scripts/make_two_link_urdf.py

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info

# Headless Chromium for tests/test_viewer.py (it renders the exported animation); apt-get only if missing.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" -ne 0 ]; then echo "chromium is missing: run 'sudo make browser' (apt-get install chromium)" >&2; exit 1; fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; }
	@chromium --version 2>/dev/null
